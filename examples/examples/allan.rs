//! Noise of a still sensor: Allan deviation table, noise model JSON and log-log plot.
//!
//! ```text
//! cargo run --release --example make_log -- --style still --out still.csv --seconds 3600
//! cargo run --release --example allan -- --input still.csv [--rate HZ] \
//!     [--calibration result.json] [--output noise.json] [--plot allan.svg]
//! cargo run --release --example calibrate -- --log handheld.csv --noise noise.json
//! ```

use std::process::ExitCode;

use clap::Parser;
use examples::allan::{Args, run};

fn main() -> ExitCode {
    examples::exit_code(run(&Args::parse(), &mut std::io::stdout().lock()))
}
