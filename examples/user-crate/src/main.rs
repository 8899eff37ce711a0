//! What a user's program looks like, with `twelve-pos` as the only dependency (vectors and
//! the error model come through its re-exports): calibrate from a static CSV recording,
//! write the result as JSON, read it back and correct the samples; then, given hand-held
//! logs, run a guided live session on the first (its samples pushed one at a time, as a
//! serial reader would) and a production batch over all of them.
//!
//! ```text
//! cargo run --manifest-path examples/user-crate/Cargo.toml -- SAMPLES.csv TABLE.csv OUT.json [LOG.csv ...]
//! ```

use std::process::ExitCode;

use twelve_pos::{
    PositionTable,
    acceptance::{Limits, run_batch},
    detect::Detector,
    io::{self, LogFormat},
    levels,
    live::{Event, LiveSession},
    nalgebra::Vector3,
    prefilter::Mean,
    session::LogCalibration,
    solver::{LeastSquares, OrientationFree, Solver},
};

fn run(samples: &str, table: &str, out: &str) -> Result<(), Box<dyn std::error::Error>> {
    let table: PositionTable = io::read_positions_csv(table)?;
    let raw = io::read_static_csv(samples, table.len())?;
    let cal = LeastSquares::default().solve(&levels(&Mean, &raw, Some(&table))?)?;
    io::write_calibration_json(out, &cal.to_file())?;

    // Read it back, as firmware tooling would, and correct every sample: f = K^-1 (A - b).
    let model: twelve_pos::accel_model::ErrorModel = io::read_calibration_json(out)?.model()?;
    let mut misfit: f64 = 0.0;
    let mut round_trip: f64 = 0.0;
    for (series, reference) in raw.iter().zip(table.forces()) {
        let corrected: Vec<Vector3<f64>> = series.iter().map(|a| model.correct(a)).collect();
        let mean = corrected.iter().sum::<Vector3<f64>>() / series.len() as f64;
        misfit = misfit.max((mean - reference).abs().max());
        for (a, f) in series.iter().zip(&corrected) {
            round_trip = round_trip.max((cal.model.correct(a) - f).abs().max());
        }
    }
    println!(
        "{samples}: {} positions, bias {:.4?}, largest corrected-level misfit {:.2e} g; wrote {out}",
        table.len(),
        model.bias().as_slice(),
        misfit
    );
    // The JSON must carry the model exactly: correcting with the file's model and with
    // the solver's must agree to rounding (the JSON writes floats round-trip exactly).
    if round_trip > 1e-12 {
        return Err(format!("the JSON model corrects {round_trip:.2e} g differently").into());
    }
    println!("JSON round trip: corrections agree to {round_trip:.1e} g");
    Ok(())
}

/// A guided live session on the log at `path` (sampled at `rate_hz`): every sample pushed
/// as it would arrive, the poses and the target reported as they happen, then solved.
fn live(path: &str, rate_hz: f64) -> Result<(), Box<dyn std::error::Error>> {
    let log = io::read_log(path, &LogFormat::default().with_rate(rate_hz)?)?;
    let mut session = LiveSession::new(Detector::default(), Some(rate_hz))?.with_target(0.5, 12)?;
    let mut poses = 0;
    let mut reached = None;
    for (&t, &a) in log.t.iter().zip(&log.samples) {
        for event in session.push(t, a)? {
            match event {
                Event::Pose(_) => poses += 1,
                Event::TargetReached {
                    predicted_mg,
                    poses,
                } if reached.is_none() => {
                    reached = Some((predicted_mg, poses));
                }
                _ => {}
            }
        }
    }
    // The end of input: a pose still being held counts.
    let last = session.finish()?;
    poses += last.iter().filter(|e| matches!(e, Event::Pose(_))).count();
    let cal = OrientationFree::default().solve(&session.levels())?;
    let Some((mg, at)) = reached else {
        return Err(format!("{path}: the live session never reached 0.5 mg").into());
    };
    println!(
        "live session on {path}: {poses} poses pushed, 0.5 mg reached at pose {at} ({mg:.2} mg), K diagonal {:.4?}",
        cal.model.matrix().diagonal().as_slice()
    );
    Ok(())
}

/// A production batch over the logs: each calibrated from its still poses, judged against
/// a largest predicted norm error of 1 mg.
fn batch(paths: &[String], rate_hz: f64) -> Result<(), Box<dyn std::error::Error>> {
    let format = LogFormat::default().with_rate(rate_hz)?;
    let units = paths.iter().map(|p| (p.clone(), p.as_str()));
    let limits = Limits {
        max_norm_error_mg: Some(1.0),
        ..Limits::default()
    };
    let done = run_batch(
        units,
        |_, path| {
            LogCalibration::default()
                .run_file(path, &format)
                .map(|o| o.calibration)
        },
        &limits,
        None,
    );
    print!("{}", done.summary_csv_with(|e| e.to_string())?);
    if done.failed() > 0 {
        return Err(format!("{} of {} units failed", done.failed(), paths.len()).into());
    }
    println!("batch: {} units passed", paths.len());
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [samples, table, out, logs @ ..] = args.as_slice() else {
        eprintln!("usage: user-crate SAMPLES.csv TABLE.csv OUT.json [LOG ...] (logs at 100 Hz)");
        return ExitCode::from(2);
    };
    let result = run(samples, table, out).and_then(|()| match logs {
        [] => Ok(()),
        [first, ..] => live(first, 100.0).and_then(|()| batch(logs, 100.0)),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
