//! The integration tests of `accel-cal`, one binary (one link, one process): run one file's
//! tests with `cargo test -p accel-cal --test it FILE::`, one test with its name.

mod attack;
mod calibrate_cli;
mod docs;
mod live;
mod published;
mod svg_layout;
mod tremor;
