//! The gyroscope from a simulated hand-held session with known truth: poses held still,
//! turned between at a constant body rate, the accelerometer and the gyroscope sampled at
//! 100 Hz with white noise. The fit must find `K_g` and the bias within their stated
//! standard deviations (z-scores over seeds and entries), and predict held-out moves.

use accel_model::sim::random_rotations;
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};
use twelve_pos::{detect::Detector, gyro, io::Log};

struct Session {
    t: Vec<f64>,
    accel: Vec<Vector3<f64>>,
    gyro: Vec<Vector3<f64>>,
}

/// `poses` held `hold_s` (the first 3 s), moved between in `move_s` at a constant body
/// rate; the gyroscope reads `bias + k w + noise`, the accelerometer (ideal, g) `R^T e_z +
/// noise`.
fn session(seed: u64, poses: usize, k: &Matrix3<f64>, bias: &Vector3<f64>) -> Session {
    let mut rng = StdRng::seed_from_u64(seed);
    let rs = random_rotations(poses, &mut rng);
    session_of(&rs, &mut rng, k, bias)
}

fn session_of(
    rs: &[Rotation3<f64>],
    rng: &mut StdRng,
    k: &Matrix3<f64>,
    bias: &Vector3<f64>,
) -> Session {
    let (dt, hold_s, move_s) = (0.01, 2.0, 1.5);
    let acc_noise = Normal::new(0.0, 0.002).unwrap();
    let gyro_noise = Normal::new(0.0, 0.002).unwrap();
    let mut s = Session {
        t: Vec::new(),
        accel: Vec::new(),
        gyro: Vec::new(),
    };
    let push = |s: &mut Session, r: &Rotation3<f64>, w: Vector3<f64>, rng: &mut StdRng| {
        let n3 = |d: &Normal<f64>, rng: &mut StdRng| {
            Vector3::new(d.sample(rng), d.sample(rng), d.sample(rng))
        };
        s.t.push(s.t.len() as f64 * dt);
        s.accel
            .push(r.inverse() * Vector3::z() + n3(&acc_noise, rng));
        s.gyro.push(bias + k * w + n3(&gyro_noise, rng));
    };
    for (i, r) in rs.iter().enumerate() {
        let hold = if i == 0 { 3.0 } else { hold_s };
        for _ in 0..(hold / dt) as usize {
            push(&mut s, r, Vector3::zeros(), rng);
        }
        if let Some(next) = rs.get(i + 1) {
            // Body rate: R(t) = R_i exp(t w), so w = log(R_i^T R_{i+1}) / T.
            let w = (r.inverse() * next).scaled_axis() / move_s;
            let steps = (move_s / dt) as usize;
            for j in 0..steps {
                let at = *r * Rotation3::from_scaled_axis(w * (j as f64 + 0.5) * dt);
                push(&mut s, &at, w, rng);
            }
        }
    }
    s
}

