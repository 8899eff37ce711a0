//! Hand-placed calibration: static detection on continuous logs, the orientation-free
//! solver, and its failure modes.

use accel_model::{
    ErrorModel,
    sim::{SensorSim, random_rotations},
};
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{
    Error, Level, PositionTable,
    detect::Detector,
    io::Log,
    levels,
    prefilter::Mean,
    quality::NormModel,
    solver::{LeastSquares, ModelSelection, OrientationFree, Solver},
};

use accel_model::sim::handheld_sensor as sensor;

const NOISE: f64 = 0.002; // 2 mg

/// Largest | |K^-1 (A - b)| - 1 | over noise-free readings at random orientations.
fn held_out_norm_error(cal: &ErrorModel, truth: &ErrorModel, seed: u64) -> f64 {
    let mut rng = StdRng::seed_from_u64(seed);
    random_rotations(200, &mut rng)
        .iter()
        .map(|r| {
            let f = r.inverse() * Vector3::z();
            (cal.correct(&truth.measure(&f)).norm() - 1.0).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn detects_every_pose_and_calibrates_from_a_continuous_log() {
    let truth = sensor();
    let sim = SensorSim::new(truth.clone())
        .with_noise(Vector3::repeat(NOISE))
        .with_rate(100.0);
    let mut rng = StdRng::seed_from_u64(30);
    let poses = random_rotations(30, &mut rng);
    let rec = sim
        .continuous_log(&poses, 3.0, 3.0, 1.5, 0.3, &mut rng)
        .unwrap();
    let log = Log {
        t: rec.t.clone(),
        samples: rec.samples.clone(),
    };
    let found = Detector::default().detect(&log).unwrap();
    // Every pose found once, and no detected interval reaches into motion.
    assert_eq!(
        found.len(),
        30,
        "{:?}",
        found
            .iter()
            .map(|i| (i.t_start, i.t_end))
            .collect::<Vec<_>>()
    );
    for (iv, &(t0, t1)) in found.iter().zip(&rec.still) {
        assert!(
            iv.t_start >= t0 - 1e-9 && iv.t_end <= t1 + 1e-9,
            "{iv:?} outside ({t0}, {t1})"
        );
        // 3 s minus half a window of smear and half a window of trim at each end.
        assert!(
            iv.t_end - iv.t_start > 1.95,
            "interval too short: {}",
            iv.t_end - iv.t_start
        );
    }
    let lv: Vec<Level> = found.iter().map(|i| i.level.clone()).collect();
    let cal = OrientationFree::default().solve(&lv).unwrap();
    let q = cal.quality.as_ref().unwrap();
    // A rich log: the automatic choice keeps the cross-axis terms.
    let choice = q.model_choice.as_ref().unwrap();
    assert_eq!(choice.chosen, NormModel::Full, "{choice:?}");
    // Bias within 4 stated standard deviations (about 0.05 mg each: 2 mg noise, 30 poses
    // of ~250 samples), and the stated deviations at the noise limit (below 0.1 mg).
    let bs = cal.bias_std.unwrap();
    assert!(bs.max() < 1e-4, "bias std {bs}");
    let db = (cal.model.bias() - truth.bias()).abs().max();
    assert!(db < 4.0 * bs.max(), "bias error {db} g");
    // K K^T (the frame-free part of K) within 1e-3 relative.
    let kk = |m: &Matrix3<f64>| m * m.transpose();
    let rel = (kk(cal.model.matrix()) - kk(truth.matrix())).norm() / kk(truth.matrix()).norm();
    assert!(rel < 1e-3, "K K^T relative error {rel}");
    // Poses not used in the fit: norm error under 0.5 mg.
    let e = held_out_norm_error(&cal.model, &truth, 31);
    assert!(e < 5e-4, "held-out norm error {e} g");
    // Each component within 4 of its own stated sigma.
    for i in 0..3 {
        assert!((cal.model.bias()[i] - truth.bias()[i]).abs() < 4.0 * bs[i] + 1e-6);
    }
}

/// With 2 degrees of placement error the known-orientation fit puts the placement error
/// into K; the orientation-free fit does not. Noise-free held-out norm error, 26 poses.
#[test]
fn orientation_free_beats_least_squares_under_placement_error() {
    let truth = sensor();
    let table = PositionTable::cube_26();
    let sim = SensorSim::new(truth.clone())
        .with_noise(Vector3::repeat(NOISE))
        .with_placement_error_deg(2.0);
    let rec = sim
        .static_session(table.forces(), 300, &mut StdRng::seed_from_u64(2))
        .unwrap();
    let lv = levels(&Mean, &rec.samples, Some(&table)).unwrap();
    let ls = LeastSquares::default().solve(&lv).unwrap();
    let of = OrientationFree::default().solve(&lv).unwrap();
    let e_ls = held_out_norm_error(&ls.model, &truth, 3);
    let e_of = held_out_norm_error(&of.model, &truth, 3);
    assert!(
        e_of * 10.0 < e_ls,
        "orientation-free {e_of} vs least squares {e_ls}"
    );
    // With references the frame is aligned: K itself is close to the truth, up to the
    // residual rotation that 26 placement errors of 2 deg (x sqrt 3 per pose) average to,
    // about 3.5 deg / sqrt(26) = 0.7 deg = 0.012 rad; allow 2x.
    let dk = (of.model.matrix() - truth.matrix()).abs().max();
    assert!(dk < 0.025, "aligned K error {dk}");
}

#[test]
fn noise_free_poses_are_recovered_exactly() {
    let truth = sensor();
    let mut rng = StdRng::seed_from_u64(4);
    let lv: Vec<Level> = random_rotations(15, &mut rng)
        .iter()
        .map(|r| {
            Level::from_mean(
                None,
                truth.measure(&(r.inverse() * Vector3::z())),
                Vector3::repeat(1e-4),
                100,
            )
        })
        .collect();
    // The prior-free full model recovers exact data exactly; the automatic choice may
    // shrink the cross-axis terms by a prior (bias within its stated deviations, below).
    let full = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Full));
    let auto = OrientationFree::default().solve(&lv).unwrap();
    let sd = auto.bias_std.unwrap();
    let off = auto.model.bias() - truth.bias();
    assert!((0..3).all(|k| off[k].abs() <= 3.0 * sd[k]), "{off} vs {sd}");
    let cal = full.solve(&lv).unwrap();
    assert!((cal.model.bias() - truth.bias()).norm() < 1e-9);
    let kk = |m: &Matrix3<f64>| m * m.transpose();
    assert!((kk(cal.model.matrix()) - kk(truth.matrix())).norm() < 1e-9);
    assert!(cal.norm_residuals.iter().all(|r| r.abs() < 1e-10));
    assert!(
        cal.residuals.is_empty(),
        "norm residuals have their own field"
    );
    // Raw counts with a large offset need no unit conversion first.
    let counts = ErrorModel::new(
        Vector3::new(32768.0, 32700.0, 32900.0),
        truth.matrix() * 16384.0,
    )
    .unwrap();
    let lv: Vec<Level> = random_rotations(15, &mut rng)
        .iter()
        .map(|r| {
            Level::from_mean(
                None,
                counts.measure(&(r.inverse() * Vector3::z())),
                Vector3::repeat(1.0),
                100,
            )
        })
        .collect();
    let cal = full.solve(&lv).unwrap();
    assert!((cal.model.bias() - counts.bias()).norm() < 1e-6);
}

#[test]
fn failure_cases_say_what_to_record() {
    let truth = sensor();
    let mut rng = StdRng::seed_from_u64(5);
    let level_at = |r: &Rotation3<f64>| {
        Level::from_mean(
            None,
            truth.measure(&(r.inverse() * Vector3::z())),
            Vector3::repeat(1e-4),
            100,
        )
    };
    // Five poses.
    let five: Vec<Level> = random_rotations(5, &mut rng).iter().map(level_at).collect();
    let e = OrientationFree::default().solve(&five).unwrap_err();
    assert!(
        matches!(
            e,
            Error::TooFewPositions {
                needed: 7,
                got: 5,
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string().contains("record 12 or more still poses"),
        "{e}"
    );
    // Twenty poses all within 20 degrees of each other.
    let near: Vec<Level> = (0..20)
        .map(|_| {
            let v = accel_model::sim::gaussian3(&mut rng);
            level_at(&Rotation3::from_scaled_axis(
                v.normalize() * rng_angle(&mut rng),
            ))
        })
        .collect();
    let e = OrientationFree::default().solve(&near).unwrap_err();
    match &e {
        Error::DegenerateDesign { condition, reason } => {
            assert!(*condition > 1e5);
            assert!(reason.contains("record 12 or more poses"), "{reason}");
        }
        other => panic!("expected a degenerate design, got {other}"),
    }
    // The paper's twelve positions, exactly placed: only axis directions, so the
    // cross-axis terms are invisible to the norm (however many repeats).
    let table = PositionTable::paper_twelve();
    let axis_only: Vec<Level> = table
        .forces()
        .iter()
        .map(|f| Level::from_mean(Some(*f), truth.measure(f), Vector3::repeat(1e-4), 100))
        .collect();
    assert!(matches!(
        OrientationFree::default().solve(&axis_only),
        Err(Error::DegenerateDesign { .. })
    ));
    // A log with no still period: the sensor is shaken all the time.
    let sim = SensorSim::new(truth.clone())
        .with_noise(Vector3::repeat(NOISE))
        .with_rate(100.0);
    let poses = random_rotations(12, &mut rng);
    let rec = sim
        .continuous_log(&poses, 0.0, 0.0, 2.0, 0.3, &mut rng)
        .unwrap();
    let e = Detector::default()
        .detect(&Log {
            t: rec.t,
            samples: rec.samples,
        })
        .unwrap_err();
    assert!(
        matches!(&e, Error::BadLog { reason } if reason.contains("no still period")),
        "{e}"
    );
    // Gaps (samples lost by the logger) are allowed, but no interval runs across one.
    let plan = accel_model::sim::HandSession::new(random_rotations(8, &mut rng), 3.0, 1.5);
    let rec = sim
        .with_noise(Vector3::repeat(NOISE))
        .hand_session(&plan, &mut rng)
        .unwrap();
    let whole = Detector::default()
        .detect(&Log {
            t: rec.t.clone(),
            samples: rec.samples.clone(),
        })
        .unwrap();
    assert_eq!(whole.len(), 8);
    // 0.5 s lost in the middle of the third pose: one pose still, found on both sides of
    // the hole and merged, since its levels agree.
    let mid = (whole[2].start + whole[2].end) / 2;
    let mut t = rec.t.clone();
    t[mid..].iter_mut().for_each(|t| *t += 0.5);
    let holed = Detector::default()
        .detect(&Log {
            t: t.clone(),
            samples: rec.samples.clone(),
        })
        .unwrap();
    assert_eq!(holed.len(), 8, "{holed:?}");
    assert_eq!(twelve_pos::detect::gaps(&t).len(), 1);
    // The move after the fifth pose lost whole (the sensor turned while nothing was
    // recorded): still eight poses, neither neighbour reaching across the hole.
    let (a, b) = (whole[4].end + 10, whole[5].start - 10);
    let t: Vec<f64> = rec.t[..a].iter().chain(&rec.t[b..]).copied().collect();
    let samples: Vec<_> = rec.samples[..a]
        .iter()
        .chain(&rec.samples[b..])
        .copied()
        .collect();
    let cut = Detector::default().detect(&Log { t, samples }).unwrap();
    assert_eq!(cut.len(), 8, "{cut:?}");
    assert!(cut[4].end <= a && cut[5].start >= a, "{cut:?}");
    // Times that are no sampling clock are refused, saying why.
    let refusal = |t: Vec<f64>| match Detector::default().detect(&Log {
        samples: vec![Vector3::z(); t.len()],
        t,
    }) {
        Err(Error::BadLog { reason }) => reason,
        other => panic!("{other:?}"),
    };
    // Arrival times of a queue: exponential steps, 29 % of them under half the median.
    let mut now = 0.0;
    let t: Vec<f64> = (0..1000)
        .map(|_| {
            use rand::RngExt;
            now += -0.01 * (1.0 - rng.random::<f64>()).ln();
            now
        })
        .collect();
    let why = refusal(t);
    assert!(why.contains("irregular sampling"), "{why}");
    // Samples stamped on arrival, ten at a time every 0.1 s (a USB link's packets): the
    // median step is the short one, and the gaps hold nearly all the time.
    let t: Vec<f64> = (0..1000)
        .map(|k| (k / 10) as f64 * 0.1 + (k % 10) as f64 * 1e-4)
        .collect();
    let why = refusal(t);
    assert!(why.contains("bursts"), "{why}");
}

/// Uniform angle in [0, 10] degrees (so any two poses are within 20 degrees).
fn rng_angle(rng: &mut StdRng) -> f64 {
    use rand::RngExt;
    rng.random::<f64>() * 10f64.to_radians()
}
