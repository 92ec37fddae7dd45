//! The one integration-test binary. Topic modules below.
mod sim;