#[test]
fn a_simulated_gyroscope_is_recovered_within_its_stated_errors() {
    let k = Matrix3::new(
        1.01, 0.004, -0.003, 0.002, 0.995, 0.006, -0.005, 0.003, 1.02,
    );
    let bias = Vector3::new(0.01, -0.02, 0.005);
    let (mut z2, mut n) = (0.0, 0.0);
    let truth = gyro::GyroDecomposition::of(&k);
    let (mut zd2, mut nd) = (0.0, 0.0);
    for seed in 0..8 {
        let s = session(seed, 20, &k, &bias);
        let log = Log {
            t: s.t.clone(),
            samples: s.accel.clone(),
        };
        let found = Detector::default().detect(&log).unwrap();
        assert_eq!(found.len(), 20, "seed {seed}");
        let g = gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, 1.0).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let z = (g.matrix[(i, j)] - k[(i, j)]) / g.matrix_std[(i, j)];
                assert!(
                    z.abs() < 5.0,
                    "seed {seed}: K[{i}][{j}] {} vs {}",
                    g.matrix[(i, j)],
                    k[(i, j)]
                );
                z2 += z * z;
                n += 1.0;
            }
            let zb = (g.bias[i] - bias[i]) / g.bias_std[i];
            assert!(
                zb.abs() < 5.0,
                "seed {seed}: bias {i} {} vs {}",
                g.bias[i],
                bias[i]
            );
        }
        // The decomposition's terms within their stated sds of the truth's.
        let (d, sd) = (g.decompose(), &g.decomposition_std);
        let terms = [
            (d.scale, truth.scale, sd.scale, "scale"),
            (
                d.non_orthogonality,
                truth.non_orthogonality,
                sd.non_orthogonality,
                "non-orthogonality",
            ),
            (
                d.rotation_deg,
                truth.rotation_deg,
                sd.rotation_deg,
                "rotation",
            ),
        ];
        for (fit, t, s, name) in terms {
            for i in 0..3 {
                let z = (fit[i] - t[i]) / s[i];
                assert!(
                    z.abs() < 5.0,
                    "seed {seed}: {name} {i}: {} vs {} +- {}",
                    fit[i],
                    t[i],
                    s[i]
                );
                zd2 += z * z;
                nd += 1.0;
            }
        }
        // The fit explains the moves; uncalibrated (identity) they miss by the scale and
        // cross-axis errors.
        let (before, after) = (g.nominal_rms_deg, g.rms_deg);
        assert!(after < 0.5 * before, "seed {seed}: {after} vs {before}");
        // Held-out moves predicted about as well as fitted ones (no overfit).
        let held = gyro::cross_validate(&s.t, &s.gyro, &found, |a| *a, 1.0, 5).unwrap();
        let held_rms = held.rms_deg;
        assert!(
            held_rms < 3.0 * g.rms_deg.max(0.01),
            "seed {seed}: held-out {held_rms} vs fit {}",
            g.rms_deg
        );
    }
    // The stated standard deviations are honest: rms z over the 72 entries near 1. For 72
    // independent unit normals rms z has sd 1/sqrt(144) = 0.083, so 0.7-1.3 is 3.6 sd
    // (the nine entries of one seed are correlated, which widens the spread somewhat).
    // Measured 1.03.
    let z_rms = (z2 / n).sqrt();
    println!("rms z of K_g over {n} entries: {z_rms:.2}");
    assert!((0.7..=1.3).contains(&z_rms), "rms z of K_g: {z_rms}");
    // The same band for the 72 terms of the decomposition (scale, non-orthogonality,
    // rotation: their sds propagated from the same covariance).
    let zd_rms = (zd2 / nd).sqrt();
    println!("rms z of the decomposition over {nd} terms: {zd_rms:.2}");
    assert!(
        (0.7..=1.3).contains(&zd_rms),
        "rms z of the decomposition: {zd_rms}"
    );
}

#[test]
fn too_few_moves_and_mismatched_input_are_typed_errors() {
    let k = Matrix3::identity();
    let s = session(1, 5, &k, &Vector3::zeros());
    let log = Log {
        t: s.t.clone(),
        samples: s.accel.clone(),
    };
    let found = Detector::default().detect(&log).unwrap();
    assert!(matches!(
        gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, 1.0),
        Err(twelve_pos::Error::Solve(
            twelve_pos::SolveError::TooFewPositions { .. }
        ))
    ));
    assert!(matches!(
        gyro::calibrate(&s.t[1..], &s.gyro, &found, |a| *a, 1.0),
        Err(twelve_pos::Error::InvalidSetting { .. })
    ));
    assert!(gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, f64::NAN).is_err());
    let mut bad = s.gyro.clone();
    bad[700] = Vector3::new(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        gyro::calibrate(&s.t, &bad, &found, |a| *a, 1.0),
        Err(twelve_pos::Error::InvalidSetting { .. })
    ));
}

