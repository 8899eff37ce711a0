//! Redo the paper's experiment (Zhu et al. 2017, Section 4) on a simulated sensor of the
//! same class, and draw its figures.
//!
//! ```text
//! cargo run --release --example paper [-- --out-dir figures --seed 2017]
//! ```
//! The sensor reads exactly the paper's Table 3 "before" values lying Z up (X 0.176,
//! Y 0.779, Z 9.647 m/s^2); 2 mg white noise, 1 % of samples hit by 20-60 sigma shocks, a
//! virtual two-axis turntable placing it to 0.05 deg, 50 Hz x 40 s per position. It is
//! calibrated with the paper's method (RPF prefilter, alpha = beta = 0.5) and evaluated
//! on pitch and roll sweeps of -60..60 deg (10 s per stop). Prints Tables 3, 4 and 5 and
//! writes `fig3_rpf.svg`, `fig4_calibration.svg` and `pitch_error.svg`.

use std::time::Instant;

use accel_cal::{
    PAPER_NOISE_MPS2, PAPER_TABLE3_BEFORE,
    figures::{Panel, Series, write_svg},
    nominal_mps2, paper_like_sensor,
};
use accel_model::{STANDARD_GRAVITY, sim::SensorSim};
use attitude::sweep::{self, Axis, RmseTable, SweepTable};
use clap::Parser;
use nalgebra::Vector3;
use plotters::style::RGBColor;
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{
    Level, PositionTable, levels,
    prefilter::RpfPrefilter,
    solver::{Ferraris, LeastSquares, OrientationFree, Paper, Solver},
};

/// Redo the paper's experiment on a simulated turntable: Tables 3-5 and Figures 3-4.
#[derive(Debug, Parser)]
#[command(name = "paper", version)]
struct Args {
    /// Where the SVG figures go.
    #[arg(long, default_value = "figures")]
    out_dir: String,
    /// Seed of the simulation and the RPF.
    #[arg(long, default_value_t = 2017)]
    seed: u64,
    /// Fraction of samples hit by a 20-60 sigma shock.
    #[arg(long, default_value_t = 0.01)]
    shock_rate: f64,
    /// Turntable placement error, degrees (standard deviation per axis).
    #[arg(long, default_value_t = 0.05)]
    placement_deg: f64,
}

