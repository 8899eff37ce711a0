//! Shared pieces of the example programs: the simulated paper-like sensor and report
//! printing. Not a library for users; see the `twelve-pos` crate.
#![forbid(unsafe_code)]

pub mod allan;
pub mod apply;
pub mod batch;
pub mod calibrate;
pub mod convert;
pub mod figures;
pub mod live;
pub mod log_args;
pub mod numbers;
pub mod outputs;

use accel_model::{ErrorModel, STANDARD_GRAVITY};
use nalgebra::{Matrix3, Vector3};
use twelve_pos::Calibration;

/// `writeln!` into a report `String` (formatting into a `String` cannot fail).
macro_rules! out {
    ($o:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($o, $($arg)*);
    }};
}

/// Nominal model of the simulated sensor: outputs in m/s^2, `A = g_n f`.
pub fn nominal_mps2() -> ErrorModel {
    ErrorModel::new(Vector3::zeros(), Matrix3::identity() * STANDARD_GRAVITY).expect("diagonal")
}

pub use accel_model::sim::{
    PAPER_NOISE_MPS2, PAPER_TABLE3_BEFORE, handheld_sensor, paper_like_sensor,
};

/// Bias and `K` with standard deviations, and the truth beside them when known, as the
/// lines of a report (the program prints them to stdout, or stderr when the JSON goes
/// to stdout).
pub fn calibration_text(cal: &Calibration, truth: Option<&ErrorModel>, units: &str) -> String {
    let mut o = String::new();
    out!(o, "method: {}", cal.method);
    let b = cal.model.bias();
    let bs = cal.bias_std;
    out!(o, "bias b ({units}):");
    for i in 0..3 {
        let std = bs.map_or(String::new(), |s| format!(" +- {:.2e}", s[i]));
        let t = truth.map_or(String::new(), |t| {
            format!(
                "   truth {:+.6}  error {:+.2e}",
                t.bias()[i],
                b[i] - t.bias()[i]
            )
        });
        out!(o, "  {}: {:+.6}{std}{t}", ['x', 'y', 'z'][i], b[i]);
    }
    out!(o, "matrix K ({units} per g), row i = axis i:");
    for i in 0..3 {
        let row: Vec<String> = (0..3)
            .map(|j| {
                let std = cal
                    .matrix_std
                    .map_or(String::new(), |s| format!(" +- {:.1e}", s[(i, j)]));
                format!("{:+.6}{std}", cal.model.matrix()[(i, j)])
            })
            .collect();
        out!(o, "  [{}]", row.join(", "));
    }
    if let Some(t) = truth {
        let err = (cal.model.matrix() - t.matrix()).abs().max();
        out!(o, "  largest |K - K_true| = {err:.2e} {units} per g");
    }
    let d = cal.model.decompose();
    out!(
        o,
        "scale factors ({units} per g): {:.6} {:.6} {:.6}",
        d.scale.x,
        d.scale.y,
        d.scale.z
    );
    if let Some(c) = cal.chi2_reduced {
        out!(
            o,
            "reduced chi-square per axis: {:.2} {:.2} {:.2}",
            c.x,
            c.y,
            c.z
        );
    }
    if let Some(q) = &cal.quality {
        o.push_str(&quality_text(q));
    }
    if !cal.norm_residuals.is_empty() {
        let worst = cal
            .norm_residuals
            .iter()
            .map(|r| r.abs())
            .fold(0.0, f64::max);
        out!(
            o,
            "largest norm residual: {:.3} mg ({} poses, {} degrees of freedom: with few poses this says little; see the leave-one-out figures)",
            worst * 1e3,
            cal.norm_residuals.len(),
            cal.quality.as_ref().map_or(0, |q| q.dof)
        );
    }
    if !cal.residuals.is_empty() {
        let worst = cal
            .residuals
            .iter()
            .map(|r| r.abs().max())
            .fold(0.0, f64::max);
        out!(o, "largest residual: {worst:.3e} {units}");
    }
    o
}

