//! The integration tests of `regularized-pf`, one binary (one link, one process): run one file's
//! tests with `cargo test -p regularized-pf --test it FILE::`, one test with its name.

mod batch;
mod common;
mod fastmath;
mod filter;
mod resampler_properties;
mod sampling;
mod value_stability;
