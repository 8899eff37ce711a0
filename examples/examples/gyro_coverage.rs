//! Are the gyroscope's stated errors honest? Simulated hand-held sessions with known
//! gyroscope errors (issue 20's must-show): per seed 20-30 random poses held 2 s (the
//! first 3 s), moves of 1-2 s with a hand's speed profile (raised cosine: slow start and
//! stop), a consumer accelerometer (4 mg noise, 1-2 % scale, up to 1 % cross-axis terms,
//! up to 50 mg bias) calibrated from the same session, and a gyroscope with scale errors
//! of 0.5-3 %, cross-axis and triad-rotation terms up to 1 deg, a bias up to 2 deg/s and
//! 0.002 rad/s white noise, 100 Hz. For each of the 12 parameters (`K_g` and the bias),
//! the share of seeds whose error is within 3 stated sd (the fit's sd with the
//! accelerometer's contribution in quadrature, as `accel-cal log` writes it), and the
//! per-move residual against what the noise predicts.
//!
//! ```text
//! cargo run --release --example gyro_coverage -- [--seeds 200]
//! ```

use accel_model::{ErrorModel, sim::random_rotations};
use clap::Parser;
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{RngExt, SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};
use twelve_pos::{
    detect::Detector,
    gyro,
    io::Log,
    levels,
    prefilter::Mean,
    solver::{OrientationFree, Solver},
};

/// Coverage of the gyroscope's stated errors on simulated sessions.
#[derive(Debug, Parser)]
#[command(name = "gyro_coverage", version)]
struct Args {
    /// Number of simulated sessions (seeds 0..N).
    #[arg(long, default_value_t = 200)]
    seeds: u64,
}

/// Sample period (s), accelerometer noise (g) and gyroscope noise (rad/s) per sample.
const DT: f64 = 0.01;
const ACCEL_NOISE: f64 = 0.004;
const GYRO_NOISE: f64 = 0.002;

/// One simulated session and its truth.
struct Session {
    t: Vec<f64>,
    accel: Vec<Vector3<f64>>,
    gyro: Vec<Vector3<f64>>,
    k_g: Matrix3<f64>,
    b_g: Vector3<f64>,
    /// Per move, the noise-predicted variance of each component of the carried direction
    /// perpendicular to gravity (rad^2).
    move_var: Vec<f64>,
}