/// The quality of an orientation-free fit as report lines: noise scale, parameter
/// table, predicted norm error, model choice.
pub fn quality_text(q: &twelve_pos::quality::FitQuality) -> String {
    let mut o = String::new();
    use twelve_pos::quality::NoiseSource;
    let source = match q.noise_source {
        NoiseSource::WithinPose if q.extra_pose_sd_mg > 0.0 => {
            "within-pose scatter and the extra error per pose below"
        }
        NoiseSource::WithinPose => "within-pose scatter (residuals consistent with it)",
        NoiseSource::Residuals => "residuals (larger than the within-pose scatter allows)",
    };
    out!(
        o,
        "model {} ({} poses, {} dof, chi-square {:.2}); noise scale from the {source}, factor {:.2}",
        q.model_label(),
        q.poses,
        q.dof,
        q.chi2,
        q.noise_scale
    );
    if q.extra_pose_sd_mg > 0.0 {
        out!(
            o,
            "extra error per pose {:.3} mg beyond its within-pose scatter (settling, temperature, the hand, model misfit), in the weights and every stated error",
            q.extra_pose_sd_mg
        );
    }
    out!(o, "parameters (lower-triangular frame):");
    for p in &q.parameters {
        if p.fitted {
            out!(
                o,
                "  {:15} {:+.6e} +- {:.2e} {:20} ({:.3} mg at 1 g)",
                p.name,
                p.value,
                p.std,
                p.unit,
                p.std_g * 1e3
            );
        } else {
            out!(o, "  {:15} not fitted (model {})", p.name, q.model.name());
        }
    }
    let e = &q.predicted_norm_error;
    out!(
        o,
        "predicted norm error over the sphere (1 sigma, from the parameter covariance): rms {:.3} mg, largest {:.3} mg towards ({:+.2}, {:+.2}, {:+.2})",
        e.rms_mg,
        e.max_mg,
        e.worst_direction[0],
        e.worst_direction[1],
        e.worst_direction[2]
    );
    if let Some(choice) = &q.model_choice {
        out!(
            o,
            "model choice (auto, by the evidence): {}",
            choice.label()
        );
        for c in &choice.candidates {
            let f = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.3} mg"));
            let e = c
                .log_evidence
                .map_or(String::new(), |e| format!(", log-evidence {e:.1}"));
            out!(
                o,
                "  {:5}: leave-one-pose-out rms {}, predicted rms {}, score {}{e}{}",
                c.label(),
                f(c.loo_rms_mg),
                f(c.predicted_rms_mg),
                f(c.score_mg),
                c.note.as_ref().map_or(String::new(), |n| format!(" ({n})"))
            );
        }
        if choice.chosen == twelve_pos::quality::NormModel::Scale {
            out!(
                o,
                "  note: the scale model's predicted figure leaves out the cross-axis terms it does not fit; its leave-one-out figure includes them at the recorded poses"
            );
        }
    }
    o
}

/// Warnings (for stderr) about weakly determined parameters, with the poses that fix them.
pub fn weak_warnings(cal: &Calibration) -> Vec<String> {
    let Some(q) = &cal.quality else {
        return Vec::new();
    };
    q.weak
        .iter()
        .map(|w| {
            let size = w
                .std_g
                .map_or("undetermined".into(), |s| format!("+-{s:.1e}"));
            format!(
                "warning: {} weakly determined: {size}; {}",
                w.name, w.advice
            )
        })
        .collect()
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
    twelve_pos::io::write_file(path, text)?;
    Ok(truth)
}

/// Simulates a typical consumer hand-held session
/// ([`accel_model::sim::consumer_counts_sensor`], 36 s still start, nine poses of 2 s:
/// each axis up and down and tilts in the x-z and y-z planes, 2 deg hand placement, 1 s
/// moves) and writes it as another tool would: metadata lines, `ax,ay,az,gx,gy,gz`
/// (counts; the gyro columns are filler), no time column. Returns the true model.
pub fn write_consumer_log(path: &str, seed: u64) -> Result<ErrorModel, Box<dyn std::error::Error>> {
    use accel_model::sim::{consumer_counts_sensor, consumer_hand_session};
    use rand::{SeedableRng, rngs::StdRng};
    use std::fmt::Write;
    let sim = consumer_counts_sensor();
    let mut rng = StdRng::seed_from_u64(seed);
    let plan = consumer_hand_session(&mut rng);
    let rec = sim.hand_session(&plan, &mut rng)?;
    let mut text = format!(
        "IMU logger 1.4 (simulated), MPU6050 +-2g, 100 Hz\nseed {seed}\n\nax,ay,az,gx,gy,gz\n"
    );
    for (k, a) in rec.samples.iter().enumerate() {
        writeln!(
            text,
            "{},{},{},{},{},{}",
            a.x,
            a.y,
            a.z,
            k % 7,
            -((k % 5) as i64),
            3
        )?;
    }
    twelve_pos::io::write_file(path, text)?;
    Ok(sim.model().clone())
}

