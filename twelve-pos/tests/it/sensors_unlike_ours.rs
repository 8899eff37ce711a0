//! Sensors unlike ours: a low-noise sensor (1e-4 g, an AHRS class part) held in a hand
//! whose tremor, not the sensor, sets the floor of each pose, in a log that starts moving;
//! 16 poses, the range where a 6-or-9 model choice is hardest. Detection must find every
//! pose whole and never reach into a move.

use accel_model::{
    ErrorModel,
    sim::{HandSession, SensorSim, handheld_sensor, random_rotations},
};
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{Level, io::Log};

use crate::support;

/// One session: the log (first pose's hold cut to its last second, so the log starts
/// with a move) and the true still periods.
fn session(seed: u64, tremor_g: f64) -> (Log, Vec<(f64, f64)>) {
    let mut rng = StdRng::seed_from_u64(seed);
    let truth: ErrorModel = handheld_sensor();
    let sim = SensorSim::new(truth)
        .with_noise(Vector3::repeat(1e-4))
        .with_rate(100.0);
    let plan = HandSession::new(random_rotations(16, &mut rng), 5.0, 5.0)
        .with_moves(1.5, 0.2, true)
        .with_tremor(tremor_g);
    let rec = sim.hand_session(&plan, &mut rng).unwrap();
    // Start at 4.5 s: half a second of the first pose (too short to count), then moves.
    let k = rec.t.iter().position(|&t| t >= 4.5).unwrap();
    let t0 = rec.t[k];
    let log = Log {
        t: rec.t[k..].iter().map(|t| t - t0).collect(),
        samples: rec.samples[k..].to_vec(),
    };
    let still = rec.still[1..]
        .iter()
        .map(|(a, b)| (a - t0, b - t0))
        .collect();
    (log, still)
}

#[test]
fn a_low_noise_sensor_in_a_trembling_hand_gives_every_pose_whole() {
    for seed in 0..20 {
        for tremor in [0.0, 3e-4, 1e-3, 3e-3] {
            let (log, still) = session(seed, tremor);
            support::detected_in_still(&log, &still, &format!("seed {seed}, tremor {tremor} g"));
        }
    }
}

/// `poses` random poses of the hand-held sensor whose levels are off by 1 mg per axis
/// (settling, temperature, the hand) while their within-pose scatter says 0.1 mg.
fn scattering_poses(poses: usize, seed: u64) -> Vec<Level> {
    use accel_model::sim::gaussian3;
    let truth = handheld_sensor();
    let mut rng = StdRng::seed_from_u64(seed);
    random_rotations(poses, &mut rng)
        .iter()
        .map(|r| {
            let a = truth.measure(&(r.inverse() * Vector3::z())) + gaussian3(&mut rng) * 1e-3;
            Level::from_mean(None, a, Vector3::repeat(1e-4), 400)
        })
        .collect()
}

/// The root mean square.
fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// Each pose's level off by 1 mg per axis that its within-pose scatter (0.1 mg standard
/// error) does not show (settling, temperature, the hand): the stated error must hold on
/// held-out poses anyway (issue 17: the AHRS sessions' prediction was 2-4x too
/// confident). Without the extra per-pose term the rms of held-out error / stated error
/// was 2.09 here (scaling the covariance by chi2 / dof does not reach a new pose's own
/// extra error).
#[test]
fn the_stated_error_holds_when_poses_scatter_beyond_their_noise() {
    use twelve_pos::{solver::OrientationFree, validate::cross_validate};
    let (mut zs, mut extra) = (Vec::new(), Vec::new());
    for seed in 0..10 {
        let levels = scattering_poses(22, 100 + seed);
        let cv = cross_validate(&OrientationFree::default(), &levels, 5).unwrap();
        zs.push(cv.z_rms.unwrap());
        let cal = twelve_pos::solver::Solver::solve(&OrientationFree::default(), &levels).unwrap();
        extra.push(cal.quality.unwrap().extra_pose_sd_mg);
    }
    let z = rms(&zs);
    println!("rms z {z:.2}, extra per-pose error {extra:.2?} mg");
    assert!((0.7..=1.5).contains(&z), "rms z {z:.2} ({zs:.2?})");
    // The extra error found is the norm's share of 1 mg per axis: 1 mg. Each estimate has
    // 13 degrees of freedom (relative sd of tau about 1 / sqrt(2 * 13) = 0.2), so the
    // mean of ten is within 0.2 of it at 3 sd.
    let mean = extra.iter().sum::<f64>() / extra.len() as f64;
    assert!(
        (0.8..=1.2).contains(&mean),
        "extra per-pose error {mean:.2} mg ({extra:.2?})"
    );
}

