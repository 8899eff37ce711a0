//! Shared pieces of the example programs: the simulated paper-like sensor and report
//! printing. Not a library for users; see the `twelve-pos` crate.
#![forbid(unsafe_code)]

pub mod calibrate;
pub mod figures;

use accel_model::{ErrorModel, STANDARD_GRAVITY};
use nalgebra::{Matrix3, Vector3};
use twelve_pos::Calibration;

/// Nominal model of the simulated sensor: outputs in m/s^2, `A = g_n f`.
pub fn nominal_mps2() -> ErrorModel {
    ErrorModel::new(Vector3::zeros(), Matrix3::identity() * STANDARD_GRAVITY).expect("diagonal")
}

/// Raw outputs (m/s^2) of the paper's sensor lying Z up, before calibration (Table 3).
pub const PAPER_TABLE3_BEFORE: [f64; 3] = [0.1764706, 0.7794118, 9.647058];

/// A sensor with the paper's Table 3 errors, outputs in m/s^2: lying Z up it reads exactly
/// Table 3's uncalibrated 0.176, 0.779 and 9.647 m/s^2 (Z scale 1.6 % low), with cross-axis
/// terms of 0.2-0.4 % that the paper does not report.
pub fn paper_like_sensor() -> ErrorModel {
    let g = STANDARD_GRAVITY;
    let k = Matrix3::new(
        1.004, 0.003, -0.002, -0.0025, 0.997, 0.004, 0.0015, -0.003, 0.984,
    ) * g;
    // b = A(Z up) - K e_z, so that the Z-up reading is Table 3's.
    let b = Vector3::from(PAPER_TABLE3_BEFORE) - k.column(2);
    ErrorModel::new(b, k).expect("well conditioned")
}

/// White noise of the simulated sensor, m/s^2 (about 2 mg, a consumer MEMS part at 50 Hz).
pub const PAPER_NOISE_MPS2: f64 = 0.02;

/// Prints bias and `K` with standard deviations, and the truth beside them when known.
pub fn print_calibration(cal: &Calibration, truth: Option<&ErrorModel>, units: &str) {
    println!("method: {}", cal.method);
    let b = cal.model.bias();
    let bs = cal.bias_std;
    println!("bias b ({units}):");
    for i in 0..3 {
        let std = bs.map_or(String::new(), |s| format!(" +- {:.2e}", s[i]));
        let t = truth.map_or(String::new(), |t| {
            format!(
                "   truth {:+.6}  error {:+.2e}",
                t.bias()[i],
                b[i] - t.bias()[i]
            )
        });
        println!("  {}: {:+.6}{std}{t}", ['x', 'y', 'z'][i], b[i]);
    }
    println!("matrix K ({units} per g), row i = axis i:");
    for i in 0..3 {
        let row: Vec<String> = (0..3)
            .map(|j| {
                let std = cal
                    .matrix_std
                    .map_or(String::new(), |s| format!(" +- {:.1e}", s[(i, j)]));
                format!("{:+.6}{std}", cal.model.matrix()[(i, j)])
            })
            .collect();
        println!("  [{}]", row.join(", "));
    }
    if let Some(t) = truth {
        let err = (cal.model.matrix() - t.matrix()).abs().max();
        println!("  largest |K - K_true| = {err:.2e} {units} per g");
    }
    let d = cal.model.decompose();
    println!(
        "scale factors ({units} per g): {:.6} {:.6} {:.6}",
        d.scale.x, d.scale.y, d.scale.z
    );
    if let Some(c) = cal.chi2_reduced {
        println!(
            "reduced chi-square per axis: {:.2} {:.2} {:.2}",
            c.x, c.y, c.z
        );
    }
    if !cal.residuals.is_empty() {
        let worst = cal
            .residuals
            .iter()
            .map(|r| r.abs().max())
            .fold(0.0, f64::max);
        println!("largest residual: {worst:.3e} {units}");
    }
}

/// A consumer MEMS part with outputs in g: 20-40 mg offsets, 1-2 % scale errors,
/// 0.5-1 % cross-axis terms (the hand-held examples' sensor).
pub fn handheld_sensor() -> ErrorModel {
    ErrorModel::new(
        Vector3::new(0.021, -0.034, 0.04),
        Matrix3::new(
            1.012, 0.008, -0.005, -0.006, 0.987, 0.009, 0.004, -0.007, 1.019,
        ),
    )
    .expect("well conditioned")
}

/// Simulates a hand-held session ([`handheld_sensor`], 2 mg noise, 100 Hz, `poses`
/// random poses held 3 s, shaken 1.5 s moves) and writes it as `t,ax,ay,az`. Returns
/// the true model.
pub fn write_log_csv(
    path: &str,
    poses: usize,
    seed: u64,
) -> Result<ErrorModel, Box<dyn std::error::Error>> {
    use accel_model::sim::{SensorSim, random_rotations};
    use rand::{SeedableRng, rngs::StdRng};
    use std::fmt::Write;
    let truth = handheld_sensor();
    let sim = SensorSim::new(truth.clone())
        .with_noise(Vector3::repeat(0.002))
        .with_rate(100.0);
    let mut rng = StdRng::seed_from_u64(seed);
    let rec = sim.continuous_log(
        &random_rotations(poses, &mut rng),
        3.0,
        3.0,
        1.5,
        0.3,
        &mut rng,
    )?;
    let mut text = String::from("t,ax,ay,az\n");
    for (t, a) in rec.t.iter().zip(&rec.samples) {
        writeln!(text, "{t:.2},{:.6},{:.6},{:.6}", a.x, a.y, a.z)?;
    }
    std::fs::write(path, text)?;
    Ok(truth)
}

/// The programs' exit convention: success, or one line `error: ...` on stderr and exit
/// code 1.
pub fn exit_code(result: Result<(), Box<dyn std::error::Error>>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