/// The wrong unit (rad/s data declared deg/s) or a placeholder column is refused as
/// implausible, not returned as a calibration.
#[test]
fn a_gyroscope_that_does_not_measure_the_moves_is_refused() {
    let k = Matrix3::identity();
    let s = session(3, 12, &k, &Vector3::zeros());
    let log = Log {
        t: s.t.clone(),
        samples: s.accel.clone(),
    };
    let found = Detector::default().detect(&log).unwrap();
    let deg = 180.0 / std::f64::consts::PI;
    assert!(matches!(
        gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, deg),
        Err(twelve_pos::Error::Solve(
            twelve_pos::SolveError::Implausible { .. }
        ))
    ));
    // A column that reads noise only (no rotation recorded).
    let flat: Vec<Vector3<f64>> = s
        .gyro
        .iter()
        .enumerate()
        .map(|(i, _)| Vector3::repeat(1e-3 * (i % 3) as f64))
        .collect();
    assert!(gyro::calibrate(&s.t, &flat, &found, |a| *a, 1.0).is_err());
    // Time stamps at half the true rate: every scale doubles, and the refusal points at
    // the time base rather than the columns.
    let slow: Vec<f64> = s.t.iter().map(|t| 2.0 * t).collect();
    let slow_found = Detector::default()
        .detect(&Log {
            t: slow.clone(),
            samples: s.accel.clone(),
        })
        .unwrap();
    match gyro::calibrate(&slow, &s.gyro, &slow_found, |a| *a, 1.0) {
        Err(twelve_pos::Error::Solve(twelve_pos::SolveError::Implausible { reason })) => {
            assert!(reason.contains("time base"), "{reason}")
        }
        other => panic!("a doubled time base was not refused: {other:?}"),
    }
    // The right unit passes.
    assert!(gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, 1.0).is_ok());
}

/// Moves that turn about y only: the x and z scale factors are named weak, with the turn
/// that fixes them, or the fit is refused as undetermined; never a confident x scale.
#[test]
fn a_scale_factor_without_turns_about_its_axis_is_named_weak() {
    let mut rng = StdRng::seed_from_u64(11);
    let base = Rotation3::from_euler_angles(0.4, 0.3, 0.2);
    let rs: Vec<Rotation3<f64>> = (0..16)
        .map(|i| base * Rotation3::from_euler_angles(0.0, 0.9 * ((i * 7) % 5) as f64 - 1.8, 0.0))
        .collect();
    let s = session_of(&rs, &mut rng, &Matrix3::identity(), &Vector3::zeros());
    let log = Log {
        t: s.t.clone(),
        samples: s.accel.clone(),
    };
    let found = Detector::default().detect(&log).unwrap();
    match gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, 1.0) {
        Ok(g) => {
            println!("turned {:?}, weak {:?}", g.turned_deg, g.weak);
            assert!(
                g.weak.iter().any(|w| w.starts_with("scale x")),
                "{:?}, sd {}",
                g.weak,
                g.matrix_std[(0, 0)]
            );
        }
        Err(e) => assert!(
            matches!(
                e,
                twelve_pos::Error::Solve(
                    twelve_pos::SolveError::SolverFailed { .. }
                        | twelve_pos::SolveError::Implausible { .. }
                )
            ),
            "{e}"
        ),
    }
}

