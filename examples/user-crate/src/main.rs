//! What a user's program looks like: calibrate from a static CSV recording, write the
//! result as JSON, read it back and correct the samples, with `twelve-pos` as the only
//! dependency (vectors and the error model come through its re-exports).
//!
//! ```text
//! cargo run --manifest-path examples/user-crate/Cargo.toml -- SAMPLES.csv TABLE.csv OUT.json
//! ```

use std::process::ExitCode;

use twelve_pos::{
    PositionTable, io, levels,
    nalgebra::Vector3,
    prefilter::Mean,
    solver::{LeastSquares, Solver},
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

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [samples, table, out] = args.as_slice() else {
        eprintln!("usage: user-crate SAMPLES.csv TABLE.csv OUT.json");
        return ExitCode::from(2);
    };
    match run(samples, table, out) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
