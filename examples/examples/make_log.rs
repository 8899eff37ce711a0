//! Writes a simulated hand-held session as a continuous log, to try `accel-cal log` on.
//!
//! ```text
//! cargo run --release --example make_log -- --out log.csv [--poses 30] [--seed 1]
//! cargo run --release --example make_log -- --out consumer.csv --style consumer [--seed 1]
//! ```
//! - `random` (default): `t,ax,ay,az` in g, `--poses` random poses held 3 s, 2 mg noise.
//! - `consumer`: a typical consumer session as another tool records it: an MPU-6050 class
//!   sensor in raw counts (4 mg noise, 100 Hz), a 36 s still start, then nine poses held
//!   2 s (each axis up and down, tilts in the x-z and y-z planes, placed by hand to 2 deg),
//!   written with metadata lines, `ax,ay,az,gx,gy,gz` columns and no time column: read it
//!   with `accel-cal log consumer.csv --rate 100`.
//! - `tremor`: a sensor unlike the default: 1e-4 g noise, a trembling hand (2 mg), 16
//!   random poses held 5 s, a log that starts moving, time in milliseconds (`time_ms`):
//!   read it with `accel-cal log tremor.csv --time-column time_ms --time-unit ms`.
//! - `still`: the consumer part of `consumer` lying z up for `--seconds` (default 3600),
//!   4 mg white noise and a 10 ug/sqrt(s) bias random walk, `t,ax,ay,az` (s, counts):
//!   the input of `accel-cal allan`.
//! - `batch`: `--out` is a directory that receives `--units` unit logs (consumer parts in
//!   counts, `t,ax,ay,az`), per 20 units 15 good, one with a 0.15 g bias, one with a
//!   scale 8 % off, one corrupted cell, one empty file and one log in motion throughout:
//!   `accel-cal batch DIR --output-dir OUT --max-bias 0.1 --max-scale-error 0.05
//!   --max-norm-error-mg 10 --nominal-scale 16384`.

use accel_cal::write_log_csv;
use clap::Parser;

/// Write a simulated session: a hand-held log (random or consumer style), a still
/// recording for `allan`, or a directory of unit logs for `accel-cal batch`.
#[derive(Debug, Parser)]
#[command(name = "make_log", version)]
struct Args {
    /// Output file.
    #[arg(long)]
    out: String,
    /// Number of still poses, 7..=20000 (20000 poses are about 1e7 rows, 600 MB).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(7..=20_000))]
    poses: u32,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Session style: random, consumer, tremor, still, chamber or batch.
    #[arg(long, default_value = "random")]
    style: String,
    /// Still style: duration, s, up to 100000 (1e7 rows at 100 Hz, 300 MB).
    #[arg(long, default_value_t = 3600.0, value_parser = still_seconds, allow_hyphen_values = true)]
    seconds: f64,
    /// Batch style: number of units, 1..=10000.
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    units: u32,
}

/// A still recording's length: finite, > 0 and at most 100000 s.
fn still_seconds(s: &str) -> Result<f64, String> {
    let v = accel_cal::numbers::positive(s)?;
    if v > 100_000.0 {
        return Err(format!(
            "{v} s is out of range; give at most 100000 s (27.8 h)"
        ));
    }
    Ok(v)
}

/// `println!` that treats a closed stdout (`make_log ... | head -1`) as the reader's
/// choice rather than a panic.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

fn main() -> std::process::ExitCode {
    accel_cal::exit_code(run(&Args::parse()))
}

fn run(a: &Args) -> Result<(), Box<dyn std::error::Error>> {
    // A simulated log must not be written through a link into a real recording.
    if std::fs::symlink_metadata(&a.out).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(format!(
            "--out {} is a symbolic link{}: make_log writes a new simulated file; give another path (nothing was written)",
            a.out,
            std::fs::read_link(&a.out)
                .map(|t| format!(" to {}", t.display()))
                .unwrap_or_default()
        )
        .into());
    }
    if a.style == "still" {
        let truth = accel_cal::write_still_log(&a.out, a.seconds, a.seed)?;
        say!(
            "wrote {} ({} s still, z up); white noise {:.1} counts per sample, bias walk {:.3} counts/sqrt(s)",
            a.out,
            a.seconds,
            truth.0,
            truth.1
        );
        return Ok(());
    }
    if a.style == "chamber" {
        let c = accel_cal::write_chamber_log(&a.out, a.seed, None)?;
        say!(
            "wrote {} (chamber cycle {:?} degC at {} degC/min, {:.1} h at {} Hz, the element lagging {} s); t,ax,ay,az (g),gx,gy,gz (rad/s),temp_c",
            a.out,
            c.set_points_c,
            c.ramp_c_per_min,
            c.duration_s() / 3600.0,
            c.rate_hz,
            c.element_lag_s
        );
        return Ok(());
    }
    if a.style == "batch" {
        let units = accel_cal::write_batch(&a.out, a.units as usize, a.seed)?;
        say!("wrote {} unit logs to {}", units.len(), a.out);
        return Ok(());
    }
    let truth = match a.style.as_str() {
        "random" => write_log_csv(&a.out, a.poses as usize, a.seed)?,
        "consumer" => accel_cal::write_consumer_log(&a.out, a.seed)?,
        "tremor" => accel_cal::write_tremor_log(&a.out, a.seed)?,
        other => {
            return Err(format!(
                "--style {other}: expected random, consumer, tremor, still, chamber or batch"
            )
            .into());
        }
    };
    // Ten significant digits at most: the simulator's values, not their binary expansions
    // (`200.73676799999998`).
    let sig = |v: &f64| twelve_pos::numbers::trimmed(*v, 10);
    let bias: Vec<String> = truth.bias().iter().map(sig).collect();
    say!(
        "wrote {} ({} style); true bias [{}] (units of the log)",
        a.out,
        a.style,
        bias.join(", ")
    );
    say!("true K (units of the log per g), row i = axis i:");
    for row in truth.matrix().row_iter() {
        let cells: Vec<String> = row.iter().map(|v| format!("{:>12}", sig(v))).collect();
        say!("  [{}]", cells.join(", "));
    }
    Ok(())
}