/// Moves mostly about y, with turns of about 0.3 deg about x and z: the fit is determined,
/// but the x and z scale factors only weakly. They are named weak from the moves alone
/// whatever ridge the cross-validation chose (a ridge bounds the stated sd by its prior's,
/// so judged by that they looked determined), and every term is within 3 stated sd of
/// the truth (the stated prior is no narrower than `gyro::RIDGE_SD_FLOOR`); a session
/// turned about every axis names nothing.
#[test]
fn terms_the_moves_barely_determine_are_named_weak_under_the_ridge() {
    let mut named = 0;
    for seed in 0..5 {
        let mut rng = StdRng::seed_from_u64(20 + seed);
        let base = Rotation3::from_euler_angles(0.4, 0.3, 0.2);
        let small = Normal::new(0.0, 0.005).unwrap();
        let rs: Vec<Rotation3<f64>> = (0..20)
            .map(|i| {
                let y = 0.9 * ((i * 7) % 5) as f64 - 1.8;
                base * Rotation3::from_euler_angles(
                    small.sample(&mut rng),
                    y,
                    small.sample(&mut rng),
                )
            })
            .collect();
        let k = Matrix3::new(1.01, 0.004, -0.003, 0.002, 0.99, 0.005, -0.004, 0.003, 1.02);
        let s = session_of(&rs, &mut rng, &k, &Vector3::zeros());
        let log = Log {
            t: s.t.clone(),
            samples: s.accel.clone(),
        };
        let found = Detector::default().detect(&log).unwrap();
        let g = gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, 1.0).unwrap();
        println!(
            "seed {seed}: ridge {}, x {:.4} z {:.4} sd x {:.4} y {:.4} z {:.4}, weak {:?}",
            g.ridge,
            g.matrix[(0, 0)],
            g.matrix[(2, 2)],
            g.matrix_std[(0, 0)],
            g.matrix_std[(1, 1)],
            g.matrix_std[(2, 2)],
            g.weak
        );
        assert!(
            g.weak.iter().any(|w| w.starts_with("scale x")),
            "seed {seed}: {:?}",
            g.weak
        );
        assert!(
            !g.weak.iter().any(|w| w.starts_with("scale y")),
            "seed {seed}: {:?}",
            g.weak
        );
        // Stated honestly: a term shrunk to the nominal by the ridge is not stated at the
        // ridge's width (it was +-0.13 % for a scale 1 % off, 7.5 sd).
        for (a, b) in (0..3).flat_map(|a| (0..3).map(move |b| (a, b))) {
            let z = (g.matrix[(a, b)] - k[(a, b)]) / g.matrix_std[(a, b)];
            assert!(z.abs() <= 3.0, "seed {seed}: K_g[{a}][{b}] {z:.1} sd off");
        }
        named += usize::from(g.ridge > 0.0);
    }
    assert!(
        named >= 1,
        "no session under a ridge: the test does not test it"
    );
    // Turned about every axis: nothing is weak.
    for seed in 0..3 {
        let s = session(seed, 25, &Matrix3::identity(), &Vector3::zeros());
        let log = Log {
            t: s.t.clone(),
            samples: s.accel.clone(),
        };
        let found = Detector::default().detect(&log).unwrap();
        let g = gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, 1.0).unwrap();
        assert!(g.weak.is_empty(), "seed {seed}: {:?}", g.weak);
    }
}

/// The accelerometer's uncertainty carried into `K_g`: finite, small beside the fit's own
/// on a well-measured session, and growing as the square root of the accelerometer's
/// covariance (scaled by 100: the contribution by 10), so the propagation follows it.
#[test]
fn the_accelerometer_uncertainty_is_carried_into_k_g() {
    use twelve_pos::solver::{OrientationFree, Solver};
    let k = Matrix3::new(
        1.01, 0.004, -0.003, 0.002, 0.995, 0.006, -0.005, 0.003, 1.02,
    );
    let s = session(4, 20, &k, &Vector3::zeros());
    let log = Log {
        t: s.t.clone(),
        samples: s.accel.clone(),
    };
    let found = Detector::default().detect(&log).unwrap();
    let levels: Vec<_> = found.iter().map(|iv| iv.level.clone()).collect();
    let mut accel = OrientationFree::default().solve(&levels).unwrap();
    let g = gyro::calibrate(&s.t, &s.gyro, &found, |a| accel.model.correct(a), 1.0).unwrap();
    let c1 = gyro::accel_contribution(&s.t, &s.gyro, &found, &accel, 1.0, &g)
        .unwrap()
        .unwrap();
    for i in 0..3 {
        assert!(
            c1[(i, i)].is_finite() && c1[(i, i)] < g.matrix_std[(i, i)],
            "{c1:?} vs {:?}",
            g.matrix_std
        );
    }
    let q = accel.quality.as_mut().unwrap();
    for row in q.covariance.iter_mut() {
        for v in row.iter_mut() {
            *v *= 100.0;
        }
    }
    let c2 = gyro::accel_contribution(&s.t, &s.gyro, &found, &accel, 1.0, &g)
        .unwrap()
        .unwrap();
    for i in 0..3 {
        let ratio = c2[(i, i)] / c1[(i, i)];
        assert!((9.0..=11.0).contains(&ratio), "axis {i}: {ratio}");
    }
}

