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

mod support;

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

/// Each pose's level off by 1 mg per axis that its within-pose scatter (0.1 mg standard
/// error) does not show (settling, temperature, the hand): the stated error must hold on
/// held-out poses anyway (issue 17: the AHRS sessions' prediction was 2-4x too
/// confident). Without the extra per-pose term the rms of held-out error / stated error
/// was 2.09 here (scaling the covariance by chi2 / dof does not reach a new pose's own
/// extra error).
#[test]
fn the_stated_error_holds_when_poses_scatter_beyond_their_noise() {
    use accel_model::sim::gaussian3;
    use twelve_pos::{solver::OrientationFree, validate::cross_validate};
    let truth = handheld_sensor();
    let (mut zs, mut extra) = (Vec::new(), Vec::new());
    for seed in 0..10 {
        let mut rng = StdRng::seed_from_u64(100 + seed);
        let levels: Vec<Level> = random_rotations(22, &mut rng)
            .iter()
            .map(|r| {
                let a = truth.measure(&(r.inverse() * Vector3::z())) + gaussian3(&mut rng) * 1e-3;
                Level::from_mean(None, a, Vector3::repeat(1e-4), 400)
            })
            .collect();
        let cv = cross_validate(&OrientationFree::default(), &levels, 5).unwrap();
        zs.push(cv.z_rms.unwrap());
        let cal = twelve_pos::solver::Solver::solve(&OrientationFree::default(), &levels).unwrap();
        extra.push(cal.quality.unwrap().extra_pose_sd_mg);
    }
    let z = (zs.iter().map(|z| z * z).sum::<f64>() / zs.len() as f64).sqrt();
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