/// A sensor unlike the default: a low-noise part (1e-4 g per axis, output in g) held by a
/// hand with 2 mg of tremor whose amplitude wanders over a second, 16 random poses held
/// 5 s with 1.5 s moves, the log starting in a move (the first pose cut to its last
/// 0.5 s), written as `time_ms,ax,ay,az` with the time in milliseconds. Read it with
/// `calibrate --log F --time-column time_ms --time-unit ms`. Returns the true model.
pub fn write_tremor_log(path: &str, seed: u64) -> Result<ErrorModel, Box<dyn std::error::Error>> {
    use accel_model::sim::{HandSession, SensorSim, random_rotations};
    use rand::{SeedableRng, rngs::StdRng};
    use std::fmt::Write;
    let truth = handheld_sensor();
    let sim = SensorSim::new(truth.clone())
        .with_noise(Vector3::repeat(1e-4))
        .with_rate(100.0);
    let mut rng = StdRng::seed_from_u64(seed);
    let plan = HandSession::new(random_rotations(16, &mut rng), 5.0, 5.0)
        .with_moves(1.5, 0.2, true)
        .with_tremor(2e-3);
    let rec = sim.hand_session(&plan, &mut rng)?;
    let start = rec.t.iter().position(|&t| t >= 4.5).unwrap_or(0);
    let mut text = String::from("time_ms,ax,ay,az\n");
    for (t, a) in rec.t[start..].iter().zip(&rec.samples[start..]) {
        writeln!(
            text,
            "{:.1},{},{},{}",
            (t - rec.t[start]) * 1e3,
            a.x,
            a.y,
            a.z
        )?;
    }
    twelve_pos::io::write_file(path, text)?;
    Ok(truth)
}

/// Simulates one production unit: a consumer part (16384 counts per g, 4 mg noise,
/// 1-count quantisation, 100 Hz) with the true model `model` (counts), held through the
/// consumer session of nine poses, written as `t,ax,ay,az` (s, counts).
pub fn write_unit_log(
    path: &str,
    model: ErrorModel,
    seed: u64,
) -> Result<(), Box<dyn std::error::Error>> {
    use accel_model::sim::{SensorSim, consumer_hand_session};
    use rand::{SeedableRng, rngs::StdRng};
    use std::fmt::Write;
    let sim = SensorSim::new(model)
        .with_noise(Vector3::repeat(0.004 * 16384.0))
        .with_quantization(1.0)
        .with_rate(100.0);
    let mut rng = StdRng::seed_from_u64(seed);
    let rec = sim.hand_session(&consumer_hand_session(&mut rng), &mut rng)?;
    let mut text = String::from("t,ax,ay,az\n");
    for (k, a) in rec.samples.iter().enumerate() {
        writeln!(text, "{:.2},{},{},{}", k as f64 * 0.01, a.x, a.y, a.z)?;
    }
    twelve_pos::io::write_file(path, text)?;
    Ok(())
}

/// Simulates the consumer part ([`accel_model::sim::consumer_counts_sensor`]) lying z up
/// for `seconds` with a 10 ug/sqrt(s) bias random walk and writes `t,ax,ay,az` (s,
/// counts) at 100 Hz. Returns the true white noise per sample and the walk (counts,
/// counts/sqrt(s)).
pub fn write_still_log(
    path: &str,
    seconds: f64,
    seed: u64,
) -> Result<(f64, f64), Box<dyn std::error::Error>> {
    use rand::{SeedableRng, rngs::StdRng};
    use std::fmt::Write;
    let walk = 10e-6 * 16384.0;
    let sim = accel_model::sim::consumer_counts_sensor().with_bias_drift(walk);
    let n = (seconds * sim.rate_hz()).round() as usize;
    let mut rng = StdRng::seed_from_u64(seed);
    let rec = sim.static_session(&[Vector3::z()], n, &mut rng)?;
    let mut text = String::with_capacity(n * 24);
    text.push_str("t,ax,ay,az\n");
    for (k, a) in rec.samples[0].iter().enumerate() {
        writeln!(
            text,
            "{:.2},{},{},{}",
            k as f64 / sim.rate_hz(),
            a.x,
            a.y,
            a.z
        )?;
    }
    twelve_pos::io::write_file(path, text)?;
    Ok((sim.noise_std().x, walk))
}