/// A turn about the vertical between two poses leaves gravity where it was, so the
/// accelerometer's detector joins the two poses into one still interval; the gyroscope
/// reads the turn inside it. The bias must come from the still parts only: within 4 sd of
/// the truth, the sd being what the noise gives (0.002 rad/s over the still samples) and
/// the stated one at most 3x that (averaging the turn in put the bias 0.03 rad/s off, and
/// the stated sd with it).
#[test]
fn a_turn_about_the_vertical_inside_a_pose_does_not_move_the_bias() {
    let k = Matrix3::new(
        1.01, 0.004, -0.003, 0.002, 0.995, 0.006, -0.005, 0.003, 1.02,
    );
    let bias = Vector3::new(0.01, -0.02, 0.005);
    let mut rng = StdRng::seed_from_u64(21);
    let mut rs = random_rotations(20, &mut rng);
    for at in [4, 12] {
        let yaw = Rotation3::from_axis_angle(&Vector3::z_axis(), 1.2);
        rs.insert(at + 1, yaw * rs[at]);
    }
    let s = session_of(&rs, &mut rng, &k, &bias);
    let log = Log {
        t: s.t.clone(),
        samples: s.accel.clone(),
    };
    let found = Detector::default().detect(&log).unwrap();
    assert_eq!(found.len(), 20, "the two yaw turns join their poses");
    let g = gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, 1.0).unwrap();
    let still: usize = found.iter().map(|iv| iv.end - iv.start).sum();
    let sd = 0.002 / (still as f64).sqrt();
    for i in 0..3 {
        assert!(
            (g.bias[i] - bias[i]).abs() < 4.0 * sd && g.bias_std[i] < 3.0 * sd,
            "bias {i}: {} vs {} (stated sd {}, noise sd {sd})",
            g.bias[i],
            bias[i],
            g.bias_std[i]
        );
    }
}