const GRAY: RGBColor = RGBColor(170, 170, 170);
const BLUE: RGBColor = RGBColor(31, 119, 180);
const RED: RGBColor = RGBColor(214, 39, 40);
const BLACK: RGBColor = RGBColor(0, 0, 0);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = Args::parse();
    let t0 = Instant::now();
    std::fs::create_dir_all(&a.out_dir)?;
    let truth = paper_like_sensor();
    let sim = SensorSim::new(truth.clone())
        .with_noise(Vector3::repeat(PAPER_NOISE_MPS2))
        .with_shocks(a.shock_rate, 20.0, 60.0)
        .with_placement_error_deg(a.placement_deg);
    let table = PositionTable::paper_twelve();
    let mut rng = StdRng::seed_from_u64(a.seed);
    let rec = sim.static_session(table.forces(), 2000, &mut rng)?;
    let rpf = RpfPrefilter::default().with_seed(a.seed);
    let lv = levels(&rpf, &rec.samples, Some(&table))?;
    let paper = Paper::default().solve(&lv)?;
    let nominal = nominal_mps2();

    println!(
        "Paper experiment, simulated: seed {}, noise {PAPER_NOISE_MPS2} m/s^2, shocks {} %, turntable placement {} deg",
        a.seed,
        a.shock_rate * 100.0,
        a.placement_deg
    );
    table3(&truth, &paper, &mut rng)?;

    // Sweeps on the turntable: 10 s per stop.
    let angles = sweep::paper_angles();
    let pitch = sweep::simulate(&sim, Axis::Pitch, &angles, 500, &mut rng)?;
    let roll = sweep::simulate(&sim, Axis::Roll, &angles, 500, &mut rng)?;
    let pt = SweepTable::evaluate(Axis::Pitch, &pitch, &nominal, &paper.model);
    println!(
        "\nTable 4: pitch before (nominal 9.80665 m/s^2 per g, zero bias) and after calibration"
    );
    print!("{pt}");
    println!("(paper: mean absolute error 0.98 deg before, 0.28 deg after)");

    table5(&lv, &paper, &roll, &pitch)?;

    let f3 = figure3(&a.out_dir, &rpf, &rec.samples[0], 1.0 / sim.rate_hz())?;
    let f4 = figure4(&a.out_dir, &lv, &table, &paper)?;
    let fp = pitch_figure(&a.out_dir, &pt)?;
    println!(
        "\nwrote {f3}, {f4}, {fp} in {:.2} s",
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Table 3: the output lying Z up before and after the paper's calibration.
fn table3(
    truth: &accel_model::ErrorModel,
    paper: &twelve_pos::Calibration,
    rng: &mut StdRng,
) -> Result<(), Box<dyn std::error::Error>> {
    let g = STANDARD_GRAVITY;
    println!("\nTable 3: output lying Z up (m/s^2), before and after calibration (paper's method)");
    println!(
        "| sensitive axis | ideal | before (this run) | after (this run) | paper before | paper after |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    let z_up = Vector3::z();
    let sim_exact = SensorSim::new(truth.clone()).with_noise(Vector3::repeat(PAPER_NOISE_MPS2));
    let still = sim_exact.static_session(&[z_up], 500, rng)?;
    let raw = still.samples[0].iter().sum::<Vector3<f64>>() / 500.0;
    let after = paper.model.correct(&raw) * g;
    let paper_after = [0.008706, 0.024124, 9.788650];
    for i in 0..3 {
        println!(
            "| {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |",
            ["X", "Y", "Z"][i],
            z_up[i] * g,
            raw[i],
            after[i],
            PAPER_TABLE3_BEFORE[i],
            paper_after[i]
        );
    }

    Ok(())
}

/// Table 5: roll and pitch RMSE per method, all on the same RPF-filtered levels.
fn table5(
    lv: &[Level],
    paper: &twelve_pos::Calibration,
    roll: &[sweep::SweepPoint],
    pitch: &[sweep::SweepPoint],
) -> Result<(), Box<dyn std::error::Error>> {
    let nominal = nominal_mps2();
    let group1: Vec<Level> = lv.iter().step_by(2).cloned().collect();
    let six = Paper::new(1.0, 0.0)?.solve(lv)?;
    let methods: Vec<(String, Result<twelve_pos::Calibration, twelve_pos::Error>)> = vec![
        ("six-position (one group of Eqs. 5-7)".into(), Ok(six)),
        (
            "Ferraris (positions 1, 3, ..., 11)".into(),
            Ferraris.solve(&group1),
        ),
        ("paper (alpha = beta = 0.5)".into(), Ok(paper.clone())),
        (
            "least squares (12 positions)".into(),
            LeastSquares::default().solve(lv),
        ),
        (
            "orientation-free (12 positions)".into(),
            OrientationFree::default().solve(lv),
        ),
    ];
    let mut rmse = RmseTable::default();
    rmse.push(
        "uncalibrated",
        &SweepTable::evaluate(Axis::Roll, roll, &nominal, &nominal),
        &SweepTable::evaluate(Axis::Pitch, pitch, &nominal, &nominal),
    );
    let mut skipped = Vec::new();
    for (name, cal) in &methods {
        match cal {
            Ok(c) => rmse.push(
                name.clone(),
                &SweepTable::evaluate(Axis::Roll, roll, &nominal, &c.model),
                &SweepTable::evaluate(Axis::Pitch, pitch, &nominal, &c.model),
            ),
            Err(e) => skipped.push(format!("{name}: not applicable ({e})")),
        }
    }
    println!(
        "\nTable 5: roll and pitch RMSE over -60..60 deg (paper: 0.75 / 0.42 deg for its method)"
    );
    print!("{rmse}");
    for s in &skipped {
        println!("{s}");
    }

    Ok(())
}

/// Figure 3: raw vs RPF-filtered samples of position 1 (Z up), each axis; returns the path.
fn figure3(
    out_dir: &str,
    rpf: &RpfPrefilter,
    samples: &[Vector3<f64>],
    dt: f64,
) -> Result<String, Box<dyn std::error::Error>> {
    let mut panels = Vec::new();
    for axis in 0..3 {
        let z: Vec<f64> = samples.iter().map(|s| s[axis]).collect();
        let fit = rpf.filter_series(0, axis, &z)?;
        let filtered = fit.series.unwrap_or_default();
        let name = ["X", "Y", "Z"][axis];
        panels.push(Panel {
            title: format!(
                "accelerometer {name} axis, position 1 (Z up): level {:.4} m/s^2 +- {:.1e}",
                fit.level, fit.std_error
            ),
            x_label: "time (s)".into(),
            y_label: format!("{name} output (m/s^2)"),
            series: vec![
                Series {
                    label: "raw samples".into(),
                    points: z
                        .iter()
                        .enumerate()
                        .map(|(k, v)| (k as f64 * dt, *v))
                        .collect(),
                    color: GRAY,
                    markers: false,
                },
                Series {
                    label: "RPF filtered (posterior mean)".into(),
                    points: filtered
                        .iter()
                        .enumerate()
                        .map(|(k, v)| (k as f64 * dt, *v))
                        .collect(),
                    color: RED,
                    markers: false,
                },
            ],
        });
    }
    let f3 = format!("{}/fig3_rpf.svg", out_dir);
    write_svg(
        &f3,
        "Figure 3: raw vs RPF-filtered accelerometer samples (simulated, 50 Hz x 40 s)",
        &panels,
    )?;

    Ok(f3)
}

/// Figure 4: each position's output error (output - ideal) before and after calibration.
fn figure4(
    out_dir: &str,
    lv: &[Level],
    table: &PositionTable,
    paper: &twelve_pos::Calibration,
) -> Result<String, Box<dyn std::error::Error>> {
    let g = STANDARD_GRAVITY;
    let mut panels = Vec::new();
    for axis in 0..3 {
        let name = ["X", "Y", "Z"][axis];
        let pos = |k: usize| (k + 1) as f64;
        panels.push(Panel {
            title: format!("{name} axis at the twelve positions: output minus ideal (ideal = specific force x 9.80665)"),
            x_label: "position (paper Table 2)".into(),
            y_label: format!("{name} output error (m/s^2)"),
            series: vec![
                Series { label: "zero error".into(), points: vec![(1.0, 0.0), (12.0, 0.0)], color: BLACK, markers: false },
                Series { label: "before calibration (raw)".into(), points: lv.iter().zip(table.forces()).enumerate().map(|(k, (l, f))| (pos(k), l.mean[axis] - f[axis] * g)).collect(), color: BLUE, markers: true },
                Series { label: "after calibration (paper's method)".into(), points: lv.iter().zip(table.forces()).enumerate().map(|(k, (l, f))| (pos(k), (paper.model.correct(&l.mean)[axis] - f[axis]) * g)).collect(), color: RED, markers: true },
            ],
        });
    }
    let f4 = format!("{}/fig4_calibration.svg", out_dir);
    write_svg(
        &f4,
        "Figure 4: accelerometer output before vs after calibration (paper's method)",
        &panels,
    )?;

    Ok(f4)
}

/// Pitch error against the turntable angle; returns the path.
fn pitch_figure(out_dir: &str, pt: &SweepTable) -> Result<String, Box<dyn std::error::Error>> {
    let deg = |r: f64| r.to_degrees();
    let panel = Panel {
        title: "absolute pitch error on a -60..60 deg turntable sweep".into(),
        x_label: "turntable pitch (deg)".into(),
        y_label: "absolute pitch error (deg)".into(),
        series: vec![
            Series {
                label: "before calibration".into(),
                points: pt
                    .rows
                    .iter()
                    .map(|r| (deg(r.input), deg(r.error_before())))
                    .collect(),
                color: BLUE,
                markers: false,
            },
            Series {
                label: "after calibration (paper's method)".into(),
                points: pt
                    .rows
                    .iter()
                    .map(|r| (deg(r.input), deg(r.error_after())))
                    .collect(),
                color: RED,
                markers: false,
            },
        ],
    };
    let fp = format!("{}/pitch_error.svg", out_dir);
    write_svg(&fp, "Pitch error vs angle (cf. paper Table 4)", &[panel])?;
    Ok(fp)
}