/// Poses tilted in two planes only (12 in the y-z plane, 10 more in the x-z plane, 30 deg
/// apart; 4 mg noise, 200 samples a pose): the x-y cross-axis term is undetermined, and
/// the truth has one of 0.9 %. The automatic choice must not fall back on the scale model,
/// which claims that term is exactly zero: it misfits the determined x-z and y-z terms
/// too (5.0 mg true norm error over the sphere against 2.7 mg stated, before the fix),
/// and it won only because every prior's leave-one-out refit wandered along the
/// undetermined term and did not converge. A prior carries the undetermined term in the
/// stated error: the true error must be within 0.5-1.5 of the stated one (measured 0.89-
/// 0.97 with the 1 % prior the evidence picks).
#[test]
fn poses_in_two_planes_keep_the_undetermined_cross_axis_term_in_the_stated_error() {
    use accel_model::sim::gaussian3;
    use nalgebra::Matrix3;
    use twelve_pos::{quality::NormModel, solver::OrientationFree};
    let truth = ErrorModel::new(
        Vector3::new(0.021, -0.013, 0.034),
        Matrix3::new(
            1.012, 0.003, -0.005, 0.006, 0.991, 0.007, -0.008, 0.004, 1.018,
        ),
    )
    .unwrap();
    let steps: Vec<f64> = (0..12).map(|k| (30.0 * k as f64).to_radians()).collect();
    let dirs: Vec<Vector3<f64>> = steps
        .iter()
        .map(|t| Vector3::new(0.0, t.sin(), t.cos()))
        .chain(
            steps
                .iter()
                .filter(|t| t.sin().abs() > 1e-9)
                .map(|t| Vector3::new(t.sin(), 0.0, t.cos())),
        )
        .collect();
    let sphere: Vec<Vector3<f64>> = random_rotations(500, &mut StdRng::seed_from_u64(7))
        .iter()
        .map(|r| r.inverse() * Vector3::z())
        .collect();
    let se = 4e-3 / 200f64.sqrt();
    for seed in 0..4 {
        let mut rng = StdRng::seed_from_u64(300 + seed);
        let levels: Vec<Level> = dirs
            .iter()
            .map(|f| {
                let a = truth.measure(f) + gaussian3(&mut rng) * se;
                Level::from_mean(None, a, Vector3::repeat(se), 200)
            })
            .collect();
        let cal = twelve_pos::solver::Solver::solve(&OrientationFree::default(), &levels).unwrap();
        let q = cal.quality.as_ref().unwrap();
        let choice = q.model_choice.as_ref().unwrap();
        assert!(
            choice.chosen == NormModel::Full && choice.chosen_prior_sd.is_some(),
            "seed {seed}: chose {:?} (prior {:?})",
            choice.chosen,
            choice.chosen_prior_sd
        );
        let ss: f64 = sphere
            .iter()
            .map(|f| (cal.model.correct(&truth.measure(f)).norm() - 1.0).powi(2))
            .sum();
        let true_mg = (ss / sphere.len() as f64).sqrt() * 1e3;
        let stated = q.predicted_norm_error.rms_mg;
        println!("seed {seed}: true {true_mg:.2} mg, stated {stated:.2} mg");
        assert!(
            (0.5..=1.5).contains(&(true_mg / stated)),
            "seed {seed}: true norm error {true_mg:.2} mg, stated {stated:.2} mg"
        );
    }
}