/// Samples lost in the middle of a move (a logger's dropout): the turn made while nothing
/// was recorded cannot be integrated, so that move is left out of the fit, and the others
/// give the same calibration within its errors. Integrated over the hole, the move's
/// residual is the part of the turn that the hole hid.
#[test]
fn a_move_with_lost_samples_is_left_out() {
    let k = Matrix3::new(
        1.01, 0.004, -0.003, 0.002, 0.995, 0.006, -0.005, 0.003, 1.02,
    );
    let bias = Vector3::new(0.01, -0.02, 0.005);
    let s = session(3, 20, &k, &bias);
    let log = Log {
        t: s.t.clone(),
        samples: s.accel.clone(),
    };
    let found = Detector::default().detect(&log).unwrap();
    let whole = gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, 1.0).unwrap();
    // 0.3 s lost in the middle of the move after pose 7 (index 6).
    let mid = (found[6].end + found[7].start) / 2;
    let keep = |k: usize| !(mid..mid + 30).contains(&k);
    let t: Vec<f64> = (0..s.t.len())
        .filter(|&k| keep(k))
        .map(|k| s.t[k])
        .collect();
    let accel: Vec<_> = (0..s.t.len())
        .filter(|&k| keep(k))
        .map(|k| s.accel[k])
        .collect();
    let rates: Vec<_> = (0..s.t.len())
        .filter(|&k| keep(k))
        .map(|k| s.gyro[k])
        .collect();
    let holed = Detector::default()
        .detect(&Log {
            t: t.clone(),
            samples: accel,
        })
        .unwrap();
    assert_eq!(holed.len(), 20);
    let g = gyro::calibrate(&t, &rates, &holed, |a| *a, 1.0).unwrap();
    assert_eq!(g.moves.len(), whole.moves.len() - 1);
    assert!(g.moves.iter().all(|m| m.from != 6), "{:?}", g.moves);
    for i in 0..3 {
        for j in 0..3 {
            let d = (g.matrix[(i, j)] - k[(i, j)]) / g.matrix_std[(i, j)];
            assert!(
                d.abs() < 5.0,
                "K[{i}][{j}] {} vs {}",
                g.matrix[(i, j)],
                k[(i, j)]
            );
        }
    }
}

/// Poses `rs` as in [`session_of`], then after pose `at`, for each `(at, axis)` of
/// `turns`, a hold with that body axis up and a full revolution about it (2 s at a
/// constant body rate), back to the same pose, before the move to pose `at + 1`.
fn session_with_turns(
    rs: &[Rotation3<f64>],
    turns: &[(usize, usize)],
    seed: u64,
    k: &Matrix3<f64>,
    bias: &Vector3<f64>,
) -> Session {
    let mut poses = Vec::new();
    let mut revolve = Vec::new();
    for (i, r) in rs.iter().enumerate() {
        poses.push(*r);
        revolve.push(None);
        for &(_, axis) in turns.iter().filter(|(at, _)| *at == i) {
            // Body axis `axis` up: R^T e_z = e_axis.
            let mut e = Vector3::zeros();
            e[axis] = 1.0;
            let up =
                Rotation3::rotation_between(&e, &Vector3::z()).unwrap_or_else(Rotation3::identity);
            poses.push(up);
            revolve.push(Some(e));
        }
    }
    let mut rng = StdRng::seed_from_u64(seed);
    let (dt, move_s, turn_s) = (0.01, 1.5, 2.0);
    let noise = Normal::new(0.0, 0.002).unwrap();
    let mut s = Session {
        t: Vec::new(),
        accel: Vec::new(),
        gyro: Vec::new(),
    };
    let mut push = |s: &mut Session, r: &Rotation3<f64>, w: Vector3<f64>| {
        let mut n3 = || Vector3::from_fn(|_, _| noise.sample(&mut rng));
        s.t.push(s.t.len() as f64 * dt);
        s.accel.push(r.inverse() * Vector3::z() + n3());
        s.gyro.push(bias + k * w + n3());
    };
    for (i, r) in poses.iter().enumerate() {
        let hold = if i == 0 { 3.0 } else { 2.0 };
        for _ in 0..(hold / dt) as usize {
            push(&mut s, r, Vector3::zeros());
        }
        if let Some(axis) = revolve[i] {
            let w = axis * std::f64::consts::TAU / turn_s;
            for j in 0..(turn_s / dt) as usize {
                push(
                    &mut s,
                    &(*r * Rotation3::from_scaled_axis(w * (j as f64 + 0.5) * dt)),
                    w,
                );
            }
            for _ in 0..(2.0 / dt) as usize {
                push(&mut s, r, Vector3::zeros());
            }
        }
        if let Some(next) = poses.get(i + 1) {
            let w = (r.inverse() * next).scaled_axis() / move_s;
            for j in 0..(move_s / dt) as usize {
                push(
                    &mut s,
                    &(*r * Rotation3::from_scaled_axis(w * (j as f64 + 0.5) * dt)),
                    w,
                );
            }
        }
    }
    s
}

