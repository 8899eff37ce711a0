//! The main job: calibrate an accelerometer from static samples.
//!
//! ```text
//! cargo run --release --example calibrate -- [--input static.csv] [--positions table.csv]
//!     [--method paper|least-squares|ferraris] [--prefilter mean|median|rpf]
//!     [--particles N] [--kernel gaussian|epanechnikov] [--resampler systematic|...]
//!     [--likelihood student-t|gaussian] [--seed S]
//!     [--alpha A --beta B] [--output result.json|-] [--quiet] [--force]
//! cargo run --release --example calibrate -- --log handheld.csv [--rate HZ]
//!     [--columns ax,ay,az] [--time-column t] [--time-unit s|ms|us]
//!     [--model auto|full|scale] [--report report.svg] [--output result.json]
//!     [--noise noise.json] [--export FORMAT=PATH ...]
//! cat /dev/ttyACM0 | cargo run --release --example calibrate -- --live - [--rate HZ]
//!     [--target-mg 1.5] [--stall-timeout 5] [--output result.json]
//! cargo run --release --example calibrate -- --batch DIR --output-dir OUT
//!     [--max-bias G] [--max-scale-error E] [--max-norm-error-mg MG] [--nominal-scale S]
//! ```
//! Without `--input` it simulates a paper-like session (12 positions, 50 Hz x 40 s) and
//! compares the result with the truth and with a pitch sweep (Table 4 style).
//! On bad input it prints one line `error: FILE:LINE:COLUMN: what was expected` and exits 1;
//! a malformed command line exits 2. With `--output -` the JSON goes to stdout and the
//! report to stderr.

use std::process::ExitCode;

use clap::Parser;
use examples::calibrate::{Args, run};

fn main() -> ExitCode {
    examples::exit_code(run(&Args::parse()))
}
