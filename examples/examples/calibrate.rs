//! The main job on its embedded default: `cargo run --release --example calibrate`
//! simulates a paper-like session (12 positions, 50 Hz x 40 s), calibrates it and compares
//! the result with the truth and with a pitch sweep (the paper's Table 4).
//!
//! This is the former `calibrate` program's command line, kept so that scripts written
//! for it run: its mode flags become `accel-cal` subcommands (`--log F` is `accel-cal log
//! F`, no mode flag is `accel-cal demo`; see [`accel_cal::cli::from_mode_flags`]). New
//! scripts call `accel-cal` (`cargo install --path examples`).

use std::process::ExitCode;

fn main() -> ExitCode {
    let argv = accel_cal::cli::from_mode_flags(std::env::args());
    let job = match accel_cal::cli::parse(argv) {
        Ok(job) => job,
        Err(e) => e.exit(),
    };
    accel_cal::exit_code(accel_cal::cli::run(&job))
}