/// Full turns about x, y and z (each axis vertical, the box turned on a table and back to
/// the same pose, which the accelerometer does not see) are found without labels inside
/// the still intervals and hold the scales beside the moves of 8 random poses: K_g lies
/// within its stated sds and the turns read 360 deg within theirs.
#[test]
fn full_turns_are_found_and_hold_the_scales() {
    let k = Matrix3::new(
        1.015, 0.004, -0.003, 0.002, 0.985, 0.006, -0.005, 0.003, 1.02,
    );
    let bias = Vector3::new(0.01, -0.02, 0.005);
    let mut z2 = Vec::new();
    for seed in 0..6u64 {
        let rs = random_rotations(8, &mut StdRng::seed_from_u64(900 + seed));
        let s = session_with_turns(&rs, &[(2, 0), (4, 1), (6, 2)], seed, &k, &bias);
        let log = Log {
            t: s.t.clone(),
            samples: s.accel.clone(),
        };
        let found = Detector::default().detect(&log).unwrap();
        // A turn about the vertical leaves gravity in place: each turn's pose is one
        // still interval to the accelerometer, the turn inside it.
        assert_eq!(found.len(), 8 + 3, "seed {seed}");
        let g = gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, 1.0).unwrap();
        let axes: Vec<usize> = g.turns.iter().map(|t| t.axis).collect();
        assert_eq!(axes, [0, 1, 2], "seed {seed}");
        for t in &g.turns {
            assert!((t.known_deg - 360.0).abs() < 1e-9);
            // The true turn is exactly one revolution: within 4 of its sd (the known
            // angle's, which includes the integration's noise).
            assert!(
                (t.fitted_deg - 360.0).abs() < 4.0 * t.sd_deg,
                "seed {seed}: {t:?}"
            );
        }
        for i in 0..3 {
            for j in 0..3 {
                let z = (g.matrix[(i, j)] - k[(i, j)]) / g.matrix_std[(i, j)];
                assert!(z.abs() < 5.0, "seed {seed}: K[{i}][{j}] z {z}");
                z2.push(z);
            }
        }
    }
    let rms = (z2.iter().map(|z| z * z).sum::<f64>() / z2.len() as f64).sqrt();
    assert!((0.4..=1.3).contains(&rms), "rms z {rms}");
}

/// A gyroscope logged in raw counts at each usual full-scale step (131, 65.5, 32.8 and
/// 16.4 counts per deg/s), 1-2 % off its datasheet: the moves give the step, and the
/// calibration from it finds each scale within 3 % of the datasheet and within its stated
/// sds of the truth.
#[test]
fn a_raw_count_gyroscope_is_calibrated_at_each_full_scale_step() {
    let rel = Matrix3::new(
        1.012, 0.004, -0.003, 0.002, 0.985, 0.006, -0.005, 0.003, 1.018,
    );
    for (n, step) in [131.0, 65.5, 32.8, 16.4].into_iter().enumerate() {
        let per_rad = step * 180.0 / std::f64::consts::PI;
        let k = rel * per_rad;
        let bias = Vector3::new(12.0, -30.0, 4.0);
        let s = session(40 + n as u64, 20, &k, &bias);
        let log = Log {
            t: s.t.clone(),
            samples: s.accel.clone(),
        };
        let found = Detector::default().detect(&log).unwrap();
        let sens = gyro::sensitivity(&s.t, &s.gyro, &found, |a| *a).unwrap();
        assert_eq!(sens.step_counts_per_dps, Some(step), "{sens:?}");
        let g = gyro::calibrate(&s.t, &s.gyro, &found, |a| *a, sens.counts_per_rad_s()).unwrap();
        for i in 0..3 {
            let sheet = g.matrix[(i, i)] / per_rad - 1.0;
            assert!(sheet.abs() < 0.03, "step {step}: axis {i} {sheet:+e}");
            let z = (g.matrix[(i, i)] - k[(i, i)]) / g.matrix_std[(i, i)];
            assert!(z.abs() < 5.0, "step {step}: axis {i} z {z}");
        }
    }
}

