//! Shared pieces of the example programs: the simulated paper-like sensor and report
//! printing. Not a library for users; see the `twelve-pos` crate.
#![forbid(unsafe_code)]

pub mod allan;
pub mod apply;
pub mod batch;
pub mod calibrate;
pub mod cli;
pub mod convert;
pub mod figures;
pub mod gyro_cli;
pub mod hints;
pub mod live;
pub mod log_args;
pub mod log_cli;
pub mod numbers;
pub mod outputs;
pub mod published;
pub mod settings;
pub mod thermal_cli;
pub mod turntable_cli;

use accel_model::{ErrorModel, STANDARD_GRAVITY};
use nalgebra::{Matrix3, Vector3};
use twelve_pos::Calibration;

/// Nominal model of the simulated sensor: outputs in m/s^2, `A = g_n f`.
pub fn nominal_mps2() -> ErrorModel {
    ErrorModel::new(Vector3::zeros(), Matrix3::identity() * STANDARD_GRAVITY).expect("diagonal")
}

pub use accel_model::sim::{
    PAPER_NOISE_MPS2, PAPER_TABLE3_BEFORE, handheld_sensor, paper_like_sensor,
};

/// Bias and `K` with standard deviations, and the truth beside them when known, as the
/// lines of a report ([`Calibration::text`]).
pub fn calibration_text(cal: &Calibration, truth: Option<&ErrorModel>, units: &str) -> String {
    cal.text(units, truth)
}

/// A path's last component, for titles: a plot headed with the whole path of a file deep
/// in a tree reads worse and leaks the directory layout into shared pictures.
/// Prints `line` and a newline to standard output, like `println!`, but a reader that
/// closed the pipe (`throughput | head -3`) ends the program quietly with status 0
/// instead of a panic; any other write error ends it with a message and status 1.
pub fn say(line: impl std::fmt::Display) {
    use std::io::Write;
    if let Err(e) = writeln!(std::io::stdout(), "{line}") {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to standard output: {e}");
        std::process::exit(1);
    }
}

pub fn title_name(path: &str) -> &str {
    std::path::Path::new(path)
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or(path)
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

/// A simulated record-player session of a gyroscope in rad/s (1-2 % scale errors,
/// cross-axis terms, 0.002 rad/s noise, 100 Hz): 2 s at rest, then 15 random orientations
/// at 33 1/3 rpm and 15 at 45 rpm, 3 s each, picked up and turned between them in 1 s,
/// written as `t,gx,gy,gz`. Read it with `accel-cal turntable F --rpm 33.333,45`.
/// Returns the true `K_g`.
pub fn write_turntable_log(
    path: &str,
    seed: u64,
) -> Result<nalgebra::Matrix3<f64>, Box<dyn std::error::Error>> {
    use accel_model::sim::random_rotations;
    use nalgebra::Rotation3;
    use rand::{SeedableRng, rngs::StdRng};
    use rand_distr::{Distribution, Normal};
    use std::fmt::Write;
    let k = Matrix3::new(
        1.015, 0.004, -0.003, 0.002, 0.985, 0.006, -0.005, 0.003, 1.02,
    );
    let bias = Vector3::new(0.01, -0.02, 0.005);
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.002)?;
    let mut text = String::from("t,gx,gy,gz\n");
    let mut n = 0usize;
    let mut push = |w: Vector3<f64>, rng: &mut StdRng, text: &mut String| -> std::fmt::Result {
        let g = bias + k * w + Vector3::from_fn(|_, _| noise.sample(rng));
        n += 1;
        writeln!(text, "{:.2},{},{},{}", (n - 1) as f64 * 0.01, g.x, g.y, g.z)
    };
    for _ in 0..200 {
        push(Vector3::zeros(), &mut rng, &mut text)?;
    }
    let mut last = Rotation3::identity();
    for rpm in [100.0 / 3.0, 45.0] {
        let speed = rpm * std::f64::consts::TAU / 60.0;
        for r in random_rotations(15, &mut rng) {
            let step = (last.inverse() * r).scaled_axis();
            for j in 0..100 {
                let at = last * Rotation3::from_scaled_axis(step * (j as f64 + 0.5) / 100.0);
                push(
                    at.inverse() * Vector3::z() * speed + step,
                    &mut rng,
                    &mut text,
                )?;
            }
            for _ in 0..300 {
                push(r.inverse() * Vector3::z() * speed, &mut rng, &mut text)?;
            }
            last = r;
        }
    }
    twelve_pos::io::write_file(path, text)?;
    Ok(k)
}

/// A simulated climate-chamber sweep of a still IMU ([`twelve_pos::thermal::sim::ChamberCycle`]'s
/// default: g and rad/s, 10 Hz, about 5 h), written as `t,ax,ay,az,gx,gy,gz,temp_c`;
/// with `until_s` only the samples before that time (the first cooling and the heating
/// end at 10,800 s). Returns the cycle (its true polynomials).
pub fn write_chamber_log(
    path: &str,
    seed: u64,
    until_s: Option<f64>,
) -> Result<twelve_pos::thermal::sim::ChamberCycle, Box<dyn std::error::Error>> {
    use std::fmt::Write;
    let cycle = twelve_pos::thermal::sim::ChamberCycle::default();
    let rec = cycle.record(seed);
    let g = rec
        .gyro
        .as_ref()
        .ok_or("the chamber cycle has a gyroscope")?;
    let mut text = String::from("t,ax,ay,az,gx,gy,gz,temp_c\n");
    for k in 0..rec.t.len() {
        if until_s.is_some_and(|u| rec.t[k] >= u) {
            break;
        }
        let (a, w) = (rec.accel[k], g[k]);
        writeln!(
            text,
            "{:.1},{:.7},{:.7},{:.7},{:.8},{:.8},{:.8},{:.4}",
            rec.t[k], a.x, a.y, a.z, w.x, w.y, w.z, rec.temp_c[k]
        )?;
    }
    twelve_pos::io::write_file(path, text)?;
    Ok(cycle)
}

/// A sensor unlike the default: a low-noise part (1e-4 g per axis, output in g) held by a
/// hand with 2 mg of tremor whose amplitude wanders over a second, 16 random poses held
/// 5 s with 1.5 s moves, the log starting in a move (the first pose cut to its last
/// 0.5 s), written as `time_ms,ax,ay,az` with the time in milliseconds. Read it with
/// `accel-cal log F --time-column time_ms --time-unit ms`. Returns the true model.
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
            eprintln!("error: {}", crate::hints::with_flags(&e.to_string()));
            std::process::ExitCode::FAILURE
        }
    }
}
