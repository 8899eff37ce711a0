//! The online detector against the batch one: the same poses and levels, bit for bit.

use accel_model::ErrorModel;
use accel_model::sim::{
    SensorSim, consumer_counts_sensor, consumer_hand_session, random_rotations,
};
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{detect::Detector, io::Log, live::OnlineDetector};

/// `poses` random poses of an ideal sensor (2 mg noise, 100 Hz): 3 s still first, holds of
/// `hold_s`, 1.5 s moves shaken at 0.3 g.
fn random_session(poses: usize, hold_s: f64, rng: &mut StdRng) -> Log {
    let sim = SensorSim::new(ErrorModel::identity())
        .with_noise(Vector3::repeat(0.002))
        .with_rate(100.0);
    let rec = sim
        .continuous_log(&random_rotations(poses, rng), 3.0, hold_s, 1.5, 0.3, rng)
        .unwrap();
    Log {
        t: rec.t,
        samples: rec.samples,
    }
}

fn online(
    detector: Detector,
    log: &Log,
    dt: f64,
) -> Result<Vec<twelve_pos::live::Pose>, twelve_pos::Error> {
    let mut d = OnlineDetector::new(detector, dt)?;
    let mut out = Vec::new();
    for (t, a) in log.t.iter().zip(&log.samples) {
        out.extend(d.push(*t, *a)?);
    }
    out.extend(d.finish()?);
    Ok(out)
}

#[test]
fn streamed_poses_equal_the_batch_ones() {
    let mut compared = 0;
    for seed in 0..40u64 {
        let mut rng = StdRng::seed_from_u64(seed);
        let log = if seed % 2 == 0 {
            let sim = consumer_counts_sensor();
            let rec = sim
                .hand_session(&consumer_hand_session(&mut rng), &mut rng)
                .unwrap();
            Log {
                t: rec.t,
                samples: rec.samples,
            }
        } else {
            random_session(12, 2.0, &mut rng)
        };
        // The stream learns its noise from the first 2 s; so does the batch rule compared.
        let start = Detector::default().with_initial_still(2.0).unwrap();
        for det in [
            start,
            start
                .with_window(0.5)
                .unwrap()
                .with_min_duration(1.0)
                .unwrap(),
        ] {
            let batch = det.detect(&log);
            let streamed = online(det, &log, 0.01);
            match (batch, streamed) {
                (Ok(b), Ok(s)) => {
                    assert_eq!(b, s, "seed {seed}");
                    compared += b.len();
                }
                (Err(_), Err(_)) => {}
                (b, s) => panic!("seed {seed}: batch {b:?} vs streamed {s:?}"),
            }
        }
    }
    assert!(compared > 400, "{compared} poses compared");
}

#[test]
fn a_stream_in_motion_is_refused_like_the_log() {
    let t: Vec<f64> = (0..2000).map(|k| k as f64 * 0.01).collect();
    let samples: Vec<Vector3<f64>> = t
        .iter()
        .map(|&t| Vector3::new((0.3 * t).sin(), 0.0, (0.3 * t).cos()))
        .collect();
    let log = Log { t, samples };
    assert!(Detector::default().detect(&log).is_err());
    let e = online(Detector::default(), &log, 0.01).unwrap_err();
    assert!(e.to_string().contains("not still"), "{e}");
    // A gap in the stream is bridged and counted; a step under half the period now and
    // then is a clock's jitter, but a stream where over a quarter of the steps are is
    // not a sampling clock (as in the batch detector).
    let mut d = OnlineDetector::new(Detector::default(), 0.01).unwrap();
    d.push(0.0, Vector3::z()).unwrap();
    d.push(0.5, Vector3::z()).unwrap();
    assert_eq!(d.gaps(), 1);
    // Still with white-looking noise, so that the start is still.
    let a = |k: usize| Vector3::new(0.0, 0.0, 1.0 + 1e-3 * ((k * 7919) % 13) as f64 / 13.0);
    let mut t = 0.5;
    for k in 0..300 {
        t += if k % 10 == 0 { 0.004 } else { 0.01 };
        d.push(t, a(k)).unwrap();
    }
    let e = (0..300)
        .find_map(|k| {
            t += if k % 2 == 0 { 0.002 } else { 0.012 };
            d.push(t, a(k)).err()
        })
        .expect("half the steps short");
    assert!(e.to_string().contains("irregular sampling"), "{e}");
}

