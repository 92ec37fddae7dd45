//! The one integration-test binary. Topic modules below.

mod store;
mod store_support;
