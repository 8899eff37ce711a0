//! Shared strategies and helpers for the integration tests.
#![allow(dead_code)]

use accel_model::{Decomposition, ErrorModel};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use twelve_pos::{Level, detect::Detector, io::Log};

/// Random sensors: bias up to +-3e4 sensor units, scale 0.5..2e4 per g, misalignment up
/// to +-5 %, covering "volts", "g" and "raw counts with a large offset".
pub fn arb_error_model() -> impl Strategy<Value = ErrorModel> {
    (
        prop::array::uniform3(-3e4..3e4f64),
        prop::array::uniform3(0.5..2e4f64),
        prop::array::uniform6(-0.05..0.05f64),
    )
        .prop_map(|(b, s, m)| {
            let parts = Decomposition {
                scale: Vector3::from(s),
                misalignment: Matrix3::new(0.0, m[0], m[1], m[2], 0.0, m[3], m[4], m[5], 0.0),
            };
            ErrorModel::from_parts(Vector3::from(b), &parts).expect("well conditioned")
        })
}

/// Largest relative error of bias and matrix, each relative to the scale of `K`.
pub fn relative_error(got: &ErrorModel, want: &ErrorModel) -> f64 {
    let scale = want.matrix().norm().max(want.bias().norm());
    let db = (got.bias() - want.bias()).norm();
    let dk = (got.matrix() - want.matrix()).norm();
    db.max(dk) / scale
}

/// The paper-like sensor of the simulator ([`accel_model::sim::paper_like_sensor`],
/// Table 3's errors) with its outputs in g instead of m/s^2.
pub fn paper_like_sensor() -> ErrorModel {
    let m = accel_model::sim::paper_like_sensor();
    let g = accel_model::STANDARD_GRAVITY;
    ErrorModel::new(m.bias() / g, m.matrix() / g).unwrap()
}

/// The levels of `Detector::default()` on a simulated log, checked against the true still
/// periods: one interval per pose, each inside it (none reaching into a move).
pub fn detected_in_still(log: &Log, still: &[(f64, f64)], what: &str) -> Vec<Level> {
    let found = Detector::default().detect(log).unwrap();
    for iv in &found {
        assert!(
            still
                .iter()
                .any(|&(a, b)| iv.t_start >= a - 1e-9 && iv.t_end <= b + 1e-9),
            "{what}: {:?} reaches into a move",
            (iv.t_start, iv.t_end)
        );
    }
    let covered: Vec<f64> = still
        .iter()
        .map(|&(a, b)| {
            found
                .iter()
                .filter(|iv| iv.t_start >= a - 1e-9 && iv.t_end <= b + 1e-9)
                .map(|iv| iv.t_end - iv.t_start)
                .sum::<f64>()
                / (b - a)
        })
        .collect();
    assert_eq!(
        found.len(),
        still.len(),
        "{what}: one interval per pose, covered {covered:.2?}"
    );
    found.into_iter().map(|iv| iv.level).collect()
}
