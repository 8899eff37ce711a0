//! Unit tests of the report's layout helpers.

use super::*;
use crate::ExportError;
use crate::solver::{OrientationFree, Solver};
use accel_model::sim::random_rotations;
use rand::{SeedableRng, rngs::StdRng};

/// Poses piled on one spot and crowded round it: every label clear of every other
/// label and of every disc, and inside the bounds.
#[test]
fn labels_never_overlap_each_other_or_a_disc() {
    let anchors = [
        (100.0, 100.0),
        (100.0, 100.0),
        (104.0, 98.0),
        (118.0, 100.0),
        (100.0, 118.0),
        (82.0, 100.0),
        (12.0, 12.0),
    ];
    let sizes: Vec<(f64, f64)> = (0..anchors.len())
        .map(|k| (7.5 * (1 + k / 5) as f64 + 2.0, 14.0))
        .collect();
    let r = DISC_PX + 1.0;
    let discs: Vec<PixelBox> = anchors
        .iter()
        .map(|a| (a.0 - r, a.1 - r, a.0 + r, a.1 + r))
        .collect();
    let bounds = (0.0, 0.0, 300.0, 300.0);
    let placed = place_labels(&anchors, &sizes, &discs, bounds, DISC_PX);
    let boxes: Vec<PixelBox> = placed
        .iter()
        .zip(&sizes)
        .map(|(c, (w, h))| (c.0 - w / 2.0, c.1 - h / 2.0, c.0 + w / 2.0, c.1 + h / 2.0))
        .collect();
    for (i, b) in boxes.iter().enumerate() {
        assert!(
            b.0 >= 0.0 && b.1 >= 0.0 && b.2 <= 300.0 && b.3 <= 300.0,
            "label {i} out: {b:?}"
        );
        for d in &discs {
            assert!(!overlaps(b, d), "label {i} {b:?} on disc {d:?}");
        }
        for (j, o) in boxes.iter().enumerate().filter(|(j, _)| *j != i) {
            assert!(!overlaps(b, o), "labels {i} and {j} overlap");
        }
    }
}

#[test]
fn tick_and_count_texts() {
    let ticks: Vec<String> = [1000.0, 100.0, 10.0, 1.0, 0.1, 0.01, 0.001, 2e-4, 1.5e6]
        .map(tick_label)
        .into();
    assert_eq!(
        ticks,
        [
            "1000", "100", "10", "1", "0.1", "0.01", "0.001", "2e-4", "1.5e6"
        ]
    );
    assert_eq!(
        count(1, "degree of freedom", "degrees of freedom"),
        "1 degree of freedom"
    );
    assert_eq!(count(4, "pose", "poses"), "4 poses");
    assert_eq!(wrap("a bb ccc dddd", 6), ["a bb", "ccc", "dddd"]);
    assert_eq!(significant(819.90123, 6), "819.901");
    assert_eq!(significant(5.97e-4, 3), "5.97e-4");
}

/// A calibration the report cannot draw is the report's own error, not a solver's.
#[test]
fn a_known_position_fit_is_a_report_error() {
    let levels: Vec<Level> = random_rotations(12, &mut StdRng::seed_from_u64(4))
        .iter()
        .map(|r| Level::from_mean(None, r.inverse() * Vector3::z(), Vector3::repeat(1e-4), 300))
        .collect();
    let mut cal = OrientationFree::default().solve(&levels).unwrap();
    let e = render_svg(&cal, &levels[..11], "s.csv").unwrap_err();
    assert!(
        matches!(&e, Error::Export(ExportError::Report { reason }) if reason.contains("11 levels")),
        "{e}"
    );
    cal.quality = None;
    let e = render_svg(&cal, &levels, "s.csv").unwrap_err();
    assert!(
        matches!(&e, Error::Export(ExportError::Report { reason }) if reason.contains("orientation-free")),
        "{e}"
    );
}

/// Every text of a report with long advice lies inside the canvas: the canvas grows
/// with the text panel.
/// The gyroscope panel gives each decomposition term its sd on the line below, and
/// none for a file written before the sds were (all zero).
#[test]
fn the_gyroscope_panel_states_the_decomposition_sds() {
    let record = |sds: &str| -> crate::gyro::GyroRecord {
        serde_json::from_str(&format!(
            r#"{{"bias": [0.01, -0.02, 0.0], "matrix": [[1.01,0,0],[0,0.99,0],[0,0,1]],
                "units": "rad/s", "moves": [], "decomposition": {{"convention": "K_g = S T R",
                "scale": [1.01, 0.99, 1.0], "non_orthogonality": [0.001, 0.002, 0.003],
                "rotation_deg": [0.1, -0.2, 0.05]{sds}}}}}"#
        ))
        .expect("record")
    };
    let with = gyro_table_lines(&record(
        r#", "scale_std": [0.0019, 0.0016, 0.0019], "non_orthogonality_std": [0.0026, 0.0027, 0.0031], "rotation_deg_std": [0.14, 0.11, 0.097]"#,
    ));
    let after = |head: &str| {
        let k = with.iter().position(|l| l.starts_with(head)).expect(head);
        with[k + 1].trim().to_string()
    };
    assert_eq!(after("scale factors"), "sd 0.0019 0.0016 0.0019");
    assert_eq!(after("non-orthogonality"), "sd 0.0026 0.0027 0.0031");
    assert_eq!(after("triad rotation"), "sd 0.14 0.11 0.097");
    let without = gyro_table_lines(&record(""));
    assert!(
        !without.iter().any(|l| l.trim().starts_with("sd ")),
        "{without:?}"
    );
}

#[test]
fn all_text_inside_the_canvas() {
    let levels: Vec<Level> = random_rotations(14, &mut StdRng::seed_from_u64(3))
        .iter()
        .map(|r| Level::from_mean(None, r.inverse() * Vector3::z(), Vector3::repeat(1e-4), 300))
        .collect();
    let mut cal = OrientationFree::default().solve(&levels).unwrap();
    let q = cal.quality.as_mut().unwrap();
    for k in 0..12 {
        q.weak.push(crate::quality::WeakParameter {
            name: format!("term {k}"),
            std_g: Some(0.01),
            advice: "add poses tilted between +x and +y (and -x/+y): x and y both about 45 deg from vertical, e.g. the board resting on an edge".into(),
        });
    }
    let svg = render_svg(&cal, &levels, "session.csv").unwrap();
    let attr = |tag: &str, name: &str| -> Vec<f64> {
        svg.split(&format!("<{tag} "))
            .skip(1)
            .filter_map(|t| {
                let v = t.split(&format!(" {name}=\"")).nth(1)?;
                v.split('"').next()?.parse().ok()
            })
            .collect()
    };
    let height = attr("svg", "height")[0];
    let ys = attr("text", "y");
    assert!(ys.len() > 100, "{} texts", ys.len());
    for y in ys {
        assert!(
            (0.0..=height).contains(&y),
            "text at y {y} outside 0..{height}"
        );
    }
}
