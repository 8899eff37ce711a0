//! Golden test on a real recording: imucal's annotated six-position session (MIT, see
//! tests/data/imucal/LICENSE) must give imucal's own Ferraris result.

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};
use twelve_pos::{
    Level, levels,
    prefilter::{Mean, Prefilter},
    solver::{Ferraris, LeastSquares, Paper, Solver},
};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/imucal");

/// The six static parts as levels, in the classic-six order +x, -x, +y, -y, +z, -z.
fn imucal_levels(prefilter: &dyn Prefilter) -> Vec<Level> {
    let mut rdr = csv::Reader::from_path(format!("{DIR}/annotated_session.csv")).unwrap();
    let mut parts: HashMap<String, Vec<Vector3<f64>>> = HashMap::new();
    for rec in rdr.records() {
        let rec = rec.unwrap();
        let v = |i: usize| rec[i].parse::<f64>().unwrap();
        parts
            .entry(rec[0].to_string())
            .or_default()
            .push(Vector3::new(v(2), v(3), v(4)));
    }
    let names = ["x_p", "x_a", "y_p", "y_a", "z_p", "z_a"];
    let samples: Vec<Vec<Vector3<f64>>> = names.iter().map(|n| parts[*n].clone()).collect();
    levels(
        prefilter,
        &samples,
        Some(&twelve_pos::PositionTable::classic_six()),
    )
    .unwrap()
}

fn reference() -> (Vector3<f64>, Matrix3<f64>) {
    let text =
        std::fs::read_to_string(format!("{DIR}/ferraris_reference_calibration.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let m = |key: &str| Matrix3::from_fn(|i, j| json[key][i][j].as_f64().unwrap());
    let b = Vector3::from_fn(|i, _| json["b_a"][i].as_f64().unwrap());
    // imucal: a = R_a^-1 K_a^-1 (u - b_a) in m/s^2 with g = 9.81, so K = K_a R_a * 9.81.
    (b, m("K_a") * m("R_a") * 9.81)
}

#[test]
fn ferraris_reproduces_imucal() {
    let (b_ref, k_ref) = reference();
    let cal = Ferraris.solve(&imucal_levels(&Mean)).unwrap();
    for i in 0..3 {
        let rel = (cal.model.bias()[i] - b_ref[i]).abs() / b_ref[i].abs();
        assert!(
            rel < 1e-6,
            "bias {i}: {} vs {}",
            cal.model.bias()[i],
            b_ref[i]
        );
    }
    let rel = (cal.model.matrix() - k_ref).abs().max() / k_ref.abs().max();
    assert!(rel < 1e-6, "matrix: {} vs {}", cal.model.matrix(), k_ref);
}

/// Least squares and the paper-style bias on the same data differ from Ferraris, because
/// the session is hand-placed: in each pose the "horizontal" axes see tens of counts of
/// gravity (placement error), and the six levels no longer fit `b + K f` exactly with the
/// nominal references. Ferraris takes axis i's bias from the two poses along i only; the
/// mean-of-six bias (the paper's group closed form, and least squares on the balanced
/// six-position design with equal weights, which is the same estimator) also averages
/// the four poses where axis i is horizontal, so their placement error enters the bias.
/// The differences are reported in the README, not asserted away.
#[test]
fn least_squares_and_paper_bias_on_hand_placed_data() {
    let lv = imucal_levels(&Mean);
    let fer = Ferraris.solve(&lv).unwrap();
    let mean6 = lv.iter().map(|l| l.mean).sum::<Vector3<f64>>() / 6.0;

    // Equal weights: least squares is exactly the closed form with the mean-of-six bias.
    let equal: Vec<Level> = lv
        .iter()
        .map(|l| {
            let mut l = l.clone();
            l.count = 1000;
            l
        })
        .collect();
    let ls_equal = LeastSquares::default().solve(&equal).unwrap();
    assert!((ls_equal.model.matrix() - fer.model.matrix()).abs().max() < 1e-9);
    assert!((ls_equal.model.bias() - mean6).abs().max() < 1e-9);
    // The paper's group formula applied to the six poses as one group: the same bias.
    let one_group = Paper::new(1.0, 0.0)
        .unwrap()
        .with_groups(vec![0, 1, 2, 3, 4, 5], vec![0, 1, 2, 3, 4, 5])
        .solve(&lv)
        .unwrap();
    assert!((one_group.model.bias() - mean6).abs().max() < 1e-9);

    // Count-weighted least squares (OLS over all 5596 samples) with its stated std.
    let ls = LeastSquares::default().solve(&lv).unwrap();
    let se = ls.bias_std.unwrap();
    println!("ferraris bias      {:?}", fer.model.bias().as_slice());
    println!("mean-of-six bias   {:?}", mean6.as_slice());
    println!(
        "least squares bias {:?} +- {:?}",
        ls.model.bias().as_slice(),
        se.as_slice()
    );
    println!("least squares K    {}", ls.model.matrix());
    println!(
        "chi2_reduced       {:?}",
        ls.chi2_reduced.map(|c| c.as_slice().to_vec())
    );
    // Hand placement: the bias estimates differ by far more than the noise explains,
    // and least squares' chi-square says the nominal references do not fit.
    let diff = (mean6 - fer.model.bias()).abs().max();
    assert!(
        diff > 10.0 * se.max(),
        "difference {diff} vs std {}",
        se.max()
    );
    assert!(ls.chi2_reduced.unwrap().max() > 10.0);
}

#[test]
fn imucal_file_imports_to_what_ferraris_computes_and_exports_back() {
    use twelve_pos::interop::{Format, export, import};
    let text =
        std::fs::read_to_string(format!("{DIR}/ferraris_reference_calibration.json")).unwrap();
    let g = Format::Imucal.default_gravity();
    assert_eq!(g, 9.81, "imucal's Ferraris default expected_g");
    let imported = import(
        &text,
        "ferraris_reference_calibration.json",
        Format::Imucal,
        g,
    )
    .unwrap();
    let ours = Ferraris.solve(&imucal_levels(&Mean)).unwrap().model;
    for i in 0..3 {
        let rel = (imported.bias()[i] - ours.bias()[i]).abs() / ours.bias()[i].abs();
        assert!(rel < 1e-6, "bias {i}: {rel:e}");
    }
    let rel = (imported.matrix() - ours.matrix()).abs().max() / ours.matrix().abs().max();
    assert!(rel < 1e-6, "matrix: {rel:e}");
    // Ours exported in imucal's layout: the same K_a, R_a and b_a as imucal's own file.
    let out = export(&ours, Format::Imucal, g, "a.u.").unwrap();
    assert!(out.lost.is_none());
    let mine: serde_json::Value = serde_json::from_str(&out.text).unwrap();
    let theirs: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in ["K_a", "R_a"] {
        for i in 0..3 {
            for j in 0..3 {
                let (a, b) = (
                    mine[key][i][j].as_f64().unwrap(),
                    theirs[key][i][j].as_f64().unwrap(),
                );
                assert!(
                    (a - b).abs() <= 1e-6 * b.abs().max(1.0),
                    "{key}[{i}][{j}]: {a} vs {b}"
                );
            }
        }
    }
    for key in ["cal_type", "acc_unit", "_format_version"] {
        assert_eq!(mine[key], theirs[key], "{key}");
    }
}
