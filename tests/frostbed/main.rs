//! The one integration-test binary. Topic modules below.

mod store;
mod store_corpus;
mod store_crash;
mod store_support;
