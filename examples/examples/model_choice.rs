//! How the automatic model choice does on typical consumer sessions (the README's
//! section 4 figures): 200 simulated MPU-6050 class sessions (raw counts, 4 mg noise,
//! 100 Hz, 36 s still start, nine 2 s poses: each axis up and down, tilts in the x-z and
//! y-z planes, 2 deg hand placement), detected at the default settings, solved with each
//! rule; norm error of each result over 2000 fresh directions, noise-free readings.
//!
//! ```text
//! cargo run --release --example model_choice -- [--sessions 200]
//! ```

use accel_model::{
    ErrorModel,
    sim::{consumer_counts_sensor, consumer_hand_session, random_rotations},
};
use clap::Parser;
use nalgebra::{Matrix3, Vector3};
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{
    detect::Detector,
    io::Log,
    quality::NormModel,
    solver::{ModelSelection, OrientationFree, Solver},
};

/// The orientation-free model choice (auto, full, scale) on simulated consumer sessions.
#[derive(Debug, Parser)]
#[command(name = "model_choice", version)]
struct Args {
    /// Number of simulated sessions (seeds 0..N).
    #[arg(long, default_value_t = 200)]
    sessions: u64,
}

fn main() -> std::process::ExitCode {
    accel_cal::exit_code(run(&Args::parse()))
}

/// The mean square norm error (mg^2) of a calibration of `truth` over 2000 directions.
fn mean_square_mg2(truth: ErrorModel) -> impl Fn(&ErrorModel) -> f64 {
    let dirs: Vec<Vector3<f64>> = random_rotations(2000, &mut StdRng::seed_from_u64(5))
        .iter()
        .map(|r| r.inverse() * Vector3::z())
        .collect();
    move |m: &ErrorModel| {
        dirs.iter()
            .map(|f| (m.correct(&truth.measure(f)).norm() - 1.0).powi(2))
            .sum::<f64>()
            / dirs.len() as f64
            * 1e6
    }
}

/// The detected poses' levels of simulated consumer session `seed`.
fn session_levels(
    sim: &accel_model::sim::SensorSim,
    seed: u64,
) -> Result<Vec<twelve_pos::Level>, Box<dyn std::error::Error>> {
    let mut rng = StdRng::seed_from_u64(seed);
    let plan = consumer_hand_session(&mut rng);
    let rec = sim.hand_session(&plan, &mut rng)?;
    let log = Log {
        t: rec.t,
        samples: rec.samples,
    };
    Ok(Detector::default()
        .detect(&log)?
        .into_iter()
        .map(|i| i.level)
        .collect())
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let sim = consumer_counts_sensor();
    let truth = sim.model().clone();
    let ms = mean_square_mg2(truth);
    let nominal = ErrorModel::new(Vector3::zeros(), Matrix3::identity() * 16384.0)?;
    let n = args.sessions;
    let (mut loo_picks_full, mut auto_picks_full) = (0, 0);
    let (mut e_loo, mut e_auto, mut e_scale, mut e_full, mut n_full) = (0.0, 0.0, 0.0, 0.0, 0);
    for seed in 0..n {
        let lv = session_levels(&sim, seed)?;
        let auto = OrientationFree::default().solve(&lv)?;
        let fixed = |m| {
            OrientationFree::default()
                .with_model(ModelSelection::Fixed(m))
                .solve(&lv)
        };
        let scale = fixed(NormModel::Scale)?;
        let full = fixed(NormModel::Full);
        let choice = auto
            .quality
            .as_ref()
            .and_then(|q| q.model_choice.clone())
            .ok_or("auto fit without a model choice")?;
        if choice.chosen == NormModel::Full {
            auto_picks_full += 1;
        }
        e_auto += ms(&auto.model);
        e_scale += ms(&scale.model);
        let loo = |m: NormModel| {
            choice
                .candidates
                .iter()
                .find(|c| c.model == m)
                .and_then(|c| c.loo_rms_mg)
        };
        match (&full, loo(NormModel::Full), loo(NormModel::Scale)) {
            (Ok(f), Some(lf), Some(ls)) if lf < ls => {
                loo_picks_full += 1;
                e_loo += ms(&f.model);
            }
            _ => e_loo += ms(&scale.model),
        }
        if let Ok(f) = &full {
            e_full += ms(&f.model);
            n_full += 1;
        }
    }
    let rms = |s: f64, k: u64| (s / k as f64).sqrt();
    println!("{n} consumer sessions; rms norm error over sessions and 2000 directions:");
    println!("| rule | full chosen | norm error (mg rms) |");
    println!("|---|---:|---:|");
    println!(
        "| uncalibrated (bias 0, 16384 counts per g) | | {:.1} |",
        ms(&nominal).sqrt()
    );
    println!(
        "| always full (where determined: {n_full} of {n}) | {n_full} | {:.3} |",
        rms(e_full, n_full)
    );
    println!("| always scale | 0 | {:.3} |", rms(e_scale, n));
    println!(
        "| leave-one-out alone | {loo_picks_full} | {:.3} |",
        rms(e_loo, n)
    );
    println!(
        "| auto: cross-axis prior, width by the evidence (scale model as width 0) | {auto_picks_full} | {:.3} |",
        rms(e_auto, n)
    );
    Ok(())
}
