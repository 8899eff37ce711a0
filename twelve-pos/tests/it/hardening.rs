//! One test per crash and per silent-garbage case found by the hardening review: each
//! failed before its fix (panic, 24 GB allocation, absurd chi-square, accepted garbage).

use accel_model::{ErrorModel, sim::SensorSim};
use nalgebra::{Matrix3, Vector3};
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::SolveError;
use twelve_pos::{
    Error, FileError, PositionTable,
    detect::Detector,
    io::{self, Log},
    levels,
    prefilter::Mean,
    solver::{LeastSquares, Solver},
};

/// Line and column of a CSV error.
fn at(e: &Error) -> (u64, usize) {
    match e {
        Error::File(FileError::Csv { line, column, .. }) => (*line, *column),
        other => panic!("expected a CSV error, got {other:?}"),
    }
}

#[test]
fn a_huge_position_number_costs_one_row_not_a_table_of_that_size() {
    // Before: `vec![Vec::new(); positions]` sized by the largest number in the file
    // (capacity overflow panic at u64::MAX, a 24 GB abort at 1e9).
    let text = "position,ax,ay,az\n18446744073709551615,0,0,1\n1000000000,0,0,1\n1,0,0,1\n";
    let by_number = io::parse_static_by_number(text.as_bytes(), "big.csv").unwrap();
    let numbers: Vec<usize> = by_number.iter().map(|(p, _)| *p).collect();
    assert_eq!(numbers, vec![1, 1_000_000_000, usize::MAX]);
    let e = io::parse_static_csv(text.as_bytes(), "big.csv", 12).unwrap_err();
    assert_eq!(at(&e), (2, 1), "{e}");
    assert!(
        e.to_string().contains("outside the table in use (1..=12)"),
        "{e}"
    );
}

#[test]
fn position_tables_off_one_g_are_rejected_naming_line_and_unit() {
    // Before: a table in m/s^2 gave a K off by 9.81 with a normal chi-square.
    let head = "position,fx,fy,fz\n";
    let cases = [
        ("1,0,0,9.80665\n2,0,0,-9.80665\n", 2, Some("m/s^2")),
        ("1,0,0,1\n2,0,0,-1000\n", 3, Some("mg")),
        ("1,0,0,1\n2,0,0,-1\n3,2,0,0\n", 4, None),
        ("1,0,0,1\n2,0,0,0\n", 3, None),
    ];
    for (rows, line, unit) in cases {
        let e = io::parse_positions_csv(format!("{head}{rows}").as_bytes(), "t.csv").unwrap_err();
        let Error::File(FileError::Csv {
            line: l, message, ..
        }) = &e
        else {
            panic!("{e:?}")
        };
        assert_eq!(*l, line, "{e}");
        if let Some(u) = unit {
            assert!(message.contains(u), "{e}");
        }
    }
    // Rounded components (norm 0.99985) are a unit vector as far as the table is concerned.
    let ok = io::parse_positions_csv(
        format!("{head}1,0.707,0,0.707\n2,0,0,1\n").as_bytes(),
        "t.csv",
    );
    assert!(ok.is_ok());
}

#[test]
fn values_beyond_any_sensor_are_rejected_at_the_reader() {
    // Before: 1e308 overflowed the solver's sums into "matrix K is singular (condition
    // number inf)" with no location.
    let e = io::parse_static_csv(
        "position,ax,ay,az\n1,0,0,1\n1,0,1e308,1\n".as_bytes(),
        "s.csv",
        1,
    )
    .unwrap_err();
    assert_eq!(at(&e), (3, 3), "{e}");
    assert!(e.to_string().contains("outside any sensor's range"), "{e}");
    let e =
        io::parse_log_csv("t,ax,ay,az\n0,0,0,1\n0.01,-2e11,0,1\n".as_bytes(), "l.csv").unwrap_err();
    assert_eq!(at(&e), (3, 2), "{e}");
    // Large times (epoch microseconds) are not readings and stay accepted.
    let log = io::parse_log(
        "t,ax,ay,az\n1700000000000000,0,0,1\n1700000000010000,0,0,1\n".as_bytes(),
        "us.csv",
        &io::LogFormat::default().with_time_unit(io::TimeUnit::Microseconds),
    );
    assert!(log.is_ok(), "{log:?}");
}

