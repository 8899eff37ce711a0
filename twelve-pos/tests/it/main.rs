//! The integration tests of `twelve-pos`, one binary (one link, one process): run one file's
//! tests with `cargo test -p twelve-pos --test it FILE::`, one test with its name.

mod consumer_sessions;
mod gyro;
mod hand_placed;
mod hardening;
mod imucal_golden;
mod interop;
mod live;
mod mpu9150_sessions;
mod noise;
#[cfg(unix)]
mod output_targets;
mod reader_fuzz;
mod readers;
mod rpf_prefilter;
mod sensors_unlike_ours;
mod solvers;
mod support;