#[test]
fn impossible_windows_end_the_stream_with_an_error_not_a_panic() {
    for w in [1e9, 1e300] {
        let det = Detector::default().with_window(w).unwrap();
        let mut d = match OnlineDetector::new(det, 0.01) {
            Ok(d) => d,
            Err(e) => {
                assert!(e.to_string().contains("window"), "{e}");
                continue;
            }
        };
        for k in 0..500 {
            d.push(k as f64 * 0.01, Vector3::z()).unwrap();
        }
        let e = d.finish().unwrap_err();
        assert!(e.to_string().contains("window"), "{e}");
    }
}

/// Lost lines: up to `MAX_FILLED` missing samples are filled (counted), and the stream
/// gives the poses of the complete one; one more is a gap, which no pose runs across:
/// the pose comes in two pieces, which `continues` joins.
#[test]
fn a_few_lost_samples_are_filled_more_are_a_gap() {
    let full = random_session(6, 2.0, &mut StdRng::seed_from_u64(7));
    let det = Detector::default().with_initial_still(2.0).unwrap();
    let complete = online(det, &full, 0.01).unwrap();
    let without = |from: usize, count: usize| Log {
        t: [&full.t[..from], &full.t[from + count..]].concat(),
        samples: [&full.samples[..from], &full.samples[from + count..]].concat(),
    };
    // Lost in the middle of the third pose and in a move.
    let mid = (complete[2].start + complete[2].end) / 2;
    let moving = complete[3].start - 40;
    let mut lossy = without(mid, twelve_pos::live::MAX_FILLED);
    lossy = Log {
        t: [&lossy.t[..moving], &lossy.t[moving + 2..]].concat(),
        samples: [&lossy.samples[..moving], &lossy.samples[moving + 2..]].concat(),
    };
    let mut d = OnlineDetector::new(det, 0.01).unwrap();
    let mut poses = Vec::new();
    for (t, a) in lossy.t.iter().zip(&lossy.samples) {
        poses.extend(d.push(*t, *a).unwrap());
    }
    assert_eq!(d.filled(), twelve_pos::live::MAX_FILLED + 2);
    poses.extend(d.finish().unwrap());
    assert_eq!(poses.len(), complete.len());
    for (p, c) in poses.iter().zip(&complete) {
        assert!((p.t_start - c.t_start).abs() < 0.05 && (p.t_end - c.t_end).abs() < 0.05);
    }
    // One sample more is a gap: the third pose in two pieces, one on each side.
    let holed = without(mid, twelve_pos::live::MAX_FILLED + 1);
    let pieces = online(det, &holed, 0.01).unwrap();
    assert_eq!(pieces.len(), complete.len() + 1, "{pieces:?}");
    assert!(pieces[2].end <= mid && pieces[3].start >= mid, "{pieces:?}");
    assert!(twelve_pos::detect::continues(&pieces[2], &pieces[3]));
    // The batch detector merges them, as it does a pose cut by a twitch.
    assert_eq!(
        Detector::default().detect(&holed).unwrap().len(),
        complete.len()
    );
}

