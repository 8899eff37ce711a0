//! Typical consumer hand-held sessions (MPU-6050 class, raw counts, 4 mg noise, 100 Hz,
//! a 36 s still start and nine poses held 2 s: each axis up and down plus tilts in the x-z
//! and y-z planes, placed by hand to 2 deg): detected at the default settings, always
//! solved, with honest standard deviations and a predicted norm error that matches the
//! measured one.

use crate::support;
use accel_model::{
    ErrorModel,
    sim::{
        HandSession, SensorSim, consumer_counts_sensor, consumer_hand_session, poses_towards,
        random_rotations,
    },
};
use nalgebra::{Matrix3, Vector3};
use rand::{SeedableRng, rngs::StdRng};

use twelve_pos::{
    Calibration, Error, FileError, Level,
    io::{Log, LogFormat, TimeUnit, parse_log},
    quality::NormModel,
    solver::{ModelSelection, OrientationFree, Solver},
};

const SEEDS: u64 = 200;

/// One simulated session: the log and its true still periods.
fn session(sim: &SensorSim, seed: u64) -> (Log, Vec<(f64, f64)>) {
    let mut rng = StdRng::seed_from_u64(seed);
    let plan = consumer_hand_session(&mut rng);
    let rec = sim.hand_session(&plan, &mut rng).unwrap();
    (
        Log {
            t: rec.t,
            samples: rec.samples,
        },
        rec.still,
    )
}

/// The detected levels, checked: ten poses, each inside a true still period.
fn detected_levels(log: &Log, still: &[(f64, f64)]) -> Vec<Level> {
    support::detected_in_still(log, still, "consumer session")
}

/// The true parameters `[b, L00, L10, L11, L20, L21, L22]` in the solver's frame:
/// `L^T L = K^-T K^-1` with `L` lower-triangular, positive diagonal. With `J` the
/// exchange matrix, `J S J = C C^T` (Cholesky) gives `L = J C^T J`.
fn true_theta(truth: &ErrorModel) -> [f64; 9] {
    let m = truth.matrix().try_inverse().unwrap();
    let s = m.transpose() * m;
    let j = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let c = (j * s * j).cholesky().unwrap().l();
    let l = j * c.transpose() * j;
    let b = truth.bias();
    [
        b.x,
        b.y,
        b.z,
        l[(0, 0)],
        l[(1, 0)],
        l[(1, 1)],
        l[(2, 0)],
        l[(2, 1)],
        l[(2, 2)],
    ]
}

/// RMS of | |K^-1 (A - b)| - 1 | over 500 fresh directions, noise-free readings, mg.
fn measured_rms_mg(cal: &Calibration, truth: &ErrorModel, seed: u64) -> f64 {
    let dirs: Vec<Vector3<f64>> = random_rotations(500, &mut StdRng::seed_from_u64(seed))
        .iter()
        .map(|r| r.inverse() * Vector3::z())
        .collect();
    let ss: f64 = dirs
        .iter()
        .map(|f| (cal.model.correct(&truth.measure(f)).norm() - 1.0).powi(2))
        .sum();
    (ss / dirs.len() as f64).sqrt() * 1e3
}

