//! `accel-cal`: calibrate MEMS accelerometers and gyroscopes. One subcommand per job
//! (`accel-cal --help` lists them); the logic is in this package's library
//! ([`accel_cal::cli`]) over the `twelve-pos` crate.
//!
//! On bad input it prints one line `error: FILE:LINE:COLUMN: what was expected` and exits
//! 1; a malformed command line exits 2.

use std::process::ExitCode;

fn main() -> ExitCode {
    let job = match accel_cal::cli::parse(std::env::args_os()) {
        Ok(job) => job,
        Err(e) => e.exit(),
    };
    accel_cal::exit_code(accel_cal::cli::run(&job))
}