#[test]
fn a_directory_is_named_as_such() {
    // Before: "DIR:0:0: unreadable row: Is a directory".
    let dir = std::env::temp_dir();
    for e in [
        io::read_static_csv(&dir, 12).unwrap_err(),
        io::read_positions_csv(&dir).unwrap_err(),
        io::read_log_csv(&dir).unwrap_err(),
        io::read_calibration_json(&dir).unwrap_err(),
    ] {
        let Error::File(FileError::Io { source, .. }) = &e else {
            panic!("{e:?}")
        };
        assert_eq!(source.kind(), std::io::ErrorKind::IsADirectory);
        assert!(e.to_string().contains("is a directory"), "{e}");
        assert!(!e.to_string().contains(":0:0"), "{e}");
    }
    let missing = io::read_log_csv("/nonexistent/log.csv").unwrap_err();
    let Error::File(FileError::Io { source, .. }) = &missing else {
        panic!()
    };
    assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
}

#[test]
fn a_byte_order_mark_is_read_by_every_reader() {
    let bom = "\u{feff}";
    let s = io::parse_static_csv(
        format!("{bom}position,ax,ay,az\n1,0,0,1\n").as_bytes(),
        "b",
        1,
    );
    assert!(s.is_ok(), "{s:?}");
    let t = io::parse_positions_csv(format!("{bom}position,fx,fy,fz\n1,0,0,1\n").as_bytes(), "b");
    assert!(t.is_ok(), "{t:?}");
    let l = io::parse_log_csv(
        format!("{bom}t,ax,ay,az\n0,0,0,1\n0.01,0,0,1\n").as_bytes(),
        "b",
    );
    assert!(l.is_ok(), "{l:?}");
}

fn quantised_truth() -> ErrorModel {
    ErrorModel::new(
        Vector3::new(0.12, -0.31, 0.07),
        Matrix3::new(9.85, 0.02, -0.01, 0.015, 9.77, 0.03, -0.02, 0.01, 9.71),
    )
    .unwrap()
}

#[test]
fn identical_samples_do_not_become_a_zero_standard_error() {
    // A quantised sensor whose noise is far below one step (sensor units m/s^2, step
    // 0.05, noise 0.004): most positions read one value throughout, a few flicker
    // between two. Before: standard errors of ~1e-17 and a reduced chi-square of 1e26.
    // Now the undithered positions are known to q / sqrt(12), the step q seen where the
    // reading flickers, and the stated standard deviations cover the errors.
    let q = 0.05;
    let truth = quantised_truth();
    let table = PositionTable::paper_twelve();
    let sim = SensorSim::new(truth.clone())
        .with_quantization(q)
        .with_noise(Vector3::repeat(0.004));
    let mut rng = StdRng::seed_from_u64(5);
    let rec = sim.static_session(table.forces(), 500, &mut rng).unwrap();
    let constant = rec
        .samples
        .iter()
        .filter(|s| s.iter().all(|a| a.x == s[0].x))
        .count();
    assert!(constant >= 4, "{constant} positions constant in x");
    let lv = levels(&Mean, &rec.samples, Some(&table)).unwrap();
    // The floor under the session's noise (0.08 q: a mean's rounding error 0.21 q rms,
    // against q / sqrt(12) = 0.29 q without any noise): far from zero.
    for l in &lv {
        for k in 0..3 {
            assert!(l.std_error[k] >= 0.5 * q / 12f64.sqrt(), "{l:?}");
        }
    }
    let cal = LeastSquares::default().solve(&lv).unwrap();
    let chi2 = cal
        .chi2_reduced
        .expect("twelve positions, eight dof per axis");
    // Reduced chi-square with 8 dof: above 4 has p < 1e-4 (rounding errors are bounded,
    // lighter-tailed than Gaussian).
    assert!(chi2.iter().all(|&c| c < 4.0), "{chi2}");
    let bias_std = cal.bias_std.unwrap();
    for k in 0..3 {
        let err = (cal.model.bias()[k] - truth.bias()[k]).abs();
        assert!(
            err < 4.0 * bias_std[k],
            "axis {k}: error {err} vs std {}",
            bias_std[k]
        );
    }
}

