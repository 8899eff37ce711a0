//! Samples per second of the whole hand-held path, as `accel-cal log` runs it (reading,
//! detection, the accelerometer's fit and its model choice, and with `--gyro-columns` the
//! gyroscope's fit, its cross-validation and the accelerometer's share), against the
//! log's length: a real MPU-9150 session repeated 1, 2, 4 and 8 times (22 to 176 poses;
//! every other copy backwards, so that the copies join in a pose).
//!
//! ```text
//! cargo run --release --example imu_throughput [-- LOG]
//! ```
//! LOG defaults to `twelve-pos/tests/data/mpu9150-mikoff/imu0.log` (headerless
//! `ax ay az wx wy wz`, 100 Hz). Each figure is the best of three runs in this process.

use std::{process::ExitCode, time::Instant};

use accel_cal::{calibrate, cli};

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let src = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "twelve-pos/tests/data/mpu9150-mikoff/imu0.log".to_string());
    let text = std::fs::read_to_string(&src).map_err(|e| format!("{src}: {e}"))?;
    let rows: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let dir = std::env::temp_dir().join(format!("imu-throughput-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    accel_cal::say(format!(
        "{src}, repeated; best of 3 runs, whole path in one process"
    ));
    accel_cal::say("| samples | path | s | samples per s |");
    accel_cal::say("|---:|---|---:|---:|");
    for copies in [1, 2, 4, 8] {
        let path = dir.join(format!("x{copies}.log"));
        // Every other copy played backwards, its rates negated: each copy starts in the
        // pose where the last one ended, so every move is a real rotation.
        let mut body = String::new();
        for c in 0..copies {
            let order: Vec<&str> = if c % 2 == 0 {
                rows.clone()
            } else {
                rows.iter().rev().copied().collect()
            };
            for r in order {
                let cells: Vec<&str> = r.split_whitespace().collect();
                for (k, cell) in cells.iter().enumerate() {
                    let negate = c % 2 == 1 && k >= 3;
                    let v: f64 = cell
                        .parse()
                        .map_err(|_| format!("{src}: not a number: {cell}"))?;
                    body.push_str(&format!("{} ", if negate { -v } else { v }));
                }
                body.push('\n');
            }
        }
        std::fs::write(&path, body)?;
        let path = path.display().to_string();
        let n = rows.len() * copies;
        for (label, extra) in [
            ("accelerometer", &["--no-gyro"][..]),
            ("with gyroscope", &["--gyro-columns", "4,5,6"][..]),
        ] {
            let argv = [
                &["accel-cal", "log", &path, "--rate", "100", "--quiet"][..],
                extra,
            ]
            .concat();
            let args = cli::calibration(argv)?;
            let mut best = f64::INFINITY;
            for _ in 0..3 {
                let (mut out, mut err) = (Vec::new(), Vec::new());
                let streams = calibrate::Streams::new(&args, &mut out, &mut err, false);
                let start = Instant::now();
                calibrate::run_with(&args, &streams)?;
                best = best.min(start.elapsed().as_secs_f64());
                let said = String::from_utf8_lossy(&err);
                if said.contains("not calibrated") {
                    return Err(format!("{path}: {said}").into());
                }
            }
            accel_cal::say(format!(
                "| {n} | {label} | {best:.3} | {:.0} |",
                n as f64 / best
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

fn main() -> ExitCode {
    accel_cal::exit_code(run())
}