fn uniform(rng: &mut StdRng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// The truth of one seed: a lower-triangular accelerometer (so that its calibrated frame,
/// the orientation-free fit's, is the body frame) and a full gyroscope matrix.
fn truth(rng: &mut StdRng) -> (ErrorModel, Matrix3<f64>, Vector3<f64>) {
    let sign = |rng: &mut StdRng| if rng.random::<bool>() { 1.0 } else { -1.0 };
    let mut k_a = Matrix3::identity();
    for i in 0..3 {
        k_a[(i, i)] = 1.0 + sign(rng) * uniform(rng, 0.01, 0.02);
        for j in 0..i {
            k_a[(i, j)] = uniform(rng, -0.01, 0.01);
        }
    }
    let b_a = Vector3::from_fn(|_, _| uniform(rng, -0.05, 0.05));
    let accel = ErrorModel::new(b_a, k_a).expect("well conditioned");
    let one_deg = 1f64.to_radians();
    let k_g = Matrix3::from_fn(|i, j| {
        if i == j {
            1.0 + sign(rng) * uniform(rng, 0.005, 0.03)
        } else {
            uniform(rng, -one_deg, one_deg)
        }
    });
    let b_g = Vector3::from_fn(|_, _| uniform(rng, -2.0, 2.0).to_radians());
    (accel, k_g, b_g)
}

fn session(seed: u64) -> Session {
    let mut rng = StdRng::seed_from_u64(seed);
    let (accel, k_g, b_g) = truth(&mut rng);
    let poses = 20 + (rng.random::<u64>() % 11) as usize;
    let rs = random_rotations(poses, &mut rng);
    let (na, ng) = (
        Normal::new(0.0, ACCEL_NOISE).unwrap(),
        Normal::new(0.0, GYRO_NOISE).unwrap(),
    );
    let mut s = Session {
        t: Vec::new(),
        accel: Vec::new(),
        gyro: Vec::new(),
        k_g,
        b_g,
        move_var: Vec::new(),
    };
    let push = |s: &mut Session, r: &Rotation3<f64>, w: Vector3<f64>, rng: &mut StdRng| {
        let n3 = |d: &Normal<f64>, rng: &mut StdRng| Vector3::from_fn(|_, _| d.sample(rng));
        s.t.push(s.t.len() as f64 * DT);
        let f = r.inverse() * Vector3::z();
        s.accel.push(accel.measure(&f) + n3(&na, rng));
        s.gyro.push(b_g + k_g * w + n3(&ng, rng));
    };
    for (i, r) in rs.iter().enumerate() {
        let hold = if i == 0 { 3.0 } else { 2.0 };
        let held = (hold / DT) as usize;
        for _ in 0..held {
            push(&mut s, r, Vector3::zeros(), &mut rng);
        }
        let Some(next) = rs.get(i + 1) else { break };
        // R(t) = R_i exp(s(t) W), s rising from 0 to 1 as a raised cosine over the move:
        // body rate s'(t) W, slow at both ends as a hand moves.
        let big_w = (r.inverse() * next).scaled_axis();
        // A whole number of samples, so that the rates integrate to the turn.
        let steps = (uniform(&mut rng, 1.0, 2.0) / DT).round() as usize;
        let move_s = steps as f64 * DT;
        for j in 0..steps {
            let u = (j as f64 + 0.5) / steps as f64;
            let s_u = 0.5 * (1.0 - (std::f64::consts::PI * u).cos());
            let rate = 0.5 * std::f64::consts::PI * (std::f64::consts::PI * u).sin() / move_s;
            let at = *r * Rotation3::from_scaled_axis(big_w * s_u);
            push(&mut s, &at, big_w * rate, &mut rng);
        }
        // Noise predicted for the carried direction: the rate noise integrated over the
        // move, and each pose's direction from its mean (about `held` samples, less the
        // detector's trim).
        let dir = (ACCEL_NOISE / accel.matrix()[(0, 0)]).powi(2) / held as f64;
        s.move_var
            .push(GYRO_NOISE.powi(2) * DT * move_s + 2.0 * dir);
    }
    s
}

/// Per seed: the 12 z-scores (K_g row-major, then the bias) and the per-move residual's
/// rms over the noise's prediction (NaN when poses were merged); the reason when the
/// session was not calibrated.
fn score(seed: u64) -> Result<([f64; 12], f64), String> {
    let s = session(seed);
    let log = Log {
        t: s.t.clone(),
        samples: s.accel.clone(),
    };
    let found = Detector::default()
        .detect(&log)
        .map_err(|e| e.to_string())?;
    // Two poses of about one orientation may be found as one (the move between is slow);
    // the gyroscope is calibrated on what was found, the residual compared only when every
    // pose was.
    let whole = found.len() == s.move_var.len() + 1;
    let series: Vec<&[_]> = found
        .iter()
        .map(|iv| &log.samples[iv.start..iv.end])
        .collect();
    let lv = levels(&Mean, &series, None).map_err(|e| e.to_string())?;
    let cal = OrientationFree::default()
        .solve(&lv)
        .map_err(|e| e.to_string())?;
    let g = gyro::calibrate(&s.t, &s.gyro, &found, |a| cal.model.correct(a), 1.0)
        .map_err(|e| e.to_string())?;
    let extra = gyro::accel_contribution(&s.t, &s.gyro, &found, &cal, 1.0, &g)
        .map_err(|e| e.to_string())?
        .unwrap_or_else(Matrix3::zeros);
    let mut z = [0.0; 12];
    for i in 0..3 {
        for j in 0..3 {
            let sd = g.matrix_std[(i, j)].hypot(extra[(i, j)]);
            z[3 * i + j] = (g.matrix[(i, j)] - s.k_g[(i, j)]) / sd;
        }
        z[9 + i] = (g.bias[i] - s.b_g[i]) / g.bias_std[i];
    }
    // The residual angle has two perpendicular components, each of the predicted variance.
    let ratio2 = g
        .moves
        .iter()
        .zip(&s.move_var)
        .map(|(m, v)| m.after_deg.to_radians().powi(2) / (2.0 * v))
        .sum::<f64>()
        / g.moves.len() as f64;
    Ok((z, if whole { ratio2.sqrt() } else { f64::NAN }))
}

fn main() {
    let args = Args::parse();
    let names = [
        "K_g xx", "K_g xy", "K_g xz", "K_g yx", "K_g yy", "K_g yz", "K_g zx", "K_g zy", "K_g zz",
        "b_g x", "b_g y", "b_g z",
    ];
    let mut within = [0usize; 12];
    let mut z2 = [0.0; 12];
    let (mut done, mut ratios) = (0usize, Vec::new());
    for seed in 0..args.seeds {
        match score(seed) {
            Ok((z, ratio)) => {
                done += 1;
                if ratio.is_finite() {
                    ratios.push(ratio);
                }
                for k in 0..12 {
                    within[k] += usize::from(z[k].abs() < 3.0);
                    z2[k] += z[k] * z[k];
                }
            }
            Err(e) => println!("seed {seed}: not calibrated: {e}"),
        }
    }
    println!(
        "{done} of {} sessions calibrated; per parameter: seeds within 3 stated sd, rms z",
        args.seeds
    );
    println!("| parameter | within 3 sd | rms z |");
    println!("|---|---:|---:|");
    for k in 0..12 {
        println!(
            "| {} | {:.1} % | {:.2} |",
            names[k],
            100.0 * within[k] as f64 / done.max(1) as f64,
            (z2[k] / done.max(1) as f64).sqrt()
        );
    }
    ratios.sort_by(f64::total_cmp);
    let median = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
    println!(
        "per-move residual over the noise's prediction ({} sessions with every pose found): median {median:.2}, range {:.2}-{:.2}",
        ratios.len(),
        ratios.first().copied().unwrap_or(f64::NAN),
        ratios.last().copied().unwrap_or(f64::NAN)
    );
}
