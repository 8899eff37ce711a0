//! The thermal correction on a held-out leg against PX4's polynomial: fit on one part of
//! a chamber cycle, correct another, and compare each axis's residual with a third-order
//! polynomial of the sensed temperature fitted to the same samples (PX4's model, its
//! least squares as PX4's `process_sensor_caldata.py` fits it).
//!
//! ```text
//! cargo run --release --example thermal_check                  # the simulated cycle
//! cargo run --release --example thermal_check -- --train first.csv --test second.csv \
//!     --rate 100 --temperature-column temp_c [--gyro-columns gx,gy,gz]
//! ```
//! Without files it simulates `make_log --style chamber` (seed `--seed`) and holds out
//! the second cooling (from 10,800 s). Printed per axis: the rms of the residual about
//! its mean per sample and of its one-minute means (the white noise no model removes),
//! ours and PX4's, and their ratio.

use accel_cal::log_args::{GyroArgs, LogArgs};
use accel_cal::thermal_cli::{Sweep, read_sweep};
use clap::Parser;
use twelve_pos::nalgebra::{DMatrix, DVector, Vector3};
use twelve_pos::thermal::{self, OutsideRange, Sensor, SweepSettings};

/// Held-out check of the thermal correction against PX4's cubic.
#[derive(Debug, Parser)]
#[command(name = "thermal_check", version, allow_negative_numbers = true)]
struct Args {
    /// The sweep to fit (default: the simulated cycle's first cooling and heating).
    #[arg(long, requires = "test")]
    train: Option<String>,
    /// The sweep to correct (default: the simulated cycle's second cooling).
    #[arg(long, requires = "train")]
    test: Option<String>,
    /// The temperature column [default: the first named like one].
    #[arg(long)]
    temperature_column: Option<String>,
    /// Seed of the simulated cycle.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    layout: LogArgs,
    #[command(flatten)]
    gyro: GyroArgs,
}

fn main() -> std::process::ExitCode {
    accel_cal::exit_code(run(&Args::parse()))
}

/// The sweeps to fit and to correct.
fn sweeps(a: &Args) -> Result<(Sweep, Sweep), Box<dyn std::error::Error>> {
    let col = a.temperature_column.as_deref();
    if let (Some(train), Some(test)) = (&a.train, &a.test) {
        return Ok((
            read_sweep(train, &a.layout, &a.gyro, col)?,
            read_sweep(test, &a.layout, &a.gyro, col)?,
        ));
    }
    let dir = std::env::temp_dir().join(format!("thermal-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let (full, train) = (dir.join("full.csv"), dir.join("train.csv"));
    let (full, train) = (full.display().to_string(), train.display().to_string());
    accel_cal::write_chamber_log(&full, a.seed, None)?;
    accel_cal::write_chamber_log(&train, a.seed, Some(10_800.0))?;
    let whole = read_sweep(&full, &a.layout, &a.gyro, col)?;
    let first = read_sweep(&train, &a.layout, &a.gyro, col)?;
    let _ = std::fs::remove_dir_all(&dir);
    let from = first.t.len();
    let tail = |v: &[Vector3<f64>]| v[from..].to_vec();
    let test = Sweep {
        t: whole.t[from..].to_vec(),
        temp_c: whole.temp_c[from..].to_vec(),
        accel: tail(&whole.accel),
        gyro: whole.gyro.as_ref().map(|(g, u)| (tail(g), *u)),
        ..whole
    };
    Ok((first, test))
}

/// rms about the mean of `v`, and of its means over `per` samples.
fn spreads(v: &[f64], per: usize) -> (f64, f64) {
    let rms = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len().max(1) as f64).sqrt()
    };
    let means: Vec<f64> = v
        .chunks_exact(per.max(1))
        .map(|c| c.iter().sum::<f64>() / c.len() as f64)
        .collect();
    (rms(v), rms(&means))
}

/// PX4's residual: the reading less a cubic of the sensed temperature fitted (least
/// squares) to the training samples.
fn cubic_residual(train: &Sweep, ytr: &[f64], test: &Sweep, yte: &[f64]) -> Vec<f64> {
    let x = |c: f64| c - 25.0;
    let m = DMatrix::from_fn(ytr.len(), 4, |r, k| x(train.temp_c[r]).powi(k as i32));
    let coef = m
        .svd(true, true)
        .solve(&DVector::from_column_slice(ytr), 1e-12)
        .unwrap_or_else(|_| DVector::zeros(4));
    (0..yte.len())
        .map(|r| {
            yte[r]
                - (0..4)
                    .map(|k| coef[k] * x(test.temp_c[r]).powi(k as i32))
                    .sum::<f64>()
        })
        .collect()
}

fn run(a: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let (train, test) = sweeps(a)?;
    let gyro = train.gyro.as_ref().map(|(g, _)| (g.as_slice(), 1.0));
    let cal = thermal::fit_sweep(
        &train.t,
        &train.temp_c,
        &train.accel,
        gyro,
        SweepSettings::default(),
    )?;
    let dt = (test.t[test.t.len() - 1] - test.t[0]) / (test.t.len() - 1).max(1) as f64;
    let per = (60.0 / dt).round().max(1.0) as usize;
    println!(
        "fitted on {} samples ({:.2}..{:.2} degC, {} legs), corrected {} samples; rms about the mean, per sample | of one-minute means",
        train.t.len(),
        cal.t_min_c,
        cal.t_max_c,
        cal.legs.len(),
        test.t.len()
    );
    let mut sensors = vec![("accel", Sensor::Accelerometer, &train.accel, &test.accel)];
    if let (Some((gtr, _)), Some((gte, _))) = (&train.gyro, &test.gyro) {
        sensors.push(("gyro", Sensor::Gyroscope, gtr, gte));
    }
    for (name, sensor, tr, te) in sensors {
        let mut ours = te.clone();
        cal.correct_series(
            sensor,
            &test.t,
            &test.temp_c,
            &mut ours,
            OutsideRange::Clamp,
        )?;
        for (axis, letter) in ["x", "y", "z"].iter().enumerate() {
            let col = |v: &[Vector3<f64>]| -> Vec<f64> { v.iter().map(|s| s[axis]).collect() };
            let px4 = spreads(&cubic_residual(&train, &col(tr), &test, &col(te)), per);
            let mine = spreads(&col(&ours), per);
            let raw = spreads(&col(te), per);
            println!(
                "  {name} {letter}: ours {:.3e} | {:.3e}   PX4 cubic {:.3e} | {:.3e}   ratio {:.2} | {:.2}   uncorrected {:.3e} | {:.3e}",
                mine.0,
                mine.1,
                px4.0,
                px4.1,
                mine.0 / px4.0,
                mine.1 / px4.1,
                raw.0,
                raw.1
            );
        }
    }
    Ok(())
}
