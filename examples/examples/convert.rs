//! Convert a calibration between formats.
//!
//! ```text
//! cargo run --release --example convert -- --from json=result.json \
//!     --to ardupilot=accel.param --to c-header=accel_calibration.h [--gravity 9.81]
//! cargo run --release --example convert -- --from imucal=cal.json --to json=result.json
//! ```
//! Formats: `json` (this workspace's), `imu-tk`, `imucal`, `ardupilot`, `px4`, and
//! `c-header`, `rust` (write only); see `twelve_pos::interop` for each convention.

use std::process::ExitCode;

use clap::Parser;
use examples::convert::{Args, run};

fn main() -> ExitCode {
    examples::exit_code(run(&Args::parse(), &mut std::io::stderr()))
}
