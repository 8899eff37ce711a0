//! Conversions checked against the other tools' own equations, written out here: imu_tk
//! `X' = T K (X - B)`, ArduPilot `a = (raw - INS_ACCOFFS) * INS_ACCSCAL`, PX4
//! `a = (raw - off) .* scale`, and the C header compiled and run with the system's C
//! compiler. (imucal's file against its own result: `imucal_golden.rs`.)

use accel_model::ErrorModel;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use twelve_pos::ExportError;
use twelve_pos::{
    Error, FileError,
    interop::{Format, export, import},
};

const G: f64 = accel_model::STANDARD_GRAVITY;

/// A consumer part in counts with cross-axis terms.
fn counts_model() -> ErrorModel {
    ErrorModel::new(
        Vector3::new(120.5, -340.25, 88.0),
        Matrix3::new(
            16420.0, 131.0, -90.0, -118.0, 16290.0, 240.0, 75.0, -160.0, 16610.0,
        ),
    )
    .unwrap()
}

/// A sensor already in m/s^2 (an autopilot driver's output); `cross` scales its
/// cross-axis terms (0: diagonal).
fn mps2_model(cross: f64) -> ErrorModel {
    let k = Matrix3::new(
        1.012,
        0.004 * cross,
        -0.003 * cross,
        -0.002 * cross,
        0.987,
        0.005 * cross,
        0.001 * cross,
        -0.004 * cross,
        1.019,
    ) * G;
    ErrorModel::new(Vector3::new(0.21, -0.34, 0.4), k).unwrap()
}

fn readings(model: &ErrorModel) -> Vec<Vector3<f64>> {
    [
        Vector3::z(),
        -Vector3::x(),
        Vector3::new(0.3, -0.5, 0.81).normalize(),
        Vector3::new(-0.7, 0.7, -0.14).normalize(),
    ]
    .iter()
    .map(|f| model.measure(f))
    .collect()
}

/// imu_tk's file read as its `CalibratedTriad::load` reads it: 21 numbers, T then K then B.
fn imu_tk_apply(text: &str, x: &Vector3<f64>) -> Vector3<f64> {
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|c| c.parse().unwrap())
        .collect();
    assert_eq!(v.len(), 21);
    let t = Matrix3::from_row_slice(&v[0..9]);
    let k = Matrix3::from_row_slice(&v[9..18]);
    let b = Vector3::new(v[18], v[19], v[20]);
    t * k * (x - b)
}

#[test]
fn imu_tk_file_applied_with_imu_tk_equation_reproduces_the_correction() {
    let model = counts_model();
    for g in [1.0, G, 9.81] {
        let out = export(&model, Format::ImuTk, g, "counts").unwrap();
        assert!(out.lost.is_none());
        for a in readings(&model) {
            // X' is in the unit of imu_tk's gravity magnitude: g * f.
            let theirs = imu_tk_apply(&out.text, &a) / g;
            let ours = model.correct(&a);
            assert!((theirs - ours).abs().max() < 1e-12, "{theirs} vs {ours}");
        }
        let back = import(&out.text, "t.calib", Format::ImuTk, g).unwrap();
        assert!((back.matrix() - model.matrix()).abs().max() < 1e-15 * 16610.0 * 4.0);
        assert_eq!(back.bias(), model.bias());
    }
}

/// ArduPilot's `.param` lines and PX4's QGC lines as a map name -> value.
fn params(text: &str) -> std::collections::HashMap<String, f64> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let cells: Vec<&str> = l.split([',', '\t']).collect();
            let (name, value) = if cells.len() == 2 {
                (cells[0], cells[1])
            } else {
                (cells[2], cells[3])
            };
            (name.to_string(), value.parse().unwrap())
        })
        .collect()
}

