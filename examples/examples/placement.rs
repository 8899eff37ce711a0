//! What placement error does to each solver, and what a user without a turntable should
//! do. Simulated sensor in g (20-40 mg offsets, 1-2 % scale, 0.5-1 % cross-axis), 2 mg
//! white noise, 2000 samples per position, placement error of sigma degrees per axis.
//!
//! ```text
//! cargo run --release --example placement -- [--sessions 10] [--seed 1]
//! ```
//! Metrics, RMS over sessions: bias error (mg); largest |K - K_true| (per mille of 1 g);
//! norm error | |f| - 1 | on 200 held-out orientations, noise-free (mg); roll and pitch RMSE
//! on an exact turntable sweep of -60..60 degrees (degrees).

use accel_cal::handheld_sensor;
use accel_model::{
    ErrorModel,
    sim::{SensorSim, random_rotations},
};
use attitude::sweep::{self, Axis, SweepTable};
use clap::Parser;
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{
    PositionTable, levels,
    prefilter::Mean,
    solver::{Ferraris, LeastSquares, OrientationFree, Paper, Solver},
};

/// What placement error does to each solver, and what to do without a turntable
/// (simulated sessions).
#[derive(Debug, Parser)]
#[command(name = "placement", version)]
struct Args {
    /// Sessions per cell.
    #[arg(long, default_value_t = 10)]
    sessions: usize,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

#[derive(Default, Clone, Copy)]
struct Acc {
    bias: f64,
    k: f64,
    norm: f64,
    roll: f64,
    pitch: f64,
    n: usize,
}

fn evaluate(cal: &ErrorModel, truth: &ErrorModel, held_out: &[Vector3<f64>]) -> [f64; 5] {
    let bias = (cal.bias() - truth.bias()).norm() * 1e3;
    let k = (cal.matrix() - truth.matrix()).abs().max() * 1e3;
    let norm = (held_out
        .iter()
        .map(|f| (cal.correct(&truth.measure(f)).norm() - 1.0).powi(2))
        .sum::<f64>()
        / held_out.len() as f64)
        .sqrt()
        * 1e3;
    let exact = SensorSim::new(truth.clone());
    let mut rng = StdRng::seed_from_u64(0);
    let angles = sweep::paper_angles();
    let roll = sweep::simulate(&exact, Axis::Roll, &angles, 1, &mut rng).expect("valid");
    let pitch = sweep::simulate(&exact, Axis::Pitch, &angles, 1, &mut rng).expect("valid");
    let r = SweepTable::evaluate(Axis::Roll, &roll, cal, cal)
        .rmse_after()
        .to_degrees();
    let p = SweepTable::evaluate(Axis::Pitch, &pitch, cal, cal)
        .rmse_after()
        .to_degrees();
    [bias, k, norm, r, p]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = Args::parse();
    let truth = handheld_sensor();
    let mut rng = StdRng::seed_from_u64(a.seed);
    let held_out: Vec<Vector3<f64>> = random_rotations(200, &mut rng)
        .iter()
        .map(|r| r.inverse() * Vector3::z())
        .collect();
    println!(
        "| positions | placement (deg) | method | bias err (mg) | max K err (1e-3) | norm err (mg) | roll RMSE (deg) | pitch RMSE (deg) |"
    );
    println!("|---|---:|---|---:|---:|---:|---:|---:|");
    let designs = [PositionTable::paper_twelve(), PositionTable::cube_26()];
    for table in &designs {
        for sigma in [0.0, 0.5, 1.0, 2.0, 5.0] {
            let (paper, ls, of) = (
                Paper::default(),
                LeastSquares::default(),
                OrientationFree::default(),
            );
            let mut solvers: Vec<&dyn Solver> = vec![&ls, &Ferraris, &of];
            if table.len() == 12 {
                // The paper's groups exist only on its own table.
                solvers.insert(0, &paper);
            }
            let mut acc = vec![Acc::default(); solvers.len()];
            let sim = SensorSim::new(truth.clone())
                .with_noise(Vector3::repeat(0.002))
                .with_placement_error_deg(sigma);
            for _ in 0..a.sessions {
                let rec = sim.static_session(table.forces(), 2000, &mut rng)?;
                let lv = levels(&Mean, &rec.samples, Some(table))?;
                for (k, s) in solvers.iter().enumerate() {
                    let Ok(cal) = s.solve(&lv) else { continue };
                    let [b, kk, n, r, p] = evaluate(&cal.model, &truth, &held_out);
                    let c = &mut acc[k];
                    c.bias += b * b;
                    c.k += kk * kk;
                    c.norm += n * n;
                    c.roll += r * r;
                    c.pitch += p * p;
                    c.n += 1;
                }
            }
            print_rows(table, sigma, &solvers, &acc, &sim, a.sessions, &mut rng)?;
        }
    }
    Ok(())
}

/// One table row per solver: its RMS errors over the sessions it solved, or why it
/// solved none (`rng` draws the short session that shows the reason).
fn print_rows(
    table: &PositionTable,
    sigma: f64,
    solvers: &[&dyn Solver],
    acc: &[Acc],
    sim: &SensorSim,
    sessions: usize,
    rng: &mut StdRng,
) -> Result<(), Box<dyn std::error::Error>> {
    for (s, c) in solvers.iter().zip(acc) {
        if c.n == 0 {
            let why = s
                .solve(&levels(
                    &Mean,
                    &sim.static_session(table.forces(), 10, rng)?.samples,
                    Some(table),
                )?)
                .err()
                .map_or(String::new(), |e| e.to_string());
            let short = if why.contains("degenerate") {
                "degenerate: axis-aligned poses cannot show cross-axis terms to a norm-only fit"
            } else {
                why.as_str()
            };
            println!(
                "| {} | {sigma} | {} | n/a ({short}) | | | | |",
                table.name(),
                s.name()
            );
            continue;
        }
        let m = |v: f64| (v / c.n as f64).sqrt();
        let name = if c.n < sessions {
            format!(
                "{} ({} of {} sessions solvable, rest degenerate)",
                s.name(),
                c.n,
                sessions
            )
        } else {
            s.name().to_string()
        };
        println!(
            "| {} | {sigma} | {} | {:.3} | {:.2} | {:.3} | {:.3} | {:.3} |",
            table.name(),
            name,
            m(c.bias),
            m(c.k),
            m(c.norm),
            m(c.roll),
            m(c.pitch)
        );
    }
    Ok(())
}