/// What a simulated batch unit is meant to show in the summary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnitKind {
    /// Within the limits of [`BATCH_LIMITS`].
    Good,
    /// A bias of 0.15 g on one axis (limit 0.1 g).
    BiasOut,
    /// A scale factor 8 % off nominal on one axis (limit 5 %).
    ScaleOut,
    /// A corrupted cell on line 500.
    BadCell,
    /// An empty file.
    Empty,
    /// A log in motion from the start (no still period).
    Motion,
}

/// The acceptance limits the simulated batch is made for: `--max-bias 0.1
/// --max-scale-error 0.05 --max-norm-error-mg 10 --nominal-scale 16384`.
pub const BATCH_LIMITS: [&str; 8] = [
    "--max-bias",
    "0.1",
    "--max-scale-error",
    "0.05",
    "--max-norm-error-mg",
    "10",
    "--nominal-scale",
    "16384",
];

/// Writes `count` simulated unit logs into `dir` (`unit-000.csv` ...): per 20 units, 15
/// good ones (bias within +-0.05 g, scale within +-2 %, cross-axis within +-1 %), one
/// of each out-of-limit kind and one of each malformed kind. Returns each unit's name
/// and kind.
pub fn write_batch(
    dir: &str,
    count: usize,
    seed: u64,
) -> Result<Vec<(String, UnitKind)>, Box<dyn std::error::Error>> {
    use rand::{RngExt, SeedableRng, rngs::StdRng};
    std::fs::create_dir_all(dir).map_err(|e| format!("{dir}: {e}"))?;
    let kinds = [
        UnitKind::BiasOut,
        UnitKind::ScaleOut,
        UnitKind::BadCell,
        UnitKind::Empty,
        UnitKind::Motion,
    ];
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(count);
    for u in 0..count {
        let kind = if u % 20 < 15 {
            UnitKind::Good
        } else {
            kinds[u % 20 - 15]
        };
        let name = format!("unit-{u:03}");
        let path = format!("{dir}/{name}.csv");
        let lsb = 16384.0;
        let mut bias = Vector3::from_fn(|_, _| rng.random_range(-0.05..0.05));
        let mut scale = Vector3::from_fn(|_, _| 1.0 + rng.random_range(-0.02..0.02));
        let axis = u % 3;
        match kind {
            UnitKind::BiasOut => bias[axis] = 0.15,
            UnitKind::ScaleOut => scale[axis] = 1.08,
            _ => {}
        }
        let m = Matrix3::from_fn(|i, j| {
            if i == j {
                1.0
            } else {
                rng.random_range(-0.01..0.01)
            }
        });
        let model = ErrorModel::new(bias * lsb, Matrix3::from_diagonal(&scale) * m * lsb)?;
        match kind {
            UnitKind::Empty => twelve_pos::io::write_file(&path, "")?,
            UnitKind::Motion => {
                use std::fmt::Write;
                let mut text = String::from("t,ax,ay,az\n");
                for k in 0..3000 {
                    let a = 0.002 * k as f64;
                    let f = Vector3::new(a.sin(), (0.7 * a).sin() * a.cos(), a.cos());
                    let r = model.measure(&f);
                    writeln!(
                        text,
                        "{:.2},{:.0},{:.0},{:.0}",
                        k as f64 * 0.01,
                        r.x,
                        r.y,
                        r.z
                    )?;
                }
                twelve_pos::io::write_file(&path, text)?;
            }
            _ => {
                write_unit_log(&path, model, seed.wrapping_add(u as u64))?;
                if kind == UnitKind::BadCell {
                    let text = std::fs::read_to_string(&path)?;
                    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
                    lines[499] = "4.98,12,oops,16001".into();
                    twelve_pos::io::write_file(&path, lines.join("\n") + "\n")?;
                }
            }
        }
        out.push((name, kind));
    }
    Ok(out)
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