/// A sensor whose noise (1/4 of a step) half dithers its quantiser, as a 3.9 mg-per-count
/// accelerometer with 1 mg of noise: most positions flicker between two values, and a
/// mean's rounding error is 0.06 of a step rms, not the 0.29 of an undithered reading.
/// The floored standard errors must match the errors the means make: measured 1.03
/// (before: 0.30, the flickering positions floored at q / sqrt(12) and the three-valued
/// ones not at all; simulated 20-pose logs of such a sensor gave held-out z 0.35-0.47).
#[test]
fn flickering_positions_are_floored_at_the_rounding_error_under_their_noise() {
    use rand_distr::{Distribution, StandardNormal};
    let (q, sigma) = (1.0, 0.26);
    let mut rng = StdRng::seed_from_u64(9);
    let mut uniform = || -> f64 { rand::RngExt::random::<f64>(&mut rng) };
    let truths: Vec<f64> = (0..200).map(|_| 5.0 + uniform()).collect();
    let mut rng = StdRng::seed_from_u64(10);
    let series: Vec<Vec<Vector3<f64>>> = truths
        .iter()
        .map(|&x| {
            (0..250)
                .map(|_| {
                    let n: f64 = StandardNormal.sample(&mut rng);
                    Vector3::new(((x + sigma * n) / q).round() * q, 0.0, 1.0)
                })
                .collect()
        })
        .collect();
    let lv = levels(&Mean, &series, None).unwrap();
    let (mut err2, mut stated2, mut floored) = (0.0, 0.0, 0);
    for (l, &x) in lv.iter().zip(&truths) {
        err2 += (l.mean.x - x).powi(2);
        stated2 += l.std_error.x.powi(2);
        if l.std_error.x > 0.02 {
            floored += 1;
        }
    }
    let ratio = (err2 / stated2).sqrt();
    println!("{floored} floored; rms error over rms stated {ratio:.2}");
    assert!(floored > 50, "only {floored} positions floored");
    assert!((0.7..=1.4).contains(&ratio), "error / stated {ratio:.2}");
}

#[test]
fn a_session_without_any_scatter_gets_a_finite_chi_square() {
    // No position flickers: the step is not observable. The floor falls back on the
    // values' last decimal digit (0.01 here, where the true step is 0.05), so the
    // chi-square comes out finite and says the misfit is larger than that floor
    // ((q/d)^2 = 25 on one axis) instead of 1e26.
    let table = PositionTable::paper_twelve();
    let sim = SensorSim::new(quantised_truth()).with_quantization(0.05);
    let rec = sim
        .static_session(table.forces(), 500, &mut StdRng::seed_from_u64(5))
        .unwrap();
    assert!(rec.samples.iter().all(|s| s.iter().all(|a| *a == s[0])));
    let lv = levels(&Mean, &rec.samples, Some(&table)).unwrap();
    assert!(
        lv.iter()
            .all(|l| (l.std_error.x - 0.01 / 12f64.sqrt()).abs() < 1e-12)
    );
    let chi2 = LeastSquares::default()
        .solve(&lv)
        .unwrap()
        .chi2_reduced
        .unwrap();
    assert!(chi2.iter().all(|&c| c.is_finite() && c < 100.0), "{chi2}");
    // Integer counts identical in every position: the last digit is 1 count.
    let counts: Vec<Vec<Vector3<f64>>> = table
        .forces()
        .iter()
        .map(|f| vec![(f * 16384.0).map(f64::round); 50])
        .collect();
    let lv = levels(&Mean, &counts, Some(&table)).unwrap();
    assert!((lv[0].std_error.x - 1.0 / 12f64.sqrt()).abs() < 1e-12);
}

