//! The `calibrate` program on bad input: one error naming file, line and column; and on
//! the real imucal recording.

use clap::Parser;
use examples::calibrate::{Args, run};

fn run_with(args: &[&str]) -> Result<(), String> {
    let mut all = vec!["calibrate"];
    all.extend_from_slice(args);
    run(&Args::try_parse_from(all).map_err(|e| e.to_string())?).map_err(|e| e.to_string())
}

fn write(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("calibrate-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

/// Three good samples per classic-six position; `skip` drops a position, `bad` puts a
/// bad ay cell on file line 10 (header = line 1).
fn six_rows(skip: Option<usize>, bad: Option<&str>) -> String {
    let f = [
        [1, 0, 0],
        [-1, 0, 0],
        [0, 1, 0],
        [0, -1, 0],
        [0, 0, 1],
        [0, 0, -1],
    ];
    let mut lines = vec!["position,ax,ay,az".to_string()];
    for (p, v) in f.iter().enumerate().filter(|(p, _)| Some(p + 1) != skip) {
        for k in 0..3 {
            let x = |i: usize| v[i] as f64 + 0.001 * k as f64;
            lines.push(format!("{},{},{},{}", p + 1, x(0), x(1), x(2)));
        }
    }
    if let Some(bad) = bad {
        lines[9] = format!("4,0.0,{bad},0.0");
    }
    lines.join("\n") + "\n"
}

#[test]
fn bad_inputs_name_file_line_and_column() {
    let table = "../examples/data/classic_six.csv";
    let table = format!("{}/{table}", env!("CARGO_MANIFEST_DIR"));
    let cases = [
        ("nan.csv", six_rows(None, Some("NaN")), ":10:3:"),
        ("text.csv", six_rows(None, Some("abc")), ":10:3:"),
        (
            "missing.csv",
            six_rows(Some(4), None),
            "position 4 of 6 has no rows",
        ),
        (
            "range.csv",
            "position,ax,ay,az\n7,0,0,1\n".to_string(),
            ":2:1: position 7 is outside",
        ),
        ("empty.csv", String::new(), ":1:0: empty file"),
    ];
    for (name, text, want) in cases {
        let path = write(name, &text);
        let err = run_with(&["--input", &path, "--positions", &table]).unwrap_err();
        assert!(err.contains(&path), "{err}");
        assert!(err.contains(want), "{name}: {err}");
        assert!(!err.contains('\n'), "one line: {err}");
    }
    let coplanar = write(
        "flat.csv",
        "position,fx,fy,fz\n1,1,0,0\n2,-1,0,0\n3,0,1,0\n4,0,-1,0\n",
    );
    let data = write(
        "flat_data.csv",
        "position,ax,ay,az\n1,1,0,0\n2,-1,0,0\n3,0,1,0\n4,0,-1,0\n",
    );
    let err = run_with(&["--input", &data, "--positions", &coplanar]).unwrap_err();
    assert!(err.contains("degenerate position set"), "{err}");
    let err = run_with(&["--method", "paper", "--alpha", "0.7", "--beta", "0.7"]).unwrap_err();
    assert!(err.contains("alpha + beta"), "{err}");
}

#[test]
fn imucal_recording_through_the_program() {
    let dir = env!("CARGO_MANIFEST_DIR");
    let out = write("imucal.json", "");
    run_with(&[
        "--input",
        &format!("{dir}/data/imucal_static.csv"),
        "--positions",
        &format!("{dir}/data/classic_six.csv"),
        "--method",
        "ferraris",
        "--output",
        &out,
    ])
    .unwrap();
    let file = twelve_pos::io::read_calibration_json(&out).unwrap();
    // imucal's reference bias (counts), see twelve-pos/tests/imucal_golden.rs.
    let want = [-6.018868019671572, -48.287874016760156, -28.96636637224333];
    for i in 0..3 {
        assert!((file.bias[i] - want[i]).abs() < 1e-6 * want[i].abs());
    }
    assert_eq!(file.method, "ferraris");
}

#[test]
fn continuous_log_through_the_program() {
    let log = write("log.csv", "");
    let truth = examples::write_log_csv(&log, 20, 3).unwrap();
    let out = write("log.json", "");
    run_with(&["--log", &log, "--output", &out]).unwrap();
    let file = twelve_pos::io::read_calibration_json(&out).unwrap();
    assert_eq!(file.method, "orientation-free");
    assert_eq!(file.extra["intervals"].as_array().unwrap().len(), 20);
    let b = file.model().unwrap();
    assert!(
        (b.bias() - truth.bias()).abs().max() < 2e-4,
        "{:?}",
        b.bias()
    );
    // Other methods cannot use a log: a clear error, not a wrong answer.
    let err = run_with(&["--log", &log, "--method", "least-squares"]).unwrap_err();
    assert!(err.contains("orientation-free"), "{err}");
    // A log that is all motion names the file and says what to record.
    let moving = write(
        "moving.csv",
        "t,ax,ay,az\n0.00,0,0,1\n0.01,0.5,0,0.8\n0.02,0,0.9,0.1\n0.03,1,0,0\n",
    );
    let err = run_with(&["--log", &moving]).unwrap_err();
    assert!(err.contains(&moving), "{err}");
}

#[test]
fn figures_are_valid_svg_with_labels() {
    use examples::figures::{Panel, Series, write_svg};
    let path = write("fig.svg", "");
    let panel = Panel {
        title: "panel title".into(),
        x_label: "time (s)".into(),
        y_label: "output (m/s^2)".into(),
        series: vec![Series {
            label: "legend entry".into(),
            points: vec![(0.0, 1.0), (1.0, 2.0)],
            color: plotters::style::RGBColor(0, 0, 0),
            markers: false,
        }],
    };
    write_svg(&path, "figure title", &[panel]).unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg"));
    for text in [
        "figure title",
        "panel title",
        "time (s)",
        "output (m/s^2)",
        "legend entry",
    ] {
        assert!(svg.contains(text), "missing {text}");
    }
}

/// A consumer session as another tool records it (metadata, gyro columns, no time
/// column): refused without a rate, with a message that says what to pass; solved with
/// `--rate 100`, the JSON carrying the quality and norm residuals in mg, and a report.
#[test]
fn consumer_log_as_recorded() {
    let path = write("consumer.csv", "");
    examples::write_consumer_log(&path, 3).unwrap();
    let err = run_with(&["--log", &path]).unwrap_err();
    assert!(err.contains("--rate"), "{err}");
    let json = path.replace("consumer.csv", "consumer.json");
    let svg = path.replace("consumer.csv", "consumer.svg");
    run_with(&[
        "--log", &path, "--rate", "100", "--output", &json, "--report", &svg,
    ])
    .unwrap();
    let file = twelve_pos::io::read_calibration_json(&json).unwrap();
    assert_eq!(file.norm_residuals_mg.len(), 10);
    assert!(file.residuals.is_empty());
    let q = file.quality.unwrap();
    assert!(q.model_choice.is_some());
    assert!(q.weak.iter().any(|w| w.name == "cross-axis x-y"));
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    assert!(svg_text.contains("<svg") && svg_text.contains("cross-axis x-y"));
}

/// A log with time in milliseconds, semicolons, custom column names and extra columns:
/// refused without `--time-unit ms` (with that advice), solved with it; `--columns`
/// needs three names.
#[test]
fn millisecond_log_with_named_columns() {
    let path = write("consumer_ms_source.csv", "");
    examples::write_consumer_log(&path, 4).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let mut out = String::from("# export\ntimestamp_ms;temp_c;acc_x;acc_y;acc_z;gyro_x\n");
    let rows = text.lines().skip_while(|l| !l.starts_with("ax,")).skip(1);
    for (k, row) in rows.enumerate() {
        let c: Vec<&str> = row.split(',').collect();
        out.push_str(&format!(
            "{};25.1;{};{};{};{}\n",
            1_700_000_000_000u64 + 10 * k as u64,
            c[0],
            c[1],
            c[2],
            c[3]
        ));
    }
    let ms = write("consumer_ms.csv", &out);
    let base = [
        "--log",
        &ms,
        "--columns",
        "acc_x,acc_y,acc_z",
        "--time-column",
        "timestamp_ms",
    ];
    let err = run_with(&base).unwrap_err();
    assert!(err.contains("--time-unit ms"), "{err}");
    let mut ok = base.to_vec();
    ok.extend(["--time-unit", "ms"]);
    run_with(&ok).unwrap();
    let err = run_with(&["--log", &ms, "--columns", "acc_x,acc_y"]).unwrap_err();
    assert!(err.contains("three names"), "{err}");
}