#[test]
fn consumer_sessions_are_solved_with_honest_uncertainty() {
    let sim = consumer_counts_sensor();
    let truth = sim.model().clone();
    let theta_true = true_theta(&truth);
    let mut within_3sd = [0usize; 9];
    let mut full_solved = 0usize;
    let (mut pred_full, mut meas_full) = (0.0, 0.0);
    let (mut pred_auto, mut meas_auto, mut loo_auto) = (0.0, 0.0, 0.0);
    let mut picks_scale = 0usize;
    let mut xy_named = 0usize;
    for seed in 0..SEEDS {
        let (log, still) = session(&sim, seed);
        let lv = detected_levels(&log, &still);
        // Auto: every session solved.
        let cal = OrientationFree::default()
            .solve(&lv)
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let q = cal.quality.as_ref().unwrap();
        let choice = q.model_choice.as_ref().unwrap();
        // The scale model, or the full model shrunk by a cross-axis prior.
        if choice.chosen == NormModel::Scale || choice.chosen_prior_sd.is_some() {
            picks_scale += 1;
        }
        if q.weak.iter().any(|w| w.name == "cross-axis x-y") {
            xy_named += 1;
        }
        pred_auto += q.predicted_norm_error.rms_mg.powi(2);
        meas_auto += measured_rms_mg(&cal, &truth, 10_000 + seed).powi(2);
        // The JSON file round-trips (no non-finite number in the quality).
        let text = serde_json::to_string(&cal.to_file()).unwrap();
        let back = twelve_pos::io::parse_calibration_json(&text, "json")
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert_eq!(back.quality.as_ref(), cal.quality.as_ref());
        let chosen = choice
            .candidates
            .iter()
            .find(|c| c.model == choice.chosen && c.cross_axis_prior_sd == choice.chosen_prior_sd)
            .unwrap();
        loo_auto += chosen
            .score_mg
            .unwrap_or_else(|| panic!("seed {seed}: {chosen:?}"))
            .powi(2);
        // The full model, where determined: coverage of its stated deviations.
        let Ok(full) = OrientationFree::default()
            .with_model(ModelSelection::Fixed(NormModel::Full))
            .solve(&lv)
        else {
            continue;
        };
        full_solved += 1;
        let fq = full.quality.as_ref().unwrap();
        for k in 0..9 {
            let sd = fq.covariance[k][k].sqrt();
            if (fq.theta[k] - theta_true[k]).abs() <= 3.0 * sd {
                within_3sd[k] += 1;
            }
        }
        pred_full += fq.predicted_norm_error.rms_mg.powi(2);
        meas_full += measured_rms_mg(&full, &truth, 10_000 + seed).powi(2);
    }
    let n = SEEDS as f64;
    let nf = full_solved as f64;
    println!(
        "full model determined in {full_solved}/{SEEDS}; within 3 sd: {within_3sd:?}\n\
         full: predicted rms {:.3} mg, measured {:.3} mg\n\
         auto: scale chosen {picks_scale}/{SEEDS}; predicted {:.3}, score {:.3}, measured {:.3} mg; x-y named {xy_named}",
        (pred_full / nf).sqrt(),
        (meas_full / nf).sqrt(),
        (pred_auto / n).sqrt(),
        (loo_auto / n).sqrt(),
        (meas_auto / n).sqrt()
    );
    assert!(
        full_solved as f64 >= 0.9 * n,
        "full model refused too often"
    );
    for (k, &w) in within_3sd.iter().enumerate() {
        assert!(
            w as f64 >= 0.97 * nf,
            "parameter {k}: {w} of {full_solved} within 3 sd"
        );
    }
    // Mean squares over the seeds (an rms over seeds and directions): the mean of
    // per-seed rms values would be biased low by Jensen's inequality, by up to
    // E|z| = 0.80 when one parameter's error dominates, as the x-y term does here.
    let ratio = (pred_full / meas_full).sqrt();
    assert!(
        (0.8..=1.2).contains(&ratio),
        "predicted / measured rms norm error {ratio}"
    );
    assert_eq!(xy_named, SEEDS as usize, "the x-y term is named weak");
    // The automatic choice's stated error: measured 1.24x the true one. The x-y term no
    // pose sees is stated at the chosen prior's width (0.2-0.5 %), and the truth's is
    // 0.15 % (the symmetric part of its 1.2 % and -0.9 % couplings), so the statement errs
    // on the safe side; it must not claim less than the error.
    let auto_ratio = (pred_auto / meas_auto).sqrt();
    assert!(
        (0.9..=1.4).contains(&auto_ratio),
        "auto: predicted / measured rms norm error {auto_ratio}"
    );
    // No pose supports the x-y term: the automatic choice drops or shrinks the cross-axis
    // terms in most sessions (scale model or a cross-axis prior), and its error over the
    // sphere is then smaller than the full model's.
    assert!(
        picks_scale as f64 > 0.6 * n,
        "scale chosen {picks_scale} times"
    );
    assert!(
        meas_auto / n < meas_full / nf,
        "auto {meas_auto} vs full {meas_full}"
    );
}

