//! Solver properties: exact recovery without noise, Cramer-Rao efficiency with noise,
//! the paper's method against least squares, bad settings.

use crate::support;
use twelve_pos::SolveError;

use accel_model::{ErrorModel, sim::SensorSim};
use nalgebra::Vector3;
use proptest::prelude::*;
use rand::{SeedableRng, rngs::StdRng};
use support::{arb_error_model, paper_like_sensor, relative_error};
use twelve_pos::{
    Error, Level, PositionTable, levels,
    prefilter::Mean,
    solver::{Ferraris, LeastSquares, Paper, Solver, Weighting},
};

fn noise_free_levels(model: &ErrorModel, table: &PositionTable) -> Vec<Level> {
    table
        .forces()
        .iter()
        .map(|f| Level::from_mean(Some(*f), model.measure(f), Vector3::repeat(1.0), 10))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn every_solver_recovers_a_noise_free_model(model in arb_error_model()) {
        let twelve = noise_free_levels(&model, &PositionTable::paper_twelve());
        let six = noise_free_levels(&model, &PositionTable::classic_six());
        let solvers: [(&dyn Solver, &[Level]); 6] = [
            (&Paper::default(), &twelve),
            (&Paper::new(0.8, 0.2).unwrap(), &twelve),
            (&LeastSquares::default(), &twelve),
            (&LeastSquares::default(), &six),
            (&Ferraris, &six),
            (&Ferraris, &twelve),
        ];
        for (solver, lv) in solvers {
            let cal = solver.solve(lv).unwrap();
            let err = relative_error(&cal.model, &model);
            prop_assert!(err < 1e-9, "{}: relative error {err}", solver.name());
            for r in &cal.residuals {
                prop_assert!(r.norm() < 1e-9 * model.matrix().norm());
            }
        }
    }

    #[test]
    fn least_squares_recovers_from_arbitrary_known_poses(
        model in arb_error_model(),
        dirs in prop::collection::vec(prop::array::uniform3(-1.0..1.0f64), 6..20),
    ) {
        let forces: Vec<Vector3<f64>> = dirs.iter().map(|d| Vector3::from(*d))
            .filter(|d| d.norm() > 0.2).map(|d| d.normalize()).collect();
        let table = match PositionTable::new("random", forces) { Ok(t) => t, Err(_) => return Ok(()) };
        let lv = noise_free_levels(&model, &table);
        match LeastSquares::default().solve(&lv) {
            Ok(cal) => {
                // Accuracy degrades gracefully with the design's condition number.
                let tol = 1e-12 * cal.condition.unwrap().powi(2).max(1e3);
                prop_assert!(relative_error(&cal.model, &model) < tol);
            }
            Err(Error::Solve(SolveError::DegenerateDesign { .. } | SolveError::TooFewPositions { .. })) => {}
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}

/// Noisy paper-like sessions: every least-squares parameter error within 4 standard
/// deviations of its Cramer-Rao bound, and the stated std close to that bound.
///
/// Design: 12 positions x n samples, white noise sigma per axis. Information matrix per
/// axis `n X^T X = n diag(12, 4, 4, 4)`, so CRB: sd(b_i) = sigma / sqrt(12 n),
/// sd(K_ij) = sigma / sqrt(4 n).
#[test]
fn least_squares_is_cramer_rao_efficient() {
    let truth = paper_like_sensor();
    let sigma = 0.004;
    let n = 2000;
    let sim = SensorSim::new(truth.clone()).with_noise(Vector3::repeat(sigma));
    let table = PositionTable::paper_twelve();
    let crb_b = sigma / (12.0 * n as f64).sqrt();
    let crb_k = sigma / (4.0 * n as f64).sqrt();
    let mut rng = StdRng::seed_from_u64(2017);
    // Several sessions so that the check is on the error distribution, not one draw.
    let sessions = 20;
    let mut sq_b = 0.0;
    for _ in 0..sessions {
        let rec = sim.static_session(table.forces(), n, &mut rng).unwrap();
        let lv = levels(&Mean, &rec.samples, Some(&table)).unwrap();
        let cal = LeastSquares::default().solve(&lv).unwrap();
        let db = cal.model.bias() - truth.bias();
        let dk = cal.model.matrix() - truth.matrix();
        for i in 0..3 {
            assert!(
                db[i].abs() < 4.0 * crb_b,
                "bias {i}: {} vs CRB {crb_b}",
                db[i]
            );
            sq_b += db[i] * db[i];
            for j in 0..3 {
                assert!(dk[(i, j)].abs() < 4.0 * crb_k, "K{i}{j}: {}", dk[(i, j)]);
            }
        }
        // Stated uncertainty equals the bound to within the sampling error of sigma-hat.
        let bs = cal.bias_std.unwrap();
        let ks = cal.matrix_std.unwrap();
        for i in 0..3 {
            assert!((bs[i] / crb_b - 1.0).abs() < 0.05, "stated {}", bs[i]);
            assert!((ks[(i, i)] / crb_k - 1.0).abs() < 0.05);
        }
    }
    // The empirical error variance matches the bound (60 draws: chi-square 60 dof, the
    // ratio lies in [0.6, 1.45] with probability > 0.99).
    let ratio = sq_b / (3.0 * sessions as f64) / (crb_b * crb_b);
    assert!(
        (0.6..1.45).contains(&ratio),
        "bias error variance / CRB = {ratio}"
    );
}

/// With equal sample counts the paper's method at alpha = beta = 0.5 is least squares on
/// the twelve positions: the balanced design (sum f = 0, sum f f^T = 4 I) makes the normal
/// equations diagonal, giving b = mean of the twelve levels and
/// K[:, j] = (sum of the two +e_j levels - sum of the two -e_j levels) / 4, which is the
/// average of the two groups' closed forms.
#[test]
fn paper_half_half_equals_least_squares() {
    let sim = SensorSim::new(paper_like_sensor()).with_noise(Vector3::repeat(0.01));
    let table = PositionTable::paper_twelve();
    let rec = sim
        .static_session(table.forces(), 500, &mut StdRng::seed_from_u64(5))
        .unwrap();
    let lv = levels(&Mean, &rec.samples, Some(&table)).unwrap();
    let paper = Paper::default().solve(&lv).unwrap();
    let ls = LeastSquares::default().solve(&lv).unwrap();
    assert!(relative_error(&paper.model, &ls.model) < 1e-12);
    // Unequal blends do not match: they over-weight one group.
    let skew = Paper::new(0.9, 0.1).unwrap().solve(&lv).unwrap();
    assert!(relative_error(&skew.model, &ls.model) > 1e-7);
    assert_eq!(paper.groups.len(), 2);
}

#[test]
fn ferraris_and_paper_state_propagated_uncertainty() {
    // Stated std of the closed forms: level std errors propagated linearly. Check against
    // the scatter over repeated sessions (ratio within sampling error of 200 repeats).
    let sim = SensorSim::new(ErrorModel::identity()).with_noise(Vector3::repeat(0.01));
    let table = PositionTable::classic_six();
    let mut rng = StdRng::seed_from_u64(9);
    let (mut sq, mut stated) = (0.0, 0.0);
    for _ in 0..200 {
        let rec = sim.static_session(table.forces(), 200, &mut rng).unwrap();
        let lv = levels(&Mean, &rec.samples, Some(&table)).unwrap();
        let cal = Ferraris.solve(&lv).unwrap();
        sq += cal.model.bias().x.powi(2);
        stated += cal.bias_std.unwrap().x.powi(2);
    }
    let ratio = sq / stated;
    assert!((0.7..1.35).contains(&ratio), "{ratio}");
}

#[test]
fn bad_settings_and_designs_are_typed_errors() {
    for (a, b) in [(-0.1, 1.1), (0.5, 0.6), (f64::NAN, 0.5), (1.0, -0.0 - 1e-9)] {
        assert!(
            matches!(Paper::new(a, b), Err(Error::InvalidSetting { .. })),
            "{a} {b}"
        );
    }
    let model = ErrorModel::identity();
    // Coplanar references: all horizontal (z = 0).
    let flat = PositionTable::new(
        "flat",
        vec![
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
            Vector3::new(0.7, 0.7, 0.0),
        ],
    )
    .unwrap();
    let lv = noise_free_levels(&model, &flat);
    assert!(matches!(
        LeastSquares::default().solve(&lv),
        Err(Error::Solve(SolveError::DegenerateDesign { condition, .. })) if condition > 1e6
    ));
    // Coplanar off the origin: four unit vectors on the plane z = 0.5 (a cone of tilts
    // 60 deg from vertical), so z is collinear with the bias column.
    let r = 0.75f64.sqrt();
    let plane = PositionTable::new(
        "plane",
        vec![
            Vector3::new(r, 0.0, 0.5),
            Vector3::new(0.0, r, 0.5),
            Vector3::new(-r, 0.0, 0.5),
            Vector3::new(0.0, -r, 0.5),
        ],
    )
    .unwrap();
    assert!(matches!(
        LeastSquares::default().solve(&noise_free_levels(&model, &plane)),
        Err(Error::Solve(SolveError::DegenerateDesign { .. }))
    ));
    // Too few positions, missing directions, missing references.
    let three = &noise_free_levels(&model, &PositionTable::classic_six())[..3];
    assert!(matches!(
        LeastSquares::default().solve(three),
        Err(Error::Solve(SolveError::TooFewPositions {
            needed: 4,
            got: 3,
            ..
        }))
    ));
    assert!(matches!(
        Ferraris.solve(three),
        Err(Error::Solve(SolveError::MissingDirection {
            direction: "-y",
            ..
        }))
    ));
    let six = noise_free_levels(&model, &PositionTable::classic_six());
    // The error says the method needs the twelve-position table, not "position 7 of 7".
    let e = Paper::default().solve(&six).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Solve(SolveError::TooFewPositions {
                needed: 12,
                got: 6,
                ..
            })
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("twelve-position table"), "{e}");
    let mut unknown = six.clone();
    unknown[2].reference = None;
    assert!(matches!(
        LeastSquares::default().solve(&unknown),
        Err(Error::Solve(SolveError::NoReference { position: 3 }))
    ));
    // A zero std error cannot be inverse-variance weighted.
    let mut zero = six;
    zero[0].std_error = Vector3::zeros();
    assert!(
        LeastSquares::default()
            .with_weighting(Weighting::InverseVariance)
            .solve(&zero)
            .is_err()
    );
}

#[test]
fn inverse_variance_weighting_agrees_with_count_weighting_on_white_noise() {
    let sim = SensorSim::new(paper_like_sensor()).with_noise(Vector3::repeat(0.01));
    let table = PositionTable::paper_twelve();
    let rec = sim
        .static_session(table.forces(), 1000, &mut StdRng::seed_from_u64(77))
        .unwrap();
    let lv = levels(&Mean, &rec.samples, Some(&table)).unwrap();
    let a = LeastSquares::default().solve(&lv).unwrap();
    let b = LeastSquares::default()
        .with_weighting(Weighting::InverseVariance)
        .solve(&lv)
        .unwrap();
    // Both unbiased with nearly equal weights: differences far below one standard error.
    let sd = a.bias_std.unwrap();
    let d = a.model.bias() - b.model.bias();
    for i in 0..3 {
        assert!(d[i].abs() < 0.5 * sd[i]);
    }
    let ks = a.matrix_std.unwrap();
    let dk = b.model.matrix() - a.model.matrix();
    for (d, sd) in dk.iter().zip(ks.iter()) {
        assert!(d.abs() < 0.5 * sd, "K difference {d} vs std {sd}");
    }
}