/// The extra per-pose error of a fit with a wide cross-axis prior (5 %), on 12 poses that
/// scatter 1 mg per axis beyond their 0.1 mg standard error: unbiased in the variance. A
/// wide prior leaves the cross-axis terms to the poses, so its residuals have about
/// `P - 9` degrees of freedom, not `P - 6`; counting `P - 6` (before `effective_dof`)
/// made the variance about `3 / 6` of the truth here, and the stated errors of short
/// sessions too small.
#[test]
fn the_extra_pose_error_counts_the_degrees_of_freedom_a_prior_leaves() {
    use twelve_pos::{
        quality::NormModel,
        solver::{ModelSelection, OrientationFree, Solver},
    };
    let solver = OrientationFree::default()
        .with_model(ModelSelection::Fixed(NormModel::Full))
        .with_cross_axis_prior(0.05)
        .unwrap();
    let sessions = 100;
    let mut sum = 0.0;
    for seed in 0..sessions {
        let q = solver
            .solve(&scattering_poses(12, 500 + seed))
            .unwrap()
            .quality
            .unwrap();
        // The truth: 1 mg per axis, so 1 mg on the norm of any pose. The fitted figure
        // (the stated one is wider with 3 spare degrees of freedom).
        sum += q
            .extra_pose_sd_fitted_mg
            .unwrap_or(q.extra_pose_sd_mg)
            .powi(2);
    }
    // Each estimate has about 3 degrees of freedom (relative sd of tau^2 about
    // sqrt(2 / 3) = 0.8), so the mean of 100 is within 3 * 0.8 / 10 = 0.25 of 1.
    let mean = sum / sessions as f64;
    println!("mean extra variance / truth {mean:.3}");
    assert!(
        (0.75..=1.25).contains(&mean),
        "extra variance / truth {mean:.3} over {sessions} sessions"
    );
}

/// Short sessions whose poses scatter beyond their noise (14 poses, 0.1 mg standard
/// error, 1 mg per axis unseen): the training folds of 5-fold cross-validation keep 11-12
/// poses, 2-6 spare degrees of freedom, and an extra error fitted from so few is often
/// far below the truth. Stated as the root of `sum r^2 / (s^2 + e^2) = dof - 2`, the
/// held-out errors' rms ratio to the stated ones must be within 0.7-1.5 pooled over 20
/// sessions (measured 1.35, single sessions 0.72-2.96; 1.87 with the fitted figure
/// stated, single sessions 0.92-4.20).
#[test]
fn short_sessions_state_the_extra_error_a_new_pose_should_expect() {
    use twelve_pos::{solver::OrientationFree, validate::cross_validate};
    let zs: Vec<f64> = (0..20)
        .map(|seed| {
            let levels = scattering_poses(14, 700 + seed);
            let cv = cross_validate(&OrientationFree::default(), &levels, 5).unwrap();
            cv.z_rms.unwrap()
        })
        .collect();
    let z = rms(&zs);
    println!("rms z {z:.2} ({zs:.2?})");
    assert!((0.7..=1.5).contains(&z), "rms z {z:.2} ({zs:.2?})");
}

/// Poses held in the hand, whose orientation wanders by 0.3 deg rms (1 s time constant)
/// on a 1e-4 g sensor with 1 mg of tremor: the norm does not see the wander, so every
/// pose must be found whole (before: 1-5 of 16, the drift check reading the wander as a
/// slow turn, and the calibration refused), and the stated error must not carry the
/// wander either (held-out z 0.11-0.20 with the per-axis errors propagated onto the
/// norm; measured 0.70-1.19, pooled 0.98, along the levels' own directions; pooled 0.85
/// before the fit's along-direction errors went through the reading's gradient, not the
/// nine parameters', and the band was 0.4-1.5 then).
#[test]
fn poses_held_in_a_wandering_hand_are_found_and_weighed_by_their_norm() {
    use accel_model::sim::gaussian3;
    use nalgebra::Rotation3;
    use twelve_pos::{solver::OrientationFree, validate::cross_validate};
    let truth: ErrorModel = handheld_sensor();
    let mut zs = Vec::new();
    for seed in 0..4 {
        let mut rng = StdRng::seed_from_u64(900 + seed);
        let sim = SensorSim::new(truth.clone())
            .with_noise(Vector3::repeat(1e-4))
            .with_rate(100.0);
        let plan = HandSession::new(random_rotations(16, &mut rng), 5.0, 5.0)
            .with_moves(1.5, 0.2, true)
            .with_tremor(1e-3);
        let rec = sim.hand_session(&plan, &mut rng).unwrap();
        // The wander: each still period's readings turned by a slowly varying small
        // rotation of the specific force (an Ornstein-Uhlenbeck rotation vector).
        let (sigma, rho) = (0.3f64.to_radians(), (-0.01f64).exp());
        let mut samples = rec.samples.clone();
        let (k, b) = (truth.matrix(), truth.bias());
        for &(t0, t1) in &rec.still {
            let mut w = Vector3::zeros();
            for (t, a) in rec.t.iter().zip(samples.iter_mut()) {
                if *t < t0 || *t > t1 {
                    continue;
                }
                w = w * rho + gaussian3(&mut rng) * (sigma * (1.0 - rho * rho).sqrt());
                let f = truth.correct(a);
                *a = b + k * (Rotation3::new(w) * f);
            }
        }
        let log = Log {
            t: rec.t.clone(),
            samples,
        };
        let levels =
            support::detected_in_still(&log, &rec.still, &format!("wandering hand, seed {seed}"));
        let cv = cross_validate(&OrientationFree::default(), &levels, 5).unwrap();
        zs.push(cv.z_rms.unwrap());
    }
    let z = rms(&zs);
    println!("rms z {z:.2} ({zs:.2?})");
    assert!((0.7..=1.5).contains(&z), "rms z {z:.2} ({zs:.2?})");
}