/// The session as another tool writes it, in several layouts.
fn layouts(log: &Log) -> Vec<(&'static str, String, LogFormat)> {
    use std::fmt::Write;
    let rows = log.t.iter().zip(&log.samples).enumerate();
    let gyro = |k: usize| format!("{},{},{}", k % 7, -((k % 5) as i64), 3);
    let mut no_time = String::from(
        "MPU6050 logger 1.4.2\ndevice: board-17, firmware 2.1\nstarted 2026-12-01 10:42:07, 100 Hz\n\nax,ay,az,gx,gy,gz\n",
    );
    let mut ms = String::from("# exported by imu-tool\ntimestamp_ms,temp,ax,ay,az\n");
    let mut imu_tk = String::new();
    let mut semicolon = String::from("Zeit;AX;AY;AZ\n");
    for (k, (t, a)) in rows {
        writeln!(no_time, "{},{},{},{}", a.x, a.y, a.z, gyro(k)).unwrap();
        writeln!(ms, "{},{},{},{},{}", (t * 1e3).round(), 24.5, a.x, a.y, a.z).unwrap();
        writeln!(
            imu_tk,
            "{:.3}   {} {}\t{}  0.01 0.02 0.03",
            t, a.x, a.y, a.z
        )
        .unwrap();
        let g = |v: f64| format!("{:.6}", v / 16384.0).replace('.', ",");
        writeln!(semicolon, "{:.2};{};{};{}", t, g(a.x), g(a.y), g(a.z)).unwrap();
    }
    vec![
        (
            "preamble, gyro columns, no time",
            no_time,
            LogFormat::default().with_rate(100.0).unwrap(),
        ),
        (
            "time in ms",
            ms,
            LogFormat::default()
                .with_time_column("timestamp_ms")
                .with_time_unit(TimeUnit::Milliseconds),
        ),
        (
            "imu_tk, whitespace, no header",
            imu_tk,
            LogFormat::default(),
        ),
        (
            "semicolons, decimal commas, in g",
            semicolon,
            LogFormat::default().with_time_column("zeit"),
        ),
    ]
}

#[test]
fn consumer_logs_as_recorded_are_read() {
    let sim = consumer_counts_sensor();
    for seed in 0..5 {
        let (log, still) = session(&sim, seed);
        let direct = OrientationFree::default()
            .solve(&detected_levels(&log, &still))
            .unwrap();
        for (name, text, format) in layouts(&log) {
            let read =
                parse_log(text.as_bytes(), name, &format).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(read.t.len(), log.t.len(), "{name}");
            let cal = OrientationFree::default()
                .solve(&detected_levels(&read, &still))
                .unwrap();
            // Same intervals and levels up to the file's rounding (g with 6 decimals: 1 ug).
            let scale = if name.starts_with("semicolons") {
                16384.0
            } else {
                1.0
            };
            let db = (cal.model.bias() * scale - direct.model.bias()).abs().max();
            assert!(db < 0.05, "{name}: bias differs by {db} counts");
        }
        // A column named `timestamp_ms` is read in milliseconds by its name; told it is in
        // seconds, it is not silently read so.
        let (_, ms, _) = layouts(&log).swap_remove(1);
        let by_name = parse_log(
            ms.as_bytes(),
            "ms.csv",
            &LogFormat::default().with_time_column("timestamp_ms"),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert!((by_name.t[1] - by_name.t[0] - 0.01).abs() < 1e-9);
        let e = parse_log(
            ms.as_bytes(),
            "ms.csv",
            &LogFormat::default()
                .with_time_column("timestamp_ms")
                .with_time_unit(TimeUnit::Seconds),
        )
        .unwrap_err();
        assert!(
            matches!(&e, Error::File(FileError::TimeScale { .. }))
                && e.hints().contains(&twelve_pos::hint::Hint::TimeUnit("ms")),
            "{e}"
        );
    }
}

/// Shorter holds, shorter and gentler moves, other rates: every pose is still found at
/// the default settings and no interval reaches into a move (20 sessions each).
#[test]
fn short_poses_are_found_at_any_rate() {
    for (hold, move_s, shake, rate) in [
        (1.5, 0.6, 0.02, 100.0),
        (1.5, 1.0, 0.1, 25.0),
        (2.0, 1.0, 0.02, 25.0),
        (1.5, 0.6, 0.1, 400.0),
    ] {
        let sim = consumer_counts_sensor().with_rate(rate);
        for seed in 0..20 {
            let mut rng = StdRng::seed_from_u64(seed);
            let poses = poses_towards(&accel_model::sim::axis_and_tilt_directions(), 2.0, &mut rng);
            let plan = HandSession::new(poses, 36.0, hold).with_moves(move_s, shake, true);
            let rec = sim.hand_session(&plan, &mut rng).unwrap();
            let log = Log {
                t: rec.t,
                samples: rec.samples,
            };
            detected_levels(&log, &rec.still);
        }
    }
}