/// A record player at 33 1/3 and 45 rpm, the gyroscope (1-2 % scale errors, cross-axis
/// terms) placed on it in 15 random orientations at each speed, picked up and turned
/// between them (1 s moves while the table turns), 2 s at rest first: the fit at both
/// speeds leaves the magnitudes within 0.1 % rms, each speed held out is predicted by the
/// other to 0.1 % rms (raw: about 1-2 %), and `K_g K_g^T` (frame-free) matches the
/// truth's within 0.1 %.
#[test]
fn a_turntable_session_calibrates_and_predicts_the_other_speed() {
    let k = Matrix3::new(
        1.015, 0.004, -0.003, 0.002, 0.985, 0.006, -0.005, 0.003, 1.02,
    );
    let bias = Vector3::new(0.01, -0.02, 0.005);
    let speeds = [
        33.333_333 * std::f64::consts::TAU / 60.0,
        45.0 * std::f64::consts::TAU / 60.0,
    ];
    let mut rng = StdRng::seed_from_u64(77);
    let noise = Normal::new(0.0, 0.002).unwrap();
    let dt = 0.01;
    let (mut t, mut g) = (Vec::new(), Vec::new());
    let mut push = |w: Vector3<f64>, rng: &mut StdRng| {
        t.push(t.len() as f64 * dt);
        g.push(bias + k * w + Vector3::from_fn(|_, _| noise.sample(rng)));
    };
    for _ in 0..200 {
        push(Vector3::zeros(), &mut rng);
    }
    let mut last = Rotation3::identity();
    for &speed in &speeds {
        for r in random_rotations(15, &mut rng) {
            // The move: a geodesic from the last orientation over 1 s, on the table.
            let step = (last.inverse() * r).scaled_axis();
            for j in 0..100 {
                let at = last * Rotation3::from_scaled_axis(step * (j as f64 + 0.5) / 100.0);
                push(at.inverse() * Vector3::z() * speed + step, &mut rng);
            }
            for _ in 0..300 {
                push(r.inverse() * Vector3::z() * speed, &mut rng);
            }
            last = r;
        }
    }
    let cal = gyro::calibrate_turntable(&t, &g, &speeds, 1.0).unwrap();
    let spins = cal.segments.iter().filter(|s| s.table_rad_s > 0.0).count();
    assert_eq!(spins, 30, "{} unassigned", cal.unassigned);
    assert!(cal.rms_rel < 1e-3, "fit rms {:e}", cal.rms_rel);
    assert!(cal.raw_rms_rel > 5e-3, "raw rms {:e}", cal.raw_rms_rel);
    assert_eq!(cal.held_out.len(), 2);
    println!(
        "turntable: fit {:.4} % rms (raw {:.3} %), held out {:?}",
        cal.rms_rel * 100.0,
        cal.raw_rms_rel * 100.0,
        cal.held_out
    );
    for h in &cal.held_out {
        assert!(h.rms_rel < 1e-3, "{h:?}");
        assert!(h.raw_rms_rel > 5.0 * h.rms_rel, "{h:?}");
    }
    let kk = |m: &Matrix3<f64>| m * m.transpose();
    let rel = (kk(&cal.matrix) - kk(&k)).norm() / kk(&k).norm();
    assert!(rel < 1e-3, "K K^T relative error {rel:e}");
    let db = (cal.bias - bias).abs().max();
    assert!(
        db < 5.0 * cal.bias_std.max() + 1e-12,
        "bias {db:e} sd {:e}",
        cal.bias_std.max()
    );
    assert!(cal.limits.iter().any(|l| l.contains("not its frame")));
}
