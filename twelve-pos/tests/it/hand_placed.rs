//! Hand-placed calibration: static detection on continuous logs, the orientation-free
//! solver, and its failure modes.

use accel_model::{
    ErrorModel,
    sim::{SensorSim, random_rotations},
};
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{DetectError, SolveError};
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

/// The fit says why it stopped: a converged reason on a placed session, recorded in the
/// calibration and its file; one iteration is the iteration limit, refused with the
/// reason; impossible limits are refused as settings.
#[test]
fn the_fit_records_why_it_stopped() {
    let truth = sensor();
    let table = PositionTable::cube_26();
    let rec = SensorSim::new(truth)
        .with_noise(Vector3::repeat(NOISE))
        .static_session(table.forces(), 300, &mut StdRng::seed_from_u64(5))
        .unwrap();
    let lv = levels(&Mean, &rec.samples, None).unwrap();
    let cal = OrientationFree::default().solve(&lv).unwrap();
    let why = cal
        .termination
        .expect("an orientation-free fit records its termination");
    assert!(why.converged(), "{why}");
    assert_eq!(cal.to_file().termination, Some(why));
    let e = OrientationFree::default()
        .with_model(ModelSelection::Fixed(NormModel::Full))
        .with_max_iterations(1)
        .unwrap()
        .solve(&lv)
        .unwrap_err()
        .to_string();
    assert!(e.contains("iteration-limit"), "{e}");
    // Looser tolerances stop no later than the defaults.
    let loose = OrientationFree::default()
        .with_tolerances(1e-6, 1e-8)
        .unwrap()
        .solve(&lv)
        .unwrap();
    assert!(loose.iterations.unwrap() <= cal.iterations.unwrap());
    assert!(OrientationFree::default().with_max_iterations(0).is_err());
    for (step, cost) in [(0.0, 1e-12), (1e-12, f64::NAN), (1.0, 1e-12), (-1e-3, 1e-3)] {
        assert!(
            OrientationFree::default()
                .with_tolerances(step, cost)
                .is_err(),
            "{step} {cost}"
        );
    }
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
            Error::Solve(SolveError::TooFewPositions {
                needed: 7,
                got: 5,
                ..
            })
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
        Error::Solve(SolveError::DegenerateDesign { condition, reason }) => {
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
        Err(Error::Solve(SolveError::DegenerateDesign { .. }))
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
        matches!(&e, Error::Detect(DetectError::BadLog { reason }) if reason.contains("no still period")),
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
        Err(Error::Detect(DetectError::BadLog { reason })) => reason,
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

/// The six-face protocols (imucal's Ferraris, ArduPilot's and PX4's accelerometer
/// calibration), in two stop orders, each face placed with 1 deg sd of tilt per axis: the
/// faces are found without labels and solved as known positions, bias and every entry of
/// K within their stated sds (z-scores over 40 sessions: rms near 1, none beyond 4.5).
#[test]
fn six_faces_in_any_order_are_known_positions_within_their_stated_errors() {
    use twelve_pos::{faces::Face, solver::Faces};
    let truth = sensor();
    let sim = SensorSim::new(truth.clone())
        .with_noise(Vector3::repeat(NOISE))
        .with_placement_error_deg(1.0);
    // imucal's order, and ArduPilot's (level, left side, right side, nose down, nose up,
    // on its back) for a sensor in the vehicle's forward-right-down frame.
    let ardupilot = [
        Face::ZDown,
        Face::YUp,
        Face::YDown,
        Face::XDown,
        Face::XUp,
        Face::ZUp,
    ];
    assert_eq!(ardupilot.map(Face::ardupilot)[0], "level");
    let mut z = Vec::new();
    for seed in 0..40u64 {
        let order: Vec<Face> = if seed % 2 == 0 {
            Face::ALL.to_vec()
        } else {
            ardupilot.to_vec()
        };
        let forces: Vec<Vector3<f64>> = order.iter().map(|f| f.force()).collect();
        let mut rng = StdRng::seed_from_u64(600 + seed);
        let rec = sim.static_session(&forces, 400, &mut rng).unwrap();
        let lv = levels(&Mean, &rec.samples, None).unwrap();
        let cal = Faces::default().solve(&lv).unwrap();
        let summary = cal.faces.as_ref().unwrap();
        assert_eq!(
            summary.per_pose,
            order.iter().map(|f| Some(*f)).collect::<Vec<_>>()
        );
        assert_eq!(cal.method, "faces");
        let (bs, ks) = (cal.bias_std.unwrap(), cal.matrix_std.unwrap());
        for i in 0..3 {
            z.push((cal.model.bias()[i] - truth.bias()[i]) / bs[i]);
            for j in 0..3 {
                z.push((cal.model.matrix()[(i, j)] - truth.matrix()[(i, j)]) / ks[(i, j)]);
            }
        }
    }
    let rms = (z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64).sqrt();
    let worst = z.iter().fold(0.0_f64, |m, v| m.max(v.abs()));

    // The stated sds are not too narrow (rms <= 1.3) nor far too wide (>= 0.5).
    assert!((0.5..=1.3).contains(&rms), "z rms {rms}");
    assert!(worst < 4.5, "largest |z| {worst}");
}

/// Faces up to 4.5 deg off are still faces; poses tilted 10 deg or more from every face
/// are solved by their gravity norm beside them ("faces+orientation-free"). With faces
/// that far off the placement tilt is given as 3 deg (their rms is 2.7).
#[test]
fn faces_up_to_five_degrees_off_and_tilted_poses_are_solved_together() {
    use twelve_pos::{faces::Face, faces::nearest, solver::Faces};
    let truth = sensor();
    let sim = SensorSim::new(truth.clone()).with_noise(Vector3::repeat(NOISE));
    let mut rng = StdRng::seed_from_u64(71);
    // Each face tilted by 0, 0.9, ... 4.5 deg about an axis across it.
    let mut forces: Vec<Vector3<f64>> = Face::ALL
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let across = Vector3::from_fn(|i, _| if i == (f.axis() + 1) % 3 { 1.0 } else { 0.0 });
            Rotation3::from_scaled_axis(across * (0.9 * k as f64).to_radians()) * f.force()
        })
        .collect();
    let faces_only = {
        let rec = sim.static_session(&forces, 400, &mut rng).unwrap();
        Faces::default()
            .with_tilt_sd_deg(3.0)
            .unwrap()
            .solve(&levels(&Mean, &rec.samples, None).unwrap())
            .unwrap()
    };
    assert_eq!(faces_only.faces.as_ref().unwrap().face_count(), 6);
    let tilted: Vec<Vector3<f64>> = random_rotations(40, &mut rng)
        .iter()
        .map(|r| r.inverse() * Vector3::z())
        .filter(|f| nearest(f).unwrap().1 >= 10.0)
        .take(12)
        .collect();
    assert_eq!(tilted.len(), 12);
    forces.extend(&tilted);
    let rec = sim.static_session(&forces, 400, &mut rng).unwrap();
    let cal = Faces::default()
        .with_tilt_sd_deg(3.0)
        .unwrap()
        .solve(&levels(&Mean, &rec.samples, None).unwrap())
        .unwrap();
    let summary = cal.faces.as_ref().unwrap();
    assert_eq!(cal.method, "faces+orientation-free");
    assert_eq!(summary.face_count(), 6);
    assert!(summary.per_pose[6..].iter().all(Option::is_none));
    let bs = cal.bias_std.unwrap();
    for i in 0..3 {
        let e = (cal.model.bias()[i] - truth.bias()[i]).abs();
        assert!(e < 4.5 * bs[i], "bias {i}: {e} g, sd {}", bs[i]);
    }
    // The tilted poses check the cross-axis terms the faces' tilt blurs.
    let ks = cal.matrix_std.unwrap();
    assert!(ks[(0, 1)] < faces_only.matrix_std.unwrap()[(0, 1)]);
    let e = held_out_norm_error(&cal.model, &truth, 72);
    let lv = levels(&Mean, &rec.samples, None).unwrap();
    // Auto leaves a session the norm determines to the orientation-free fit.
    let free = twelve_pos::solver::Auto::default().solve(&lv).unwrap();
    assert_eq!(free.method, "orientation-free");
    // Faces this far off cost the faces-only fit 44 mg of norm error; the tilted poses
    // bring it to 0.38 mg (orientation-free: 0.21 mg).
    let faces_err = held_out_norm_error(&faces_only.model, &truth, 72);
    assert!(
        e < 1e-3 && e < faces_err / 10.0,
        "held-out norm error {e} g, faces only {faces_err}"
    );
}