/// The stated error's own 95 % bound (`stated_error_upper_factor_95`) covers the truth in
/// about 95 % of sessions: poses 1 mg per axis off, unseen by their 0.1 mg scatter, so
/// each pose's true norm error is sqrt(0.1^2 + 1^2) mg, against the stated per-pose error
/// times the factor. 12 poses with a 5 % prior (about 3 spare degrees of freedom) and 14
/// with the plain full model (5): out of 100 sessions each, between 1 and 12 may be
/// missed (binomial, p = 0.05: 0 misses has probability 0.006, more than 12 under 0.002).
#[test]
fn the_stated_errors_own_bound_covers_the_truth_in_95_percent_of_sessions() {
    use twelve_pos::{
        quality::NormModel,
        solver::{ModelSelection, OrientationFree, Solver},
    };
    let full = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Full));
    let cases = [
        (full.with_cross_axis_prior(0.05).unwrap(), 12, 900),
        (full, 14, 1100),
    ];
    let truth = (1e-4f64).hypot(1e-3);
    for (solver, poses, seeds) in cases {
        let (mut missed, mut factors) = (0, Vec::new());
        for seed in 0..100 {
            let q = solver
                .solve(&scattering_poses(poses, seeds + seed))
                .unwrap()
                .quality
                .unwrap();
            let k = q.stated_error_upper_factor_95.unwrap();
            let stated = (1e-4f64).hypot(q.extra_pose_sd_mg * 1e-3);
            missed += usize::from(truth > k * stated);
            factors.push(k);
        }
        factors.sort_by(f64::total_cmp);
        println!(
            "{poses} poses: {missed} of 100 missed; factor median {:.2}",
            factors[50]
        );
        assert!(
            (1..=12).contains(&missed),
            "{poses} poses: {missed} of 100 missed"
        );
    }
}

/// A norm cannot see the sign (README, Conventions): a log whose readings are the
/// negative of specific force (iOS Core Motion reads -1 g on an upward axis) calibrates
/// to the same positive scale factors and cross-axis terms with the bias negated, so its
/// corrected output keeps the log's own sign.
#[test]
fn a_negated_log_keeps_its_sign() {
    use twelve_pos::solver::{OrientationFree, Solver};
    let levels = scattering_poses(22, 7);
    let negated: Vec<Level> = levels
        .iter()
        .map(|l| Level::from_mean(None, -l.mean, l.std_error, l.count))
        .collect();
    let cal = OrientationFree::default().solve(&levels).unwrap();
    let neg = OrientationFree::default().solve(&negated).unwrap();
    let (b, bn) = (cal.model.bias(), neg.model.bias());
    assert!((b + bn).norm() < 1e-6, "bias {b:?} vs negated {bn:?}");
    let (k, kn) = (cal.model.matrix(), neg.model.matrix());
    assert!((k - kn).norm() < 1e-6 * k.norm(), "K {k} vs negated {kn}");
    assert!((0..3).all(|i| kn[(i, i)] > 0.0), "{kn}");
    // Corrected, a negated reading is the negated specific force.
    let a = levels[0].mean;
    let (f, fn_) = (cal.model.correct(&a), neg.model.correct(&-a));
    assert!((f + fn_).norm() < 1e-6, "{f:?} vs {fn_:?}");
}