#[test]
fn autopilot_parameters_applied_with_their_equations() {
    let cases = [
        (
            Format::ArduPilot,
            ["INS_ACCOFFS_X", "INS_ACCOFFS_Y", "INS_ACCOFFS_Z"],
            ["INS_ACCSCAL_X", "INS_ACCSCAL_Y", "INS_ACCSCAL_Z"],
        ),
        (
            Format::Px4,
            ["CAL_ACC0_XOFF", "CAL_ACC0_YOFF", "CAL_ACC0_ZOFF"],
            ["CAL_ACC0_XSCALE", "CAL_ACC0_YSCALE", "CAL_ACC0_ZSCALE"],
        ),
    ];
    for (format, off, scale) in cases {
        // Diagonal model: exact.
        let model = mps2_model(0.0);
        let out = export(&model, format, G, "m/s^2").unwrap();
        assert!(out.lost.is_none(), "{:?}", out.lost);
        let p = params(&out.text);
        for a in readings(&model) {
            let theirs = Vector3::from_fn(|i, _| (a[i] - p[off[i]]) * p[scale[i]]);
            let ours = model.correct(&a) * G;
            assert!(
                (theirs - ours).abs().max() < 1e-12,
                "{format:?}: {theirs} vs {ours}"
            );
        }
        let back = import(&out.text, "p", format, G).unwrap();
        assert!((back.matrix() - model.matrix()).abs().max() < 1e-13);
        // Full model: the diagonal part is written, the cross-axis part is stated as lost
        // with its size, and that size bounds the error of the autopilot's correction.
        let model = mps2_model(1.0);
        let out = export(&model, format, G, "m/s^2").unwrap();
        let lost = out.lost.expect("cross-axis terms cannot be held");
        assert!(out.text.contains("LOST: cross-axis terms"), "{}", out.text);
        let p = params(&out.text);
        let mut worst: f64 = 0.0;
        for a in readings(&model) {
            let theirs = Vector3::from_fn(|i, _| (a[i] - p[off[i]]) * p[scale[i]]);
            worst = worst.max(((theirs - model.correct(&a) * G) / G).abs().max());
        }
        assert!(
            worst > 1e-4 && worst <= lost.max_g + 1e-12,
            "{format:?}: {worst} vs {}",
            lost.max_g
        );
    }
    // A model in counts is refused for the m/s^2 formats, not written in the wrong unit.
    let e = export(&counts_model(), Format::ArduPilot, G, "counts").unwrap_err();
    assert!(
        matches!(e, Error::Export(ExportError::UnitMismatch { .. })),
        "{e}"
    );
    assert!(e.to_string().contains("already in m/s^2"), "{e}");
}

