//! Apply a calibration: correct raw samples with a JSON calibration from `calibrate`.
//!
//! ```text
//! cargo run --release --example apply -- --calibration result.json --input log.csv
//!     [--unit g|mps2] [--latitude-deg 45 --height-m 0] [--output corrected.csv]
//! ```
//! The input is a continuous log `t,ax,ay,az` or static samples `position,ax,ay,az`; the
//! output keeps the first column and writes `fx,fy,fz`, the specific force
//! `f = K^-1 (A - b)` in g, or in m/s^2 with `--unit mps2` (standard gravity, or WGS-84
//! normal gravity at `--latitude-deg`/`--height-m`), plus `roll_deg,pitch_deg`.

use std::process::ExitCode;

use clap::Parser;
use examples::apply::{Args, run};

fn main() -> ExitCode {
    examples::exit_code(run(&Args::parse(), &mut std::io::stdout().lock()))
}