/// The guided session, driven as a GUI would: its poses are the batch detector's (with
/// the rate given, and learnt from the first samples), each reported by exactly one event
/// in order, the target event only once the pose count and the predicted error allow it,
/// and a finished session refuses more samples.
#[test]
fn the_guided_session_reports_every_pose_once_and_the_target_when_reached() {
    use twelve_pos::live::{Event, LiveSession};
    let mut reached_somewhere = 0;
    for seed in 0..6u64 {
        let mut rng = StdRng::seed_from_u64(100 + seed);
        let log = random_session(16, 2.0, &mut rng);
        let batch = Detector::default()
            .with_initial_still(2.0)
            .unwrap()
            .detect(&log)
            .unwrap();
        for rate in [Some(100.0), None] {
            let target = 1.0;
            let mut s = LiveSession::new(Detector::default(), rate)
                .unwrap()
                .with_target(target, 12)
                .unwrap();
            let mut events = Vec::new();
            for (t, a) in log.t.iter().zip(&log.samples) {
                events.extend(s.push(*t, *a).unwrap());
            }
            events.extend(s.finish().unwrap());
            assert_eq!(s.poses(), &batch[..], "seed {seed}, rate {rate:?}");
            let numbers: Vec<usize> = events
                .iter()
                .filter_map(|e| match e {
                    Event::Pose(p) => Some(p.number),
                    _ => None,
                })
                .collect();
            assert_eq!(numbers, (1..=batch.len()).collect::<Vec<_>>());
            let mut last_pose = None;
            for e in &events {
                match e {
                    Event::Pose(p) => last_pose = Some(p.clone()),
                    Event::TargetReached {
                        predicted_mg,
                        poses,
                    } => {
                        let p = last_pose.as_ref().unwrap();
                        assert!(*poses >= 12 && *predicted_mg <= target, "{e:?}");
                        assert_eq!((p.number, p.predicted_mg), (*poses, Some(*predicted_mg)));
                        reached_somewhere += 1;
                    }
                    _ => {}
                }
            }
            // No target event for a pose that did not qualify.
            for e in &events {
                if let Event::Pose(p) = e {
                    let qualifies = p.number >= 12 && p.predicted_mg.is_some_and(|m| m <= target);
                    let followed = events.iter().any(
                        |f| matches!(f, Event::TargetReached { poses, .. } if *poses == p.number),
                    );
                    assert_eq!(
                        qualifies, followed,
                        "pose {}: {:?}",
                        p.number, p.predicted_mg
                    );
                }
            }
            assert!(
                s.push(1e9, Vector3::z()).is_err(),
                "a finished session takes no more"
            );
        }
    }
    assert!(reached_somewhere > 0, "the target was never reached");
}

/// A pose cut in two by a twitch (0.3 s of a 50 mg shake in the middle of a 6 s hold) is
/// one pose in the live session: reported as captured, then as continued (the same
/// number), its level the two pieces' pooled level; the batch initial-still rule finds the
/// two pieces, and `merge_continued` of them is what the session holds. A different pose
/// less than 3 s later is not joined (every other pose stays its own).
#[test]
fn a_pose_cut_by_a_twitch_is_one_pose_in_the_live_session() {
    use rand_distr::{Distribution, Normal};
    use twelve_pos::{
        detect::merge_continued,
        live::{Event, LiveSession},
    };
    let mut rng = StdRng::seed_from_u64(5);
    let mut log = random_session(6, 6.0, &mut rng);
    // The third pose's hold, found by the batch rule itself: shake its middle.
    let start = Detector::default().with_initial_still(2.0).unwrap();
    let whole = start.detect(&log).unwrap();
    assert_eq!(whole.len(), 6);
    let mid = (whole[2].start + whole[2].end) / 2;
    let shake = Normal::new(0.0, 0.05).unwrap();
    for a in &mut log.samples[mid - 15..mid + 15] {
        *a += Vector3::from_fn(|_, _| shake.sample(&mut rng));
    }
    let pieces = start.detect(&log).unwrap();
    assert_eq!(pieces.len(), 7, "the twitch cuts the pose in two");
    let mut session = LiveSession::new(Detector::default(), Some(100.0)).unwrap();
    let mut events = Vec::new();
    for (t, a) in log.t.iter().zip(&log.samples) {
        events.extend(session.push(*t, *a).unwrap());
    }
    events.extend(session.finish().unwrap());
    let merged: Vec<usize> = events
        .iter()
        .filter_map(|e| match e {
            Event::Merged(p) => Some(p.number),
            _ => None,
        })
        .collect();
    assert_eq!(merged, vec![3]);
    assert_eq!(session.poses().len(), 6);
    assert_eq!(session.poses(), merge_continued(&pieces).as_slice());
    let pooled = pieces[2].level.pooled(&pieces[3].level);
    assert_eq!(session.poses()[2].level, pooled);
    // The pooled level is the mean of every sample of both pieces.
    let both: Vec<_> = log.samples[pieces[2].start..pieces[2].end]
        .iter()
        .chain(&log.samples[pieces[3].start..pieces[3].end])
        .collect();
    let mean = both.iter().copied().sum::<Vector3<f64>>() / both.len() as f64;
    assert!((pooled.mean - mean).norm() < 1e-12);
}