/// Six faces are never a refusal: they say what they cannot determine; five faces say
/// which is missing; poses with no face on an axis leave `Faces` refusing (typed) and
/// `Auto` solving orientation-free.
#[test]
fn faces_say_what_they_cannot_determine() {
    use twelve_pos::{
        faces::Face,
        solver::{Auto, Faces},
    };
    let truth = sensor();
    let sim = SensorSim::new(truth).with_noise(Vector3::repeat(NOISE));
    let mut rng = StdRng::seed_from_u64(73);
    let six: Vec<Vector3<f64>> = Face::ALL.iter().map(|f| f.force()).collect();
    let rec = sim.static_session(&six, 300, &mut rng).unwrap();
    let cal = Faces::default()
        .solve(&levels(&Mean, &rec.samples, None).unwrap())
        .unwrap();
    let s = cal.faces.as_ref().unwrap();
    assert_eq!(s.dof, 6);
    assert!(
        s.limits
            .iter()
            .any(|l| l.contains("misalignment from a face's tilt")),
        "{:?}",
        s.limits
    );
    assert!(cal.text("g", None).contains("faces: 6 of 6 poses"));
    let rec = sim.static_session(&six[..5], 300, &mut rng).unwrap();
    let cal = Faces::default()
        .solve(&levels(&Mean, &rec.samples, None).unwrap())
        .unwrap();
    let s = cal.faces.as_ref().unwrap();
    assert!(
        s.limits
            .iter()
            .any(|l| l.contains("no pose on the face -z")),
        "{:?}",
        s.limits
    );
    // Tilted poses only: no face on any axis.
    let tilted: Vec<Vector3<f64>> = random_rotations(14, &mut rng)
        .iter()
        .map(|r| r.inverse() * Vector3::new(1.0, 1.0, 1.0).normalize())
        .filter(|f| twelve_pos::faces::nearest(f).unwrap().1 > 10.0)
        .collect();
    let rec = sim.static_session(&tilted, 300, &mut rng).unwrap();
    let lv = levels(&Mean, &rec.samples, None).unwrap();
    assert!(matches!(
        Faces::default().solve(&lv),
        Err(Error::Solve(SolveError::DegenerateDesign { .. }))
    ));
    assert_eq!(
        Auto::default().solve(&lv).unwrap().method,
        "orientation-free"
    );
}