/// A log that is motion throughout: a slow steady turn, 100 Hz, 20 s.
fn turning_log() -> Log {
    let t: Vec<f64> = (0..2000).map(|k| k as f64 * 0.01).collect();
    let samples = t
        .iter()
        .map(|&t| {
            let a = 0.3 * t;
            Vector3::new(a.sin(), 0.0, a.cos()) + Vector3::new(1e-3 * (t * 37.0).sin(), 0.0, 0.0)
        })
        .collect();
    Log { t, samples }
}

#[test]
fn a_tiny_initial_still_period_is_refused_not_trusted() {
    // Before: below about 0.05 s the drift statistic was NaN, compared false, and a log
    // that is motion throughout was accepted.
    let log = turning_log();
    for s in [1e-3, 0.02, 0.05] {
        let det = Detector::default().with_initial_still(s).unwrap();
        let e = det.detect(&log).unwrap_err();
        assert!(
            e.to_string().contains("fewer than one detection window"),
            "{s}: {e}"
        );
    }
    // And with a long enough period, the turning log is still refused ...
    let det = Detector::default().with_initial_still(2.0).unwrap();
    let e = det.detect(&log).unwrap_err();
    assert!(e.to_string().contains("not still"), "{e}");
    // ... and by the whole-log rule (the default), which finds no still period in it.
    let e = Detector::default().detect(&log).unwrap_err();
    assert!(e.to_string().contains("no still period"), "{e}");
}

#[test]
fn a_window_longer_than_the_log_says_so() {
    // Before: `--window 1e9` said the log "is shorter than its initial still period".
    let log = turning_log();
    for w in [1e9, 1e300] {
        let e = Detector::default()
            .with_window(w)
            .unwrap()
            .detect(&log)
            .unwrap_err();
        assert!(e.to_string().contains("is longer than the log"), "{e}");
    }
}

/// Issue 19: more sample series than table positions has its own error (it was reported
/// as position 7 of 6 "has no samples"); fewer still names the first missing position.
#[test]
fn more_series_than_positions_is_its_own_error() {
    let table = PositionTable::classic_six();
    let series = |n: usize| vec![vec![Vector3::new(0.0, 0.0, 1.0); 3]; n];
    assert!(matches!(
        levels(&Mean, &series(7), Some(&table)),
        Err(Error::Solve(SolveError::ExtraPositions {
            given: 7,
            expected: 6
        }))
    ));
    assert!(matches!(
        levels(&Mean, &series(4), Some(&table)),
        Err(Error::Solve(SolveError::MissingPosition {
            position: 5,
            expected: 6
        }))
    ));
}

/// A log whose sensor never moved (left on the bench: one still stretch, white noise) is
/// said to be that, not "too few poses" with advice to hold the sensor still; a log with
/// poses is not.
#[test]
fn a_sensor_that_never_moved_is_named() {
    use rand_distr::{Distribution, Normal};
    let mut rng = StdRng::seed_from_u64(5);
    let noise = Normal::new(0.0, 0.002).unwrap();
    let t: Vec<f64> = (0..6000).map(|k| k as f64 * 0.01).collect();
    let samples = t
        .iter()
        .map(|_| Vector3::new(0.01, -0.02, 1.0) + Vector3::from_fn(|_, _| noise.sample(&mut rng)))
        .collect();
    let log = Log { t, samples };
    let e = twelve_pos::session::LogCalibration::default()
        .run(&log)
        .unwrap_err()
        .to_string();
    assert!(e.contains("never moved") && e.contains("60.0 s"), "{e}");
    assert!(!e.contains("hold the sensor still for at least"), "{e}");
}

/// An axis that reads one value throughout (stuck, unconnected, the wrong column) is named,
/// not reported as every pose clipped and then too few poses.
#[test]
fn a_stuck_axis_is_named() {
    let t: Vec<f64> = (0..3000).map(|k| k as f64 * 0.01).collect();
    let samples = t
        .iter()
        .map(|&s| Vector3::new((0.3 * s).sin(), 0.0, (0.3 * s).cos()))
        .collect();
    let log = Log { t, samples };
    let e = twelve_pos::session::LogCalibration::default()
        .run(&log)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("axis y reads 0 in every one of the 3000 samples"),
        "{e}"
    );
}