/// Compiles `main` against the exported header with the system C compiler and runs it.
fn run_c(header: &str, main: &str) -> String {
    // One directory per call: tests run in parallel and each builds its own program.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("interop-c-{call}"));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("accel_calibration.h"), header).unwrap();
    std::fs::write(dir.join("main.c"), main).unwrap();
    let exe = dir.join("main");
    let cc = std::process::Command::new("cc")
        .args(["-std=c99", "-Wall", "-Werror", "-o"])
        .arg(&exe)
        .arg(dir.join("main.c"))
        .output()
        .expect("a C compiler: the Rust toolchain links with cc");
    assert!(
        cc.status.success(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let out = std::process::Command::new(&exe).output().unwrap();
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn c_header_compiles_and_corrects_like_the_model() {
    let model = counts_model();
    let out = export(&model, Format::CHeader, G, "counts").unwrap();
    // The header states its convention: the model, the sign and the correction.
    for stated in [
        "Model A = b + K f",
        "an upward axis reads +1 g",
        "f[i] = sum_j accel_k_inv[i][j] * (A[j] - accel_bias[j])   (g)",
    ] {
        assert!(out.text.contains(stated), "{stated}");
    }
    let a = readings(&model);
    let mut main = String::from(
        "#include <stdio.h>\n#include \"accel_calibration.h\"\nint main(void) {\n    double f[3];\n",
    );
    for r in &a {
        main.push_str(&format!(
            "    {{ const double a[3] = {{{:?}, {:?}, {:?}}}; accel_correct(a, f); printf(\"%.17g %.17g %.17g\\n\", f[0], f[1], f[2]); }}\n",
            r.x, r.y, r.z
        ));
        // The float arrays, by hand as firmware would.
        main.push_str(&format!(
            "    {{ const float a[3] = {{{:?}f, {:?}f, {:?}f}}; for (int i = 0; i < 3; ++i) {{ float s = 0; for (int j = 0; j < 3; ++j) s += accel_k_inv_f[i][j] * (a[j] - accel_bias_f[j]); printf(\"%.9g \", (double)s); }} printf(\"\\n\"); }}\n",
            r.x as f32, r.y as f32, r.z as f32
        ));
    }
    main.push_str("    return 0;\n}\n");
    let printed = run_c(&out.text, &main);
    let lines: Vec<Vec<f64>> = printed
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(lines.len(), 2 * a.len());
    for (k, r) in a.iter().enumerate() {
        let ours = model.correct(r);
        let (double, float) = (&lines[2 * k], &lines[2 * k + 1]);
        for i in 0..3 {
            assert!(
                (double[i] - ours[i]).abs() < 1e-12,
                "double {i}: {} vs {}",
                double[i],
                ours[i]
            );
            // f32 carries 24 bits: readings and biases of 1.6e4 counts are rounded by up
            // to 5e-4 counts (3e-8 g each), K^-1 by 6e-8 relative, and the three-term
            // sum in f32 adds a few 6e-8: about 2e-7 g in all, bound at 1e-6.
            assert!(
                (float[i] - ours[i]).abs() < 1e-6,
                "float {i}: {} vs {}",
                float[i],
                ours[i]
            );
        }
    }
}

#[test]
fn rust_snippet_holds_the_exact_numbers() {
    let model = counts_model();
    let out = export(&model, Format::Rust, G, "counts").unwrap();
    let numbers = |block: &str| -> Vec<f64> {
        block
            .split(|c: char| !(c.is_ascii_digit() || "-.e".contains(c)))
            .filter(|s| s.chars().any(|c| c.is_ascii_digit()))
            .map(|s| s.parse().unwrap())
            .collect()
    };
    let (f64_block, f32_block) = out.text.split_once("pub const ACCEL_F32").unwrap();
    let f64_block = f64_block.split_once("Correction::new(").unwrap().1;
    let f32_block = f32_block.split_once("Correction::new(").unwrap().1;
    let c = model.correction();
    let want: Vec<f64> = c
        .bias()
        .into_iter()
        .chain(c.k_inv().into_iter().flatten())
        .collect();
    assert_eq!(numbers(f64_block), want);
    let want32: Vec<f64> = want.iter().map(|v| f64::from(*v as f32)).collect();
    let got32: Vec<f64> = numbers(f32_block)
        .iter()
        .map(|v| f64::from(*v as f32))
        .collect();
    assert_eq!(got32, want32);
    assert!(import(&out.text, "s.rs", Format::Rust, G).is_err());
}

#[test]
fn malformed_files_name_line_and_column() {
    let e = import("1 0 0\n0 1 0\n0 0 x\n", "t.calib", Format::ImuTk, G).unwrap_err();
    assert!(e.to_string().starts_with("t.calib:3:3:"), "{e}");
    let e = import("1 0 0\n0 1 0\n", "t.calib", Format::ImuTk, G).unwrap_err();
    assert!(
        e.to_string().contains("6 numbers, the format has 21"),
        "{e}"
    );
    let e = import(
        "INS_ACCOFFS_X,0.1\nINS_ACCOFFS_Y,zz\n",
        "a.param",
        Format::ArduPilot,
        G,
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("a.param:2:2:"), "{e}");
    let e = import("INS_ACCOFFS_X,0.1\n", "a.param", Format::ArduPilot, G).unwrap_err();
    assert!(e.to_string().contains("no INS_ACCOFFS_Y"), "{e}");
    let e = import("{\"acc_unit\": \"m/s^2\"", "c.json", Format::Imucal, G).unwrap_err();
    assert!(matches!(e, Error::File(FileError::Json { .. })), "{e}");
    assert!(
        Format::from_name("mavlink")
            .unwrap_err()
            .to_string()
            .contains("imu-tk")
    );
    assert!(export(&counts_model(), Format::ImuTk, 0.0, "counts").is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Ours -> format -> ours is exact (to rounding) for the formats that hold the model.
    #[test]
    fn round_trips_are_exact(
        b in prop::array::uniform3(-3e4..3e4f64),
        scale in prop::array::uniform3(0.5..2e4f64),
        m in prop::array::uniform6(-0.05..0.05f64),
        g in 1.0..10.0f64,
    ) {
        let k = Matrix3::from_diagonal(&Vector3::from(scale))
            * Matrix3::new(1.0, m[0], m[1], m[2], 1.0, m[3], m[4], m[5], 1.0);
        let model = ErrorModel::new(Vector3::from(b), k).unwrap();
        for format in [Format::ImuTk, Format::Imucal] {
            let out = export(&model, format, g, "units").unwrap();
            let back = import(&out.text, "rt", format, g).unwrap();
            let rel = (back.matrix() - model.matrix()).abs().max() / model.matrix().abs().max();
            prop_assert!(rel < 1e-14, "{:?}: {:e}", format, rel);
            prop_assert!((back.bias() - model.bias()).abs().max() <= 1e-15 * model.bias().abs().max());
        }
    }
}

/// Issue 19: formats, norm models and built-in tables by name, as a caller parses them
/// from its own configuration: `Display` and `FromStr` round trip, case-insensitive;
/// an unknown name lists the known ones.
#[test]
fn names_parse_and_print() {
    for f in Format::ALL {
        assert_eq!(f.to_string().parse::<Format>().unwrap(), f);
        assert_eq!(f.to_string().to_uppercase().parse::<Format>().unwrap(), f);
    }
    let e = "imu_tk".parse::<Format>().unwrap_err().to_string();
    assert!(e.contains("imu-tk") && e.contains("c-header"), "{e}");
    use twelve_pos::quality::NormModel;
    for m in [NormModel::Full, NormModel::Scale] {
        assert_eq!(m.to_string().parse::<NormModel>().unwrap(), m);
    }
    assert!("auto".parse::<NormModel>().is_err());
    for name in twelve_pos::PositionTable::BUILT_IN {
        let t = twelve_pos::PositionTable::built_in(name).unwrap();
        assert_eq!(t.name(), name);
    }
}

/// The gyroscope in imucal's file, checked with imucal's own formula (its
/// `FerrarisCalibrationInfo.calibrate_gyro`: `w = R_g^-1 K_g^-1 (G - K_ga a - b_g)`, in
/// deg/s): a raw reading made by our model from a known rate comes back as that rate in
/// deg/s. `K_g` is diagonal and `R_g`'s rows have unit length, as imucal computes them.
/// The accelerometer-only formats say that they left the gyroscope out.
#[test]
fn the_gyroscope_goes_into_imucal_exactly_and_is_named_lost_elsewhere() {
    use nalgebra::{Matrix3, Vector3};
    use twelve_pos::interop::{Format, GyroPart, export_with_gyro};
    let accel = accel_model::ErrorModel::new(
        Vector3::new(0.1, -0.2, 0.3),
        Matrix3::new(9.8, 0.02, -0.01, 0.0, 9.7, 0.03, 0.0, 0.0, 9.9),
    )
    .unwrap();
    let gyro = GyroPart {
        bias: Vector3::new(0.02, -0.01, 0.005),
        matrix: Matrix3::new(1.01, 0.004, -0.006, 0.002, 0.99, 0.003, 0.007, -0.002, 1.02),
    };
    let out = export_with_gyro(&accel, Some(&gyro), Format::Imucal, 9.81, "m/s^2").unwrap();
    assert!(out.lost.is_none());
    let v: serde_json::Value = serde_json::from_str(&out.text).unwrap();
    let m = |key: &str| Matrix3::from_fn(|i, j| v[key][i][j].as_f64().unwrap());
    let (k_g, r_g) = (m("K_g"), m("R_g"));
    let b_g = Vector3::from_fn(|i, _| v["b_g"][i].as_f64().unwrap());
    for i in 0..3 {
        assert!((r_g.row(i).norm() - 1.0).abs() < 1e-12);
        for j in 0..3 {
            assert!(i == j || k_g[(i, j)] == 0.0);
        }
    }
    let w_rad = Vector3::new(0.3, -1.2, 0.7);
    let raw = gyro.bias + gyro.matrix * w_rad;
    let w_deg = r_g.try_inverse().unwrap() * k_g.try_inverse().unwrap() * (raw - b_g);
    assert!(
        (w_deg - w_rad.map(f64::to_degrees)).norm() < 1e-9,
        "{w_deg:?}"
    );
    for f in [Format::ImuTk, Format::ArduPilot, Format::Px4] {
        let out = export_with_gyro(&accel, Some(&gyro), f, 9.81, "m/s^2").unwrap();
        let lost = out.lost.expect("the gyroscope is named lost");
        assert!(lost.what.contains("gyroscope"), "{}", lost.what);
    }
}

/// imu_tk's gyroscope file, checked with imu_tk's own equation (`CalibratedTriad_::
/// unbiasNormalize`: `w = T K (G - B)`, rad/s, read as its `load` reads: 21 numbers, T
/// row-major, then K, then B): a raw reading made by our model from a known rate comes
/// back as that rate; `T` has a unit diagonal and `K` is diagonal, as imu_tk keeps them.
/// Without a gyroscope the format is refused, naming what to record.
#[test]
fn the_gyroscope_goes_into_imu_tk_exactly() {
    use nalgebra::{Matrix3, Vector3};
    use twelve_pos::interop::{Format, GyroPart, export, export_with_gyro, import_gyro};
    let accel = accel_model::ErrorModel::identity();
    let gyro = GyroPart {
        bias: Vector3::new(0.02, -0.01, 0.005),
        matrix: Matrix3::new(1.01, 0.004, -0.006, 0.002, 0.99, 0.003, 0.007, -0.002, 1.02),
    };
    let out = export_with_gyro(&accel, Some(&gyro), Format::ImuTkGyro, 9.81, "rad/s").unwrap();
    assert!(out.lost.is_none());
    let v: Vec<f64> = out
        .text
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    assert_eq!(v.len(), 21);
    let t = Matrix3::from_row_slice(&v[0..9]);
    let k = Matrix3::from_row_slice(&v[9..18]);
    let b = Vector3::new(v[18], v[19], v[20]);
    for i in 0..3 {
        assert_eq!(t[(i, i)], 1.0);
        for j in 0..3 {
            assert!(i == j || k[(i, j)] == 0.0);
        }
    }
    for w in [Vector3::new(0.3, -1.2, 0.7), Vector3::new(-4.0, 0.1, 2.5)] {
        let raw = gyro.bias + gyro.matrix * w;
        assert!((t * k * (raw - b) - w).norm() < 1e-9);
    }
    let back = import_gyro(&out.text, "gyro.calib").unwrap();
    assert!((back.matrix - gyro.matrix).abs().max() < 1e-14);
    assert_eq!(back.bias, gyro.bias);
    let e = export(&accel, Format::ImuTkGyro, 9.81, "g")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no gyroscope"), "{e}");
}

/// The gyroscope in the firmware formats: the C header's `gyro_correct()`, compiled and
/// run, and the Rust snippet's `GYRO` numbers give `w = K_g^-1 (G - b_g)` in rad/s; the
/// accelerometer's part is unchanged by it.
#[test]
fn the_gyroscope_goes_into_the_firmware_formats() {
    use nalgebra::{Matrix3, Vector3};
    use twelve_pos::interop::{GyroPart, export_with_gyro};
    let model = counts_model();
    let gyro = GyroPart {
        bias: Vector3::new(12.0, -7.5, 3.25),
        matrix: Matrix3::new(939.0, 3.8, -5.6, 1.9, 930.0, 2.8, 6.6, -1.9, 958.0),
    };
    let with = export_with_gyro(&model, Some(&gyro), Format::CHeader, G, "counts").unwrap();
    assert!(with.lost.is_none(), "{:?}", with.lost);
    let without = export(&model, Format::CHeader, G, "counts").unwrap();
    let accel_part = |t: &str| {
        t[t.find("static const double accel_bias").unwrap()
            ..t.find("static inline void accel_correct").unwrap()]
            .to_string()
    };
    assert_eq!(accel_part(&with.text), accel_part(&without.text));
    let rates = [Vector3::new(0.3, -1.2, 0.7), Vector3::new(-4.0, 0.1, 2.5)];
    let mut main = String::from(
        "#include <stdio.h>\n#include \"accel_calibration.h\"\nint main(void) {\n    double w[3];\n",
    );
    for w in &rates {
        let raw = gyro.bias + gyro.matrix * w;
        main.push_str(&format!(
            "    {{ const double g[3] = {{{:?}, {:?}, {:?}}}; gyro_correct(g, w); printf(\"%.17g %.17g %.17g\\n\", w[0], w[1], w[2]); }}\n",
            raw.x, raw.y, raw.z
        ));
    }
    main.push_str("    return 0;\n}\n");
    let printed = run_c(&with.text, &main);
    for (line, w) in printed.lines().zip(&rates) {
        let got: Vec<f64> = line
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        for i in 0..3 {
            assert!((got[i] - w[i]).abs() < 1e-9, "{i}: {} vs {}", got[i], w[i]);
        }
    }
    assert_eq!(printed.lines().count(), rates.len());
    let rust = export_with_gyro(&model, Some(&gyro), Format::Rust, G, "counts").unwrap();
    assert!(rust.lost.is_none());
    let block = rust.text.split_once("pub const GYRO:").unwrap().1;
    let block = block.split_once("Correction::new(").unwrap().1;
    let block = block.split_once(");").unwrap().0;
    let numbers: Vec<f64> = block
        .split(|c: char| !(c.is_ascii_digit() || "-.e".contains(c)))
        .filter(|s| s.chars().any(|c| c.is_ascii_digit()))
        .map(|s| s.parse().unwrap())
        .collect();
    let inv = gyro.matrix.try_inverse().unwrap();
    let want: Vec<f64> = gyro
        .bias
        .iter()
        .copied()
        .chain((0..3).flat_map(|i| (0..3).map(move |j| inv[(i, j)])))
        .collect();
    assert_eq!(numbers, want);
}
