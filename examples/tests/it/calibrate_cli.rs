//! The `calibrate` program on bad input: one error naming file, line and column; and on
//! the real imucal recording.

use accel_cal::calibrate::run;
use accel_cal::cli::{calibration, from_mode_flags};
use clap::Parser;

/// Runs the command line in this process; an error as the program prints it (the
/// library's hints named by their options).
fn run_with(args: &[&str]) -> Result<(), String> {
    let mut all = vec!["calibrate"];
    all.extend_from_slice(args);
    run(&calibration(from_mode_flags(all)).map_err(|e| e.to_string())?)
        .map_err(|e| accel_cal::hints::with_flags(&e.to_string()))
}

fn write(name: &str, text: &str) -> String {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("calibrate-cli");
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
        ("empty.csv", String::new(), ":1: empty file"),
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
    // imucal's reference bias (counts), see twelve-pos/tests/it/imucal_golden.rs.
    let want = [-6.018868019671572, -48.287874016760156, -28.96636637224333];
    for i in 0..3 {
        assert!((file.bias[i] - want[i]).abs() < 1e-6 * want[i].abs());
    }
    assert_eq!(file.method, "ferraris");
}

#[test]
fn continuous_log_through_the_program() {
    let log = write("log.csv", "");
    let truth = accel_cal::write_log_csv(&log, 20, 3).unwrap();
    let out = write("log.json", "");
    run_with(&["--log", &log, "--output", &out]).unwrap();
    let file = twelve_pos::io::read_calibration_json(&out).unwrap();
    assert_eq!(file.method, "orientation-free");
    assert_eq!(file.provenance.intervals.as_ref().unwrap().len(), 20);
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
    use accel_cal::figures::{Panel, Series, write_svg};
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
    accel_cal::write_consumer_log(&path, 3).unwrap();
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
/// its column `timestamp_ms` is read in ms by its name (the program once set seconds
/// whenever `--time-unit` was not given, which hid the name's unit); told `--time-unit
/// s`, refused with the advice `--time-unit ms`; `--columns` needs three names.
#[test]
fn millisecond_log_with_named_columns() {
    let path = write("consumer_ms_source.csv", "");
    accel_cal::write_consumer_log(&path, 4).unwrap();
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
    run_with(&base).unwrap();
    let mut seconds = base.to_vec();
    seconds.extend(["--time-unit", "s"]);
    let err = run_with(&seconds).unwrap_err();
    assert!(err.contains("--time-unit ms"), "{err}");
    let mut ms_given = base.to_vec();
    ms_given.extend(["--time-unit", "ms"]);
    run_with(&ms_given).unwrap();
    let err = run_with(&["--log", &ms, "--columns", "acc_x,acc_y"]).unwrap_err();
    assert!(err.contains("three names"), "{err}");
}

/// Runs `calibrate` with captured streams: (result, stdout, stderr).
fn run_captured(args: &[&str]) -> (Result<(), String>, String, String) {
    use accel_cal::calibrate::{Streams, run_with as run_streams};
    let mut all = vec!["calibrate"];
    all.extend_from_slice(args);
    let parsed = match calibration(from_mode_flags(all)) {
        Ok(a) => a,
        Err(e) => return (Err(e.to_string()), String::new(), String::new()),
    };
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let result = {
        let streams = Streams::new(&parsed, &mut out, &mut err, false);
        run_streams(&parsed, &streams).map_err(|e| e.to_string())
    };
    let text = |b: Vec<u8>| String::from_utf8(b).unwrap();
    (result, text(out), text(err))
}

#[test]
fn json_on_stdout_puts_the_report_on_stderr() {
    // Before: `--output -` dropped the report that the README says goes to stderr.
    let (r, out, err) = run_captured(&["--output", "-"]);
    r.unwrap();
    let file = twelve_pos::io::parse_calibration_json(&out, "stdout").unwrap();
    assert_eq!(file.method, "least-squares");
    assert!(err.contains("method: least-squares"), "{err}");
    assert!(err.contains("pitch sweep"), "{err}");
    // --quiet keeps stdout to the JSON and stderr empty.
    let (r, out, err) = run_captured(&["--output", "-", "--quiet"]);
    r.unwrap();
    assert!(out.trim_start().starts_with('{'));
    assert_eq!(err, "");
    // Without --output -, the report is on stdout.
    let (r, out, _) = run_captured(&[]);
    r.unwrap();
    assert!(out.contains("method: least-squares"));
}

#[test]
fn ignored_options_are_warned_about() {
    let (r, _, err) = run_captured(&["--particles", "5000", "--alpha", "0.3"]);
    r.unwrap();
    for w in [
        "--particles is ignored without --prefilter rpf",
        "--alpha is ignored without --method paper",
    ] {
        assert!(err.contains(w), "{w}: {err}");
    }
    // An option the job does not take at all is refused by its subcommand's parser.
    let (r, _, _) = run_captured(&["--window", "1"]);
    let e = r.unwrap_err();
    assert!(e.contains("unexpected argument '--window'"), "{e}");
    let (r, _, err) = run_captured(&["--prefilter", "rpf", "--particles", "200", "--quiet"]);
    r.unwrap();
    assert!(!err.contains("--particles"), "{err}");
}

#[test]
fn negative_numbers_reach_the_real_check() {
    // Before: "unexpected argument '-1'" from the argument parser.
    let err = run_with(&["--method", "paper", "--alpha", "-1", "--beta", "2"]).unwrap_err();
    assert!(err.contains("invalid alpha = -1"), "{err}");
}

#[test]
fn the_paper_method_names_the_table_it_needs() {
    // Before: "position 7 of 7 has no samples".
    let data = write("six_for_paper.csv", &six_rows(None, None));
    let err = run_with(&[
        "--method",
        "paper",
        "--positions",
        "classic-six",
        "--input",
        &data,
    ])
    .unwrap_err();
    assert!(err.contains("twelve-position table"), "{err}");
    assert!(err.contains("has 6 positions"), "{err}");
}

#[test]
fn an_rpf_that_cannot_finish_is_refused_with_its_estimate() {
    // Before: `--particles 10000000` ran for minutes without a word. 1e9 particles on the
    // simulated session is days of work on any machine; the estimate comes from a probe
    // of 50 samples with 20000 particles, so the refusal itself is quick.
    let err = run_with(&["--prefilter", "rpf", "--particles", "1000000000"]).unwrap_err();
    assert!(err.contains("would take about"), "{err}");
    assert!(err.contains("--force"), "{err}");
}

#[test]
fn a_window_longer_than_the_log_is_named() {
    let log = write("short_window.csv", "");
    accel_cal::write_log_csv(&log, 4, 1).unwrap();
    let err = run_with(&["--log", &log, "--window", "1e9"]).unwrap_err();
    assert!(err.contains("is longer than the log"), "{err}");
}

/// Runs `apply` and returns its CSV or its error.
fn apply(args: &[&str]) -> Result<String, String> {
    let mut all = vec!["apply"];
    all.extend_from_slice(args);
    let a = accel_cal::apply::Args::try_parse_from(all).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    accel_cal::apply::run(&a, &mut out).map_err(|e| e.to_string())?;
    Ok(String::from_utf8(out).unwrap())
}

#[test]
fn apply_reads_what_calibrate_reads_and_names_its_errors() {
    let cal = write("apply_cal.json", "");
    run_with(&["--output", &cal, "--quiet"]).unwrap();
    // A log with a byte-order mark (before: rejected by apply, accepted by calibrate).
    let bom = write(
        "bom.csv",
        "\u{feff}t,ax,ay,az\n0,0.1,0.7,9.6\n0.02,0.1,0.7,9.6\n",
    );
    let out = apply(&["--calibration", &cal, "--input", &bom]).unwrap();
    assert!(out.starts_with("t,fx,fy,fz"), "{out}");
    assert_eq!(out.lines().count(), 3);
    // A logger's layout: metadata line, semicolons, extra columns.
    let logger = write(
        "logger.csv",
        "device X\ntime;ax;ay;az;temp\n0;0,1;0,7;9,6;25\n0,02;0,1;0,7;9,6;25\n",
    );
    assert!(apply(&["--calibration", &cal, "--input", &logger]).is_ok());
    // Static files by position number, whatever the numbers (before: a number of
    // 18446744073709551615 panicked with "capacity overflow"); no "table in use".
    let big = write(
        "big_positions.csv",
        "position,ax,ay,az\n18446744073709551615,0,0,9.6\n3,0,0,9.6\n",
    );
    let out = apply(&["--calibration", &cal, "--input", &big]).unwrap();
    let keys: Vec<&str> = out
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(keys, ["3", "18446744073709551615"]);
    let bad = write("bad_static.csv", "position,ax,ay,az\n0,0,0,9.6\n");
    let err = apply(&["--calibration", &cal, "--input", &bad]).unwrap_err();
    assert!(
        err.contains(":2:1:") && !err.contains("table in use"),
        "{err}"
    );
    // Latitude in degrees, named in degrees (before: the radians were reported).
    let err = apply(&[
        "--calibration",
        &cal,
        "--input",
        &bom,
        "--unit",
        "mps2",
        "--latitude-deg",
        "100",
    ])
    .unwrap_err();
    assert!(err.contains("--latitude-deg 100"), "{err}");
    assert!(
        apply(&[
            "--calibration",
            &cal,
            "--input",
            &bom,
            "--latitude-deg",
            "-33.9"
        ])
        .is_ok()
    );
    // A directory.
    let dir = std::env::temp_dir().display().to_string();
    let err = apply(&["--calibration", &cal, "--input", &dir]).unwrap_err();
    assert!(
        err.contains("is a directory") && !err.contains(":0:0"),
        "{err}"
    );
    let err = run_with(&["--input", &dir]).unwrap_err();
    assert!(
        err.contains("is a directory") && !err.contains(":0:0"),
        "{err}"
    );
}

#[test]
fn a_batch_of_200_units_names_each_failure() {
    use accel_cal::{BATCH_LIMITS, UnitKind, write_batch};
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("batch");
    // A fresh folder per run: the test reads back what it wrote.
    let _ = std::fs::remove_dir_all(&dir);
    let (input, out) = (dir.join("in"), dir.join("out"));
    let units = write_batch(input.to_str().unwrap(), 200, 7).unwrap();
    let mut args = vec![
        "--batch",
        input.to_str().unwrap(),
        "--output-dir",
        out.to_str().unwrap(),
    ];
    args.extend(BATCH_LIMITS);
    let (r, report, _) = run_captured(&args);
    // Exit code 1: some units failed; the batch itself ran to the end.
    let err = r.unwrap_err();
    assert!(err.contains("50 of 200 units failed"), "{err}");
    assert!(report.contains("150 passed"), "{report}");
    let mut rdr = csv::Reader::from_path(out.join("summary.csv")).unwrap();
    let header = rdr.headers().unwrap().clone();
    assert_eq!(
        [&header[0], &header[1], &header[2]],
        ["unit", "status", "reason"]
    );
    let rows: Vec<csv::StringRecord> = rdr.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 200);
    for ((name, kind), row) in units.iter().zip(&rows) {
        assert_eq!(&row[0], name);
        let (status, reason) = (&row[1], &row[2]);
        let axis = ["x", "y", "z"][name[5..].parse::<usize>().unwrap() % 3];
        let ok = match kind {
            UnitKind::Good => status == "pass" && reason.is_empty(),
            UnitKind::BiasOut => {
                status == "fail"
                    && reason.starts_with(&format!("bias {axis} "))
                    && !reason.contains("scale")
            }
            UnitKind::ScaleOut => {
                status == "fail"
                    && reason.starts_with(&format!("scale {axis} "))
                    && !reason.contains("bias")
            }
            UnitKind::BadCell => {
                status == "error" && reason.contains(&format!("{name}.csv:500:3:"))
            }
            UnitKind::Empty => status == "error" && reason.contains("empty file"),
            UnitKind::Motion => status == "error" && reason.contains("no still period"),
        };
        assert!(ok, "{name} ({kind:?}): {status}, {reason}");
        // Every calibrated unit has its JSON; the failed readings have none.
        assert_eq!(
            out.join(format!("{name}.json")).exists(),
            status != "error",
            "{name}"
        );
    }
    // A good unit's JSON is a calibration file with its name.
    let good = twelve_pos::io::read_calibration_json(out.join("unit-000.json")).unwrap();
    assert_eq!(good.provenance.unit.as_deref(), Some("unit-000"));
    // A batch without --output-dir, or of an empty directory, is refused up front.
    let err = run_with(&["--batch", input.to_str().unwrap()]).unwrap_err();
    assert!(err.contains("--output-dir"), "{err}");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let err = run_with(&[
        "--batch",
        empty.to_str().unwrap(),
        "--output-dir",
        out.to_str().unwrap(),
    ])
    .unwrap_err();
    assert!(err.contains("no *.csv"), "{err}");
}

#[test]
fn export_writes_every_format_and_states_what_is_lost() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("export");
    // A fresh folder per run: the test reads back what it wrote.
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = |name: &str| dir.join(name).display().to_string();
    let specs: Vec<String> = [
        ("imu-tk", "imu.calib"),
        ("imucal", "imucal.json"),
        ("ardupilot", "ap.param"),
        ("px4", "px4.params"),
        ("c-header", "accel.h"),
        ("rust", "accel.rs"),
        ("json", "copy.json"),
    ]
    .iter()
    .map(|(f, n)| format!("{f}={}", p(n)))
    .collect();
    let result = p("result.json");
    let mut args = vec!["--quiet", "--output", result.as_str()];
    for s in &specs {
        args.extend(["--export", s.as_str()]);
    }
    // The simulated sensor is in m/s^2 with cross-axis terms: the autopilot formats hold
    // its diagonal and say what they drop.
    let (r, _, err) = run_captured(&args);
    r.unwrap();
    assert!(
        err.contains("ap.param (ardupilot): cross-axis terms"),
        "{err}"
    );
    assert!(err.contains("px4.params (px4): cross-axis terms"), "{err}");
    assert!(!err.contains("imu.calib"), "{err}");
    for s in &specs {
        let path = s.split_once('=').unwrap().1;
        assert!(std::fs::metadata(path).unwrap().len() > 50, "{path}");
    }
    // convert: back from imu_tk and imucal to this workspace's JSON, equal to the result.
    let original = twelve_pos::io::read_calibration_json(p("result.json"))
        .unwrap()
        .model()
        .unwrap();
    for (from, g) in [("imu-tk", "9.80665"), ("imucal", "9.81")] {
        let name = if from == "imu-tk" {
            "imu.calib"
        } else {
            "imucal.json"
        };
        let back = p(&format!("back-{from}.json"));
        let a = accel_cal::convert::Args::try_parse_from([
            "convert",
            "--from",
            &format!("{from}={}", p(name)),
            "--to",
            &format!("json={back}"),
            "--gravity",
            g,
        ])
        .unwrap();
        let mut warn = Vec::new();
        accel_cal::convert::run(&a, &mut warn).unwrap();
        assert!(warn.is_empty());
        let m = twelve_pos::io::read_calibration_json(&back)
            .unwrap()
            .model()
            .unwrap();
        assert!(
            (m.matrix() - original.matrix()).abs().max() < 1e-12,
            "{from}"
        );
        assert!((m.bias() - original.bias()).abs().max() < 1e-12, "{from}");
    }
    // Bad specs are refused before any work.
    let err = run_with(&["--export", "mavlink=x"]).unwrap_err();
    assert!(err.contains("imu-tk") && err.contains("json"), "{err}");
    let err = run_with(&["--export", "ardupilot"]).unwrap_err();
    assert!(err.contains("FORMAT=PATH"), "{err}");
}

#[test]
fn allan_then_calibrate_with_the_noise_model() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("allan");
    // A fresh folder per run: the test reads back what it wrote.
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let p = |n: &str| dir.join(n).display().to_string();
    let (white, walk) = accel_cal::write_still_log(&p("still.csv"), 1800.0, 5).unwrap();
    let a = accel_cal::allan::Args::try_parse_from([
        "allan",
        "--input",
        &p("still.csv"),
        "--output",
        &p("noise.json"),
        "--plot",
        &p("allan.svg"),
    ])
    .unwrap();
    let mut out = Vec::new();
    accel_cal::allan::run(&a, &mut out).unwrap();
    let table = String::from_utf8(out).unwrap();
    assert!(table.contains("N ") && table.contains("K "), "{table}");
    let noise: twelve_pos::noise::NoiseModel =
        serde_json::from_str(&std::fs::read_to_string(p("noise.json")).unwrap()).unwrap();
    // 30 min at 100 Hz: the white-noise density to 2 % (its standard error is 0.1 %).
    let n_true = white / 10.0;
    for k in 0..3 {
        assert!(
            (noise.white_noise_density[k] / n_true - 1.0).abs() < 0.02,
            "{}",
            noise.white_noise_density[k]
        );
    }
    assert!(walk > 0.0);
    let svg = std::fs::read_to_string(p("allan.svg")).unwrap();
    assert!(
        svg.contains("white noise N / sqrt(tau)") && svg.contains("cluster time"),
        "labels"
    );
    // A log that starts moving: calibrated with the noise learnt from the whole log, and
    // with a noise model; the initial-still rule of the live session is not used by --log.
    accel_cal::write_consumer_log(&p("consumer.csv"), 3).unwrap();
    let text = std::fs::read_to_string(p("consumer.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let cut: Vec<&str> = lines[..4].iter().chain(&lines[3604..]).copied().collect();
    std::fs::write(p("moving.csv"), cut.join("\n") + "\n").unwrap();
    run_with(&[
        "--log",
        &p("moving.csv"),
        "--rate",
        "100",
        "--quiet",
        "--output",
        &p("moving_own.json"),
    ])
    .unwrap();
    let own = twelve_pos::io::read_calibration_json(p("moving_own.json")).unwrap();
    assert!(own.provenance.intervals.as_ref().unwrap().len() >= 8);
    run_with(&[
        "--log",
        &p("moving.csv"),
        "--rate",
        "100",
        "--noise",
        &p("noise.json"),
        "--quiet",
        "--output",
        &p("moving.json"),
    ])
    .unwrap();
    let file = twelve_pos::io::read_calibration_json(p("moving.json")).unwrap();
    assert!(file.provenance.intervals.as_ref().unwrap().len() >= 8);
    // A noise model of another sensor or unit (counts against a log in g) is refused.
    accel_cal::write_log_csv(&p("in_g.csv"), 10, 2).unwrap();
    let err = run_with(&[
        "--log",
        &p("in_g.csv"),
        "--noise",
        &p("noise.json"),
        "--quiet",
    ])
    .unwrap_err();
    assert!(err.contains("is the noise model from this sensor"), "{err}");
    // Samples lost mid-recording (0.5 s): analysed as contiguous at the sampling rate, not
    // at the rate over a span that holds the hole.
    let text = std::fs::read_to_string(p("still.csv")).unwrap();
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(k, l)| match l.split_once(',') {
            Some((t, rest)) if k > 90_000 && t.parse::<f64>().is_ok() => {
                format!("{:.4},{rest}", t.parse::<f64>().unwrap() + 0.5)
            }
            _ => l.to_string(),
        })
        .collect();
    std::fs::write(p("holed.csv"), lines.join("\n") + "\n").unwrap();
    let a = accel_cal::allan::Args::try_parse_from(["allan", "--input", &p("holed.csv")]).unwrap();
    let mut out = Vec::new();
    accel_cal::allan::run(&a, &mut out).unwrap();
    let table = String::from_utf8(out).unwrap();
    assert!(table.contains(" samples at 100 Hz"), "{table}");
    // Bad input to allan: a rate of zero, too few samples.
    std::fs::write(
        p("short.csv"),
        "t,ax,ay,az\n0,1,1,1\n0.01,1,1,1\n0.02,1,1,1\n",
    )
    .unwrap();
    let a = accel_cal::allan::Args::try_parse_from(["allan", "--input", &p("short.csv")]).unwrap();
    let e = accel_cal::allan::run(&a, &mut Vec::new())
        .unwrap_err()
        .to_string();
    assert!(e.contains("short.csv") && e.contains("longer"), "{e}");
    // A rate of zero (or NaN) is refused by the argument layer, with the range.
    for rate in ["0", "nan"] {
        let e = accel_cal::allan::Args::try_parse_from([
            "allan",
            "--input",
            &p("still.csv"),
            "--rate",
            rate,
        ])
        .unwrap_err()
        .to_string();
        assert!(e.contains("1 Hz..50 kHz"), "{e}");
    }
}

/// Issue 18: results that cannot be right are refused with what to fix (and written only
/// with --force, marked as forced); outputs are checked before the work; numbers are
/// checked by the argument layer.
#[test]
fn implausible_results_and_bad_outputs_are_refused_before_anything_is_written() {
    // Twelve positions all recorded in one orientation (noise only).
    let mut same = vec!["position,ax,ay,az".to_string()];
    for p in 1..=12 {
        for k in 0..40 {
            let n = |i: usize| ((p * 40 + k) as f64 * (1.3 + i as f64)).sin() * 2e-3;
            same.push(format!(
                "{p},{},{},{}",
                0.01 + n(0),
                -0.02 + n(1),
                1.0 + n(2)
            ));
        }
    }
    let same = write("same.csv", &(same.join("\n") + "\n"));
    let out = write("same.json", "previous result\n");
    for method in ["least-squares", "paper", "ferraris"] {
        let err = run_with(&[
            "--input", &same, "--method", method, "--quiet", "--output", &out,
        ])
        .unwrap_err();
        assert!(err.contains("implausible calibration"), "{method}: {err}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "previous result\n");
    }
    // Positions mislabelled by one (classic six, labels rotated).
    let six = six_rows(None, None);
    let shifted: String = six
        .lines()
        .enumerate()
        .map(|(k, l)| {
            if k == 0 {
                return format!("{l}\n");
            }
            let (p, rest) = l.split_once(',').unwrap();
            let p: usize = p.parse().unwrap();
            format!("{},{rest}\n", p % 6 + 1)
        })
        .collect();
    let shifted = write("shifted.csv", &shifted);
    let args = [
        "--input",
        shifted.as_str(),
        "--positions",
        "classic-six",
        "--quiet",
    ];
    let err = run_with(&[&args[..], &["--output", &out]].concat()).unwrap_err();
    assert!(err.contains("implausible calibration"), "{err}");
    // Forced: written, and marked.
    let forced = write("forced.json", "");
    run_with(&[&args[..], &["--output", &forced, "--force"]].concat()).unwrap();
    let file = twelve_pos::io::read_calibration_json(&forced).unwrap();
    assert!(
        file.provenance
            .forced
            .as_deref()
            .unwrap()
            .contains("implausible")
    );

    // Outputs checked before any work.
    let good = write("good.csv", &six);
    let six_args = [
        "--input",
        good.as_str(),
        "--positions",
        "classic-six",
        "--quiet",
    ];
    let missing = std::env::temp_dir().join("no-such-dir-calibrate/x.json");
    let missing = missing.display().to_string();
    let export_same = format!("imu-tk={out}");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--output", &missing], "does not exist"),
        (
            vec!["--output", &out, "--export", &export_same],
            "writes the same file",
        ),
        (vec!["--output", &good], "is also an input"),
        (
            vec!["--export", "json=-"],
            "only --output - writes to standard output",
        ),
    ];
    for (extra, want) in &cases {
        let err = run_with(&[&six_args[..], extra].concat()).unwrap_err();
        assert!(err.contains(want), "{extra:?}: {err}");
    }
    // Numbers: finite and in range, or a usage error naming the range.
    for (opt, value, want) in [
        ("--max-bias", "nan", "not finite"),
        (
            "--nominal-scale",
            "0",
            "out of range; give a finite number > 0",
        ),
        (
            "--nominal-scale",
            "-3",
            "out of range; give a finite number > 0",
        ),
        ("--stall-timeout", "inf", "not finite"),
        ("--stall-timeout", "1e20", "0 < seconds <= 86400"),
        ("--target-mg", "-1", "a finite number >= 0"),
        ("--rate", "-inf", "not finite"),
        ("--rate", "1e9", "within 1 Hz..50 kHz"),
        ("--threshold-factor", "1", "a number > 1"),
    ] {
        // Each option on a subcommand that takes it (a batch, a live session, a log).
        let mode = match opt {
            "--stall-timeout" | "--target-mg" => ["--live", "-"],
            "--max-bias" | "--nominal-scale" => ["--batch", "."],
            _ => ["--log", "x.csv"],
        };
        let err = run_with(&[&mode[..], &[opt, value]].concat()).unwrap_err();
        assert!(err.contains(want), "{opt} {value}: {err}");
    }
    // Too few particles for the RPF's stated error.
    let err = run_with(&[&six_args[..], &["--prefilter", "rpf", "--particles", "5"]].concat())
        .unwrap_err();
    assert!(err.contains("below 100 particles"), "{err}");
}

/// Issue 17: per-pose static data solved orientation-free needs no table (18 pose labels
/// used to fail with "position 13 is outside the table in use (1..=12)").
#[test]
fn static_poses_without_a_table_solve_orientation_free() {
    use accel_model::sim::{SensorSim, handheld_sensor, random_rotations};
    use rand::{SeedableRng, rngs::StdRng};
    let mut rng = StdRng::seed_from_u64(18);
    let truth = handheld_sensor();
    let forces: Vec<_> = random_rotations(18, &mut rng)
        .iter()
        .map(|r| r.inverse() * nalgebra::Vector3::z())
        .collect();
    let sim = SensorSim::new(truth.clone()).with_noise(nalgebra::Vector3::repeat(2e-3));
    let session = sim.static_session(&forces, 300, &mut rng).unwrap();
    let mut text = String::from("position,ax,ay,az\n");
    for (p, samples) in session.samples.iter().enumerate() {
        for a in samples {
            // Labels need not be contiguous: 10, 20, ..., 180.
            text.push_str(&format!("{},{},{},{}\n", 10 * (p + 1), a.x, a.y, a.z));
        }
    }
    let input = write("poses18.csv", &text);
    let out = write("poses18.json", "");
    run_with(&[
        "--input",
        &input,
        "--method",
        "orientation-free",
        "--quiet",
        "--output",
        &out,
    ])
    .unwrap();
    let file = twelve_pos::io::read_calibration_json(&out).unwrap();
    let bias = nalgebra::Vector3::from(file.bias);
    let sd = nalgebra::Vector3::from(file.bias_std.unwrap());
    let off = bias - truth.bias();
    assert!((0..3).all(|k| off[k].abs() < 4.0 * sd[k]), "{off} vs {sd}");
    assert_eq!(file.norm_residuals_mg.len(), 18);
}

/// Issue 19: the library's one call (`session::LogCalibration`) is what `accel-cal log`
/// computes: on a real MPU-9150 session, the same bias and matrix to the last bit, and
/// the same intervals.
#[test]
fn the_library_call_is_the_program() {
    let log = &mpu9150("imu2");
    let out = write("lib-vs-cli.json", "");
    run_with(&["--log", log, "--rate", "100", "--quiet", "--output", &out]).unwrap();
    let cli = twelve_pos::io::read_calibration_json(&out).unwrap();
    let format = twelve_pos::io::LogFormat::default()
        .with_rate(100.0)
        .unwrap();
    let lib = twelve_pos::session::LogCalibration::default()
        .run_file(log, &format)
        .unwrap();
    let file = lib.calibration.to_file();
    assert_eq!(file.bias, cli.bias);
    assert_eq!(file.matrix, cli.matrix);
    let intervals = cli.provenance.intervals.as_ref().unwrap();
    assert_eq!(intervals.len(), lib.intervals.len());
    for (j, iv) in intervals.iter().zip(&lib.intervals) {
        assert_eq!(j.t_start, iv.t_start);
        assert_eq!(j.samples, iv.end - iv.start);
    }
    // The intervals and levels serialise and read back unchanged.
    let text = serde_json::to_string(&lib.intervals).unwrap();
    let back: Vec<twelve_pos::detect::StillInterval> = serde_json::from_str(&text).unwrap();
    assert_eq!(back, lib.intervals);
    let text = serde_json::to_string(&lib.levels).unwrap();
    let back: Vec<twelve_pos::Level> = serde_json::from_str(&text).unwrap();
    assert_eq!(back, lib.levels);
}

/// A real MPU-9150 log (headerless, `ax ay az wx wy wz`): with `--gyro-columns 4,5,6` the
/// JSON carries the gyroscope, its bias within 0.3 deg/s of the data set's published one
/// and its held-out move error below the nominal scale's; without the columns named, a
/// headerless file has no gyroscope, and `--no-gyro` skips it.
#[test]
fn the_gyroscope_from_the_same_real_log() {
    let log = &mpu9150("imu0");
    let json = write("gyro.json", "");
    let (r, _, err) = run_captured(&[
        "--log",
        log,
        "--rate",
        "100",
        "--gyro-columns",
        "4,5,6",
        "--output",
        &json,
    ]);
    r.unwrap_or_else(|e| panic!("{e}: {err}"));
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let g = &file["gyro"];
    let published_deg = accel_cal::published::PUBLISHED_GYRO_BIAS[0];
    for (k, p) in published_deg.iter().enumerate() {
        let b = g["bias"][k].as_f64().unwrap().to_degrees();
        assert!((b - p).abs() < 0.3, "bias {k}: {b} deg/s vs published {p}");
    }
    let held = g["held_out_rms_deg"].as_f64().unwrap();
    let nominal = g["nominal_rms_deg"].as_f64().unwrap();
    assert!(held < nominal, "held out {held} vs nominal {nominal}");
    assert_eq!(g["moves"].as_array().unwrap().len(), 21);
    // The fit says why it stopped: a converged reason, in the few iterations a real
    // session takes (5 on this one).
    let reason: twelve_pos::quality::Termination =
        serde_json::from_value(g["termination"].clone()).unwrap();
    assert!(reason.converged(), "termination {reason}");
    let iterations = g["iterations"].as_u64().unwrap();
    assert!((2..=20).contains(&iterations), "{iterations} iterations");
    let plain = write("plain.json", "");
    let (r, _, _) = run_captured(&["--log", log, "--rate", "100", "--output", &plain]);
    r.unwrap();
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plain).unwrap()).unwrap();
    assert!(file.get("gyro").is_none());
    let (r, _, _) = run_captured(&[
        "--log",
        log,
        "--rate",
        "100",
        "--gyro-columns",
        "4,5,6",
        "--no-gyro",
        "--output",
        &plain,
    ]);
    assert!(r.is_err(), "--no-gyro conflicts with --gyro-columns");
}

/// `--export imu-tk-gyro=F` writes imu_tk's gyroscope file, which reads back as the
/// JSON's gyroscope; a mode that calibrates no gyroscope refuses it before any work.
#[test]
fn the_gyroscope_exports_to_imu_tk() {
    let log = &mpu9150("imu0");
    let json = write("gyro_tk.json", "");
    let calib = write("gyro_tk.calib", "");
    let (r, _, err) = run_captured(&[
        "--log",
        log,
        "--rate",
        "100",
        "--gyro-columns",
        "4,5,6",
        "--output",
        &json,
        "--export",
        &format!("imu-tk-gyro={calib}"),
    ]);
    r.unwrap_or_else(|e| panic!("{e}: {err}"));
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let back = twelve_pos::interop::import_gyro(&std::fs::read_to_string(&calib).unwrap(), &calib)
        .unwrap();
    for i in 0..3 {
        assert_eq!(back.bias[i], file["gyro"]["bias"][i].as_f64().unwrap());
        for j in 0..3 {
            let m = file["gyro"]["matrix"][i][j].as_f64().unwrap();
            assert!((back.matrix[(i, j)] - m).abs() < 1e-12, "{i},{j}");
        }
    }
    let out = write("no_gyro.json", "");
    let (r, _, _) = run_captured(&[
        "--log",
        log,
        "--rate",
        "100",
        "--no-gyro",
        "--output",
        &out,
        "--export",
        &format!("imu-tk-gyro={calib}"),
    ]);
    let e = r.unwrap_err().to_string();
    assert!(e.contains("imu-tk-gyro"), "{e}");
}

/// The path of a real MPU-9150 session in `twelve-pos/tests/data/mpu9150-mikoff/`.
/// The same real log as another logger writes it: a header of usual names
/// (`acc_x`, `gyro_x_dps`), time in ms, the gyroscope in deg/s. Read without any option,
/// it gives the verbatim log's calibration (bias to 1e-9 g), and the gyroscope its
/// rad/s fit in deg/s (the unit taken from the columns' names): bias and `K_g` 180/pi
/// times the rad/s ones to 1e-6.
#[test]
fn a_log_of_usual_column_names_needs_no_options() {
    let log = mpu9150("imu0");
    let text = std::fs::read_to_string(&log).unwrap();
    let mut named = String::from("time_ms,acc_x,acc_y,acc_z,gyro_x_dps,gyro_y_dps,gyro_z_dps\n");
    for (i, line) in text.lines().filter(|l| !l.trim().is_empty()).enumerate() {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|c| c.parse().unwrap())
            .collect();
        let w: Vec<String> = v[3..6]
            .iter()
            .map(|r| format!("{:.9}", r.to_degrees()))
            .collect();
        named += &format!("{},{},{},{},{}\n", i * 10, v[0], v[1], v[2], w.join(","));
    }
    let path = write("usual_names.csv", &named);
    // The calibration file written and its JSON.
    let json = |args: &[&str], name: &str| -> (String, serde_json::Value) {
        let out = write(name, "");
        let (r, _, err) = run_captured(&[args, &["--output", &out]].concat());
        r.unwrap_or_else(|e| panic!("{e}: {err}"));
        let value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        (out, value)
    };
    let (r, printed, _) = run_captured(&["--log", &path]);
    r.unwrap();
    assert!(
        printed.contains(
            "read: columns: acc_x, acc_y, acc_z (found by their usual names); time: time_ms in ms"
        ),
        "{printed}"
    );
    let (_, by_name) = json(&["--log", &path], "usual_names.json");
    let (rad, verbatim) = json(
        &["--log", &log, "--rate", "100", "--gyro-columns", "4,5,6"],
        "usual_verbatim.json",
    );
    for k in 0..3 {
        let (a, b) = (
            by_name["bias"][k].as_f64().unwrap(),
            verbatim["bias"][k].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-9 * 9.81, "bias {k}: {a} vs {b}");
    }
    let (g, v) = (&by_name["gyro"], &verbatim["gyro"]);
    assert_eq!(
        (g["units"].as_str(), v["units"].as_str()),
        (Some("deg/s"), Some("rad/s"))
    );
    let deg = 180.0 / std::f64::consts::PI;
    let close = |a: &serde_json::Value, b: &serde_json::Value| {
        let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap() * deg);
        assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0), "{a} vs {b}");
    };
    for k in 0..3 {
        close(&g["bias"][k], &v["bias"][k]);
        for j in 0..3 {
            close(&g["matrix"][k][j], &v["matrix"][k][j]);
        }
    }
    // The rad/s calibration applied to columns named in deg/s: refused, naming both.
    let e = apply(&["--calibration", &rad, "--input", &path]).unwrap_err();
    assert!(
        e.contains("named in deg/s") && e.contains("was calibrated in rad/s"),
        "{e}"
    );
}

fn mpu9150(name: &str) -> String {
    format!(
        "{}/../twelve-pos/tests/data/mpu9150-mikoff/{name}.log",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// `apply` with the calibration of the same real log corrects the gyroscope columns too:
/// each row's rates are `K_g^-1 (G - b_g)` of the file's gyroscope to the six digits it
/// prints, and integrated
/// over each move (here between the accelerometer's interval ends, which the fit no longer
/// uses: they lose a hand's slow start and stop) they carry the first pose's gravity
/// direction onto the next pose's within 0.25 deg rms (measured 0.184; the fit's own
/// residual between the gyroscope's still ends 0.085), where the raw rates miss by 3.0
/// deg; asking for a gyroscope the calibration or the input does not have is an error, not
/// a silent accelerometer-only file.
#[test]
fn apply_corrects_the_gyroscope_of_the_same_log() {
    let log = &mpu9150("imu0");
    let json = write("apply_gyro.json", "");
    let gyro = ["--rate", "100", "--gyro-columns", "4,5,6"];
    let (r, _, err) = run_captured(&[&["--log", log, "--output", &json], &gyro[..]].concat());
    r.unwrap_or_else(|e| panic!("{e}: {err}"));
    let file = twelve_pos::io::read_calibration_json(&json).unwrap();
    let csv = apply(&[&["--calibration", &json, "--input", log], &gyro[..]].concat()).unwrap();
    assert!(csv.starts_with("t,fx,fy,fz,roll_deg,pitch_deg,wx,wy,wz\n"));
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let raw: Vec<Vec<f64>> = std::fs::read_to_string(log)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    let v3 = |r: &[f64], at: usize| nalgebra::Vector3::new(r[at], r[at + 1], r[at + 2]);
    // Each pose's gravity direction from the corrected specific force (columns 1-3).
    let intervals = file.provenance.intervals.as_ref().unwrap();
    let row = |t: f64| (t * 100.0).round() as usize;
    let up: Vec<_> = intervals
        .iter()
        .map(|iv| {
            let s: nalgebra::Vector3<f64> = (row(iv.t_start)..row(iv.t_end))
                .map(|i| v3(&rows[i], 1))
                .sum();
            s.normalize()
        })
        .collect();
    // The rotation over each move (body rates, trapezoidal steps), u_next = Q^T u.
    let miss_deg = |rate: &dyn Fn(usize) -> nalgebra::Vector3<f64>| {
        let mut sq = 0.0;
        for k in 0..intervals.len() - 1 {
            let mut q = nalgebra::UnitQuaternion::identity();
            for i in row(intervals[k].t_end)..row(intervals[k + 1].t_start) {
                let w = (rate(i) + rate(i + 1)) * 0.5;
                q *= nalgebra::UnitQuaternion::from_scaled_axis(w * 0.01);
            }
            let carried = q.inverse() * up[k];
            sq += carried.angle(&up[k + 1]).to_degrees().powi(2);
        }
        (sq / (intervals.len() - 1) as f64).sqrt()
    };
    let corrected = miss_deg(&|i| v3(&rows[i], 6));
    let uncorrected = miss_deg(&|i| v3(&raw[i], 3));
    let part = file.provenance.gyro.as_ref().unwrap().part().unwrap();
    let k_inv = part.matrix.try_inverse().unwrap();
    for (r, g) in rows.iter().zip(&raw) {
        let want = k_inv * (v3(g, 3) - part.bias);
        // As printed: six significant digits.
        assert!(
            (v3(r, 6) - want).norm() <= 1e-5 * want.norm() + 1e-7,
            "{r:?}"
        );
    }
    assert!(
        corrected < 0.25 && corrected < 0.1 * uncorrected,
        "corrected {corrected} deg, raw {uncorrected} deg"
    );
    // What cannot be corrected is said.
    let plain = write("apply_plain.json", "");
    run_with(&["--log", log, "--rate", "100", "--output", &plain, "--quiet"]).unwrap();
    let e = apply(&[&["--calibration", &plain, "--input", log], &gyro[..]].concat()).unwrap_err();
    assert!(e.contains("has no gyroscope calibration"), "{e}");
    let e = apply(
        &[
            &[
                "--calibration",
                &json,
                "--input",
                log,
                "--gyro-unit",
                "deg/s",
            ],
            &gyro[..],
        ]
        .concat(),
    )
    .unwrap_err();
    assert!(e.contains("was calibrated in rad/s"), "{e}");
    let stat = write("apply_static.csv", "position,ax,ay,az\n1,0,0,9.8\n");
    let e = apply(&[
        "--calibration",
        &json,
        "--input",
        &stat,
        "--gyro-columns",
        "4,5,6",
    ])
    .unwrap_err();
    assert!(e.contains("static samples"), "{e}");
    // Without gyroscope columns named, a headerless log has none: the accelerometer only.
    let accel_only = apply(&["--calibration", &json, "--input", log, "--rate", "100"]).unwrap();
    assert!(accel_only.starts_with("t,fx,fy,fz,roll_deg,pitch_deg\n"));
}

/// `allan` on a still log with gyroscope columns characterises the gyroscope too: white
/// noise of a known density (0.005 deg/s/sqrt(Hz), an MPU-9150's) comes back within 4 of
/// its stated standard errors, and is printed as the angle random walk datasheets state
/// (N times 60, to the printed digits: about 0.3 deg/sqrt(h)).
#[test]
fn allan_characterises_the_gyroscope_columns() {
    use rand::{SeedableRng, rngs::StdRng};
    use rand_distr::{Distribution, Normal};
    let (rate, seconds, sd) = (100.0, 600.0, 0.05);
    let mut rng = StdRng::seed_from_u64(11);
    let normal = Normal::new(0.0, sd).unwrap();
    let accel = Normal::new(0.0, 0.002).unwrap();
    let mut text = String::from("t,ax,ay,az,gx,gy,gz\n");
    for k in 0..(rate * seconds) as usize {
        let g: Vec<f64> = (0..3)
            .map(|i| 0.3 * i as f64 + normal.sample(&mut rng))
            .collect();
        let (ax, ay) = (accel.sample(&mut rng), accel.sample(&mut rng));
        let az = 1.0 + accel.sample(&mut rng);
        text.push_str(&format!(
            "{:.2},{ax},{ay},{az},{},{},{}\n",
            k as f64 / rate,
            g[0],
            g[1],
            g[2]
        ));
    }
    let log = write("allan_gyro.csv", &text);
    let json = write("allan_gyro.json", "");
    let a = accel_cal::allan::Args::try_parse_from([
        "allan",
        "--input",
        &log,
        "--gyro-unit",
        "deg/s",
        "--gyro-output",
        &json,
    ])
    .unwrap();
    let mut out = Vec::new();
    accel_cal::allan::run(&a, &mut out).unwrap();
    let printed = String::from_utf8(out).unwrap();
    let noise: twelve_pos::noise::NoiseModel =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let n_true = sd / rate.sqrt();
    for k in 0..3 {
        let (n, se) = (
            noise.white_noise_density[k],
            noise.white_noise_density_se[k],
        );
        assert!(
            (n - n_true).abs() < 4.0 * se,
            "axis {k}: N {n} +- {se}, true {n_true}"
        );
    }
    assert!(printed.contains("gyroscope (deg/s"), "{printed}");
    let arw: Vec<f64> = printed
        .lines()
        .filter_map(|l| l.split("angle random walk ").nth(1))
        .map(|r| r.split(' ').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(arw.len(), 3, "{printed}");
    // The printed angle random walk is the fitted N in deg/sqrt(h) (N in deg/s/sqrt(Hz)
    // times 60), to its 4 printed digits.
    for (k, v) in arw.iter().enumerate() {
        let want = noise.white_noise_density[k] * 60.0;
        assert!(
            (v / want - 1.0).abs() < 1e-3,
            "ARW {v} deg/sqrt(h), N gives {want}"
        );
    }
    // Asking for the gyroscope's model of a log without one is an error.
    let accel_only: String = text
        .lines()
        .map(|l| l.split(',').take(4).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    let still = write("allan_no_gyro.csv", &accel_only);
    let a = accel_cal::allan::Args::try_parse_from([
        "allan",
        "--input",
        &still,
        "--gyro-output",
        &json,
    ])
    .unwrap();
    let e = accel_cal::allan::run(&a, &mut Vec::new())
        .unwrap_err()
        .to_string();
    assert!(e.contains("has no gyroscope columns"), "{e}");
}

/// A corrupted byte in one gyroscope cell of a real log does not cost the calibration: the
/// accelerometer's is written (exit 0), the gyroscope is left out with a warning naming
/// the line and column.
#[test]
fn a_bad_gyroscope_cell_keeps_the_accelerometer() {
    let text = std::fs::read_to_string(mpu9150("imu0")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[2999].split_whitespace().map(String::from).collect();
    cells[3] = format!("{}\u{fffd}1", cells[3]);
    lines[2999] = cells.join(" ");
    let log = write("bad_gyro_cell.log", &(lines.join("\n") + "\n"));
    let json = write("bad_gyro_cell.json", "");
    let (r, _, err) = run_captured(&[
        "--log",
        &log,
        "--rate",
        "100",
        "--gyro-columns",
        "4,5,6",
        "--output",
        &json,
    ]);
    r.unwrap_or_else(|e| panic!("{e}: {err}"));
    assert!(
        err.contains(":3000:4:") && err.contains("gyroscope not calibrated"),
        "{err}"
    );
    let file = twelve_pos::io::read_calibration_json(&json).unwrap();
    assert!(file.provenance.gyro.is_none());
    assert_eq!(file.provenance.intervals.map_or(0, |v| v.len()), 22);
}

fn imucal(name: &str) -> String {
    format!(
        "{}/../twelve-pos/tests/data/imucal/{name}",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// imucal's Ferraris session of a NilsPod (Bosch BMI160) as recorded (m/s^2 and deg/s, a
/// sample index, no time column): calibrated verbatim with no `--model` as six faces,
/// and its three hand turns (the repository's own annotation, `_session_list.json`), one
/// revolution each about x, y and z, read 360 +- 0.5 deg through `apply` (measured
/// 360.29, 359.72, 360.39; the moves alone had left them at 360.97, 355.64, 360.86).
#[test]
fn the_ferraris_session_calibrates_verbatim_and_its_turns_read_360() {
    let log = imucal("example_ferraris_session.csv");
    let json = write("ferraris.json", "");
    let opts = ["--rate", "102.4", "--gyro-unit", "deg/s"];
    let (r, out, err) = run_captured(&[&["--log", &log, "--output", &json], &opts[..]].concat());
    r.unwrap_or_else(|e| panic!("{e}: {err}"));
    assert!(
        out.contains("method: faces") && out.contains("full turn about y"),
        "{out}"
    );
    let file = twelve_pos::io::read_calibration_json(&json).unwrap();
    assert_eq!(file.method, "faces");
    let faces = file.faces.as_ref().unwrap();
    assert_eq!(faces.face_count(), 12);
    let gyro = file.provenance.gyro.as_ref().unwrap();
    let axes: Vec<&str> = gyro.turns.iter().map(|t| t.axis.as_str()).collect();
    assert_eq!(axes, ["x", "y", "z"]);
    // What the turns added: the y scale, which the moves alone held to +-0.42 deg/s per
    // rad/s (0.7 %), is held to +-0.10 (measured).
    let d = gyro.decomposition.as_ref().unwrap();
    assert!(d.scale_std[1] < 0.2, "{:?}", d.scale_std);
    let csv = apply(&[&["--calibration", &json, "--input", &log], &opts[..]].concat()).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let list: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(imucal("example_ferraris_session_list.json")).unwrap(),
    )
    .unwrap();
    // The session list as labels: each pose named by its region, the turns unchanged.
    let list_path = imucal("example_ferraris_session_list.json");
    let (r, out, err) =
        run_captured(&[&["--log", &log, "--regions", &list_path], &opts[..]].concat());
    r.unwrap_or_else(|e| panic!("{e}: {err}"));
    assert!(
        out.contains("face +x  part x_p") && out.contains("face -z  part z_a"),
        "{out}"
    );
    assert_eq!(out.matches("full turn about").count(), 3, "{out}");
    let e = twelve_pos::io::parse_regions_json(
        r#"{"a": {"start": 0, "end": 10}, "b": {"start": 5, "end": 20}}"#,
        "l.json",
    )
    .unwrap_err();
    assert!(e.to_string().contains("regions a and b overlap"), "{e}");
    for (part, col) in [("x_rot", 6), ("y_rot", 7), ("z_rot", 8)] {
        let at = |k: &str| list[part][k].as_u64().unwrap() as usize;
        let turned: f64 = rows[at("start")..at("end")]
            .iter()
            .map(|r| r[col])
            .sum::<f64>()
            / 102.4;
        let deg = turned.to_degrees().abs();
        assert!((deg - 360.0).abs() < 0.5, "{part}: {deg} deg");
    }
}

/// imucal's annotated session as recorded (rows grouped by part, a `samples` index, raw
/// counts): the parts as labels, each its own recording; the six faces give imucal's
/// Ferraris result (bias within 1.5 counts, each axis' sensitivity within 0.1 %), and
/// the gyroscope in counts takes its sensitivity from the three turn parts (16.4 per
/// deg/s, the +-2000 deg/s step), its scale within 0.3 % of imucal's and its turns
/// reading 360 deg.
#[test]
fn the_annotated_session_calibrates_as_recorded_within_imucal() {
    let log = imucal("annotated_session.csv");
    let json = write("annotated.json", "");
    let (r, out, err) = run_captured(&[
        "--log",
        &log,
        "--rate",
        "204.8",
        "--gyro-unit",
        "counts",
        "--output",
        &json,
    ]);
    r.unwrap_or_else(|e| panic!("{e}: {err}"));
    assert!(out.contains("parts: x_p (1028 samples)"), "{out}");
    assert!(out.contains("part z_a"), "{out}");
    assert!(out.contains("+-2000 deg/s range's 16.4"), "{out}");
    // The z_rot part's end hold, 0.38 s, is still but under the minimum duration: said.
    assert!(
        err.contains("1 hold was too short to use") && err.contains("0.38 s at"),
        "{err}"
    );
    let file = twelve_pos::io::read_calibration_json(&json).unwrap();
    assert_eq!(file.method, "faces");
    let reference: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(imucal("ferraris_reference_calibration.json")).unwrap(),
    )
    .unwrap();
    let m = |key: &str| nalgebra::Matrix3::from_fn(|i, j| reference[key][i][j].as_f64().unwrap());
    let b_ref = nalgebra::Vector3::from_fn(|i, _| reference["b_a"][i].as_f64().unwrap());
    let k_ref = m("K_a") * m("R_a") * 9.81;
    let ours = accel_model::ErrorModel::new(
        file.bias.into(),
        nalgebra::Matrix3::from_fn(|i, j| file.matrix[i][j]),
    )
    .unwrap();
    let theirs = accel_model::ErrorModel::new(b_ref, k_ref).unwrap();
    for i in 0..3 {
        let db = (ours.bias()[i] - b_ref[i]).abs();
        assert!(db < 1.5, "bias {i}: {} vs {}", ours.bias()[i], b_ref[i]);
        let rel = ours.decompose().scale[i] / theirs.decompose().scale[i] - 1.0;
        assert!(rel.abs() < 1e-3, "sensitivity {i}: {rel:+e}");
    }
    let gyro = file.provenance.gyro.as_ref().unwrap();
    assert_eq!(gyro.units, "counts");
    let k_g = m("K_g") * 180.0 / std::f64::consts::PI;
    for i in 0..3 {
        let rel = gyro.matrix[i][i].abs() / k_g[(i, i)] - 1.0;
        assert!(rel.abs() < 3e-3, "gyro scale {i}: {rel:+e}");
        let sheet = gyro.matrix[i][i].abs() / (16.4 * 180.0 / std::f64::consts::PI) - 1.0;
        assert!(
            sheet.abs() < 0.03,
            "gyro scale {i} against the datasheet: {sheet:+e}"
        );
    }
    assert_eq!(gyro.turns.len(), 3);
    for t in &gyro.turns {
        assert!((t.fitted_deg.abs() - 360.0).abs() < 0.5, "{t:?}");
    }
}

/// A turntable session (simulated record player, 33 1/3 and 45 rpm, gyroscope columns
/// only): each speed held out is predicted by the other within 0.1 % rms, and the output
/// says what a turntable cannot give.
#[test]
fn a_turntable_log_calibrates_the_gyroscope_alone() {
    let log = write("turntable.csv", "");
    let k = accel_cal::write_turntable_log(&log, 5).unwrap();
    let json = write("turntable.json", "");
    let (r, out, err) = run_captured(&[
        "--log",
        &log,
        "--turntable-rpm",
        "33.333333,45",
        "--output",
        &json,
    ]);
    r.unwrap_or_else(|e| panic!("{e}: {err}"));
    assert!(out.contains("30 spinning segments, 1 at rest"), "{out}");
    assert!(out.contains("not its frame"), "{out}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let held = v["held_out"].as_array().unwrap();
    assert_eq!(held.len(), 2);
    for h in held {
        assert!(h["rms_rel"].as_f64().unwrap() < 1e-3, "{h}");
    }
    let m = nalgebra::Matrix3::from_fn(|i, j| v["matrix"][i][j].as_f64().unwrap());
    let kk = |m: &nalgebra::Matrix3<f64>| m * m.transpose();
    assert!((kk(&m) - kk(&k)).norm() / kk(&k).norm() < 1e-3);
    // Without a log (the demo takes no speeds), and in counts without the sensitivity:
    // said, not guessed.
    let e = run_with(&["--turntable-rpm", "45"]).unwrap_err();
    assert!(e.contains("unexpected argument '--turntable-rpm'"), "{e}");
    let e = run_with(&[
        "--log",
        &log,
        "--turntable-rpm",
        "45",
        "--gyro-unit",
        "counts",
    ])
    .unwrap_err();
    assert!(e.contains("--gyro-counts-per-dps"), "{e}");
    // Exports of an accelerometer calibration there is none of: not offered, so refused.
    let params = write("turntable.params", "");
    let px4 = format!("px4={params}");
    let e = run_with(&["--log", &log, "--turntable-rpm", "45", "--export", &px4]).unwrap_err();
    assert!(e.contains("unexpected argument '--export'"), "{e}");
    // Speeds the table never turned at: said, with the count.
    let e = run_with(&["--log", &log, "--turntable-rpm", "100"]).unwrap_err();
    assert!(
        e.contains("30 constant-rate segments turn at none of the speeds"),
        "{e}"
    );
}

/// An output that is the input through a symbolic link (either way round) is refused
/// before any work, and the recording is left as it was.
#[cfg(unix)]
#[test]
fn an_output_linked_to_the_input_is_refused() {
    let data = write("linked_data.csv", "");
    accel_cal::write_consumer_log(&data, 3).unwrap();
    let before = std::fs::read(&data).unwrap();
    let link = data.replace("linked_data.csv", "linked_in.csv");
    let out_link = data.replace("linked_data.csv", "linked_out.json");
    for l in [&link, &out_link] {
        let _ = std::fs::remove_file(l);
        std::os::unix::fs::symlink(&data, l).unwrap();
    }
    let e = run_with(&["--log", &link, "--rate", "100", "--output", &data]).unwrap_err();
    assert!(e.contains("is also an input"), "{e}");
    let e = run_with(&["--log", &data, "--rate", "100", "--output", &out_link]).unwrap_err();
    assert!(e.contains("is also an input"), "{e}");
    assert_eq!(std::fs::read(&data).unwrap(), before);
}

/// A batch's output that is already a symbolic link (to a unit's recording) is refused for
/// that unit, and the recording is left as it was; the other units are written.
#[cfg(unix)]
#[test]
fn a_batch_output_linked_to_a_recording_is_refused() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("batch-link");
    let _ = std::fs::remove_dir_all(&dir);
    let (input, out) = (dir.join("in"), dir.join("out"));
    std::fs::create_dir_all(&input).unwrap();
    std::fs::create_dir_all(&out).unwrap();
    for (k, name) in ["a", "b"].iter().enumerate() {
        accel_cal::write_consumer_log(
            input.join(format!("{name}.csv")).to_str().unwrap(),
            k as u64 + 3,
        )
        .unwrap();
    }
    let rec = input.join("a.csv");
    let before = std::fs::read(&rec).unwrap();
    std::os::unix::fs::symlink(&rec, out.join("a.json")).unwrap();
    let (r, _, _) = run_captured(&[
        "--batch",
        input.to_str().unwrap(),
        "--output-dir",
        out.to_str().unwrap(),
        "--rate",
        "100",
    ]);
    assert!(r.unwrap_err().contains("1 of 2 units failed"));
    assert_eq!(std::fs::read(&rec).unwrap(), before);
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert!(summary.contains("is a symbolic link"), "{summary}");
    assert!(out.join("b.json").is_file());
}

/// Batch entries that cannot be read (a link to nothing, a link to itself, a directory
/// named like a recording) fail as units, listed in the summary and counted in the exit
/// code, instead of being left out of both.
#[test]
fn batch_entries_that_cannot_be_read_fail_as_units() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("batch-unreadable");
    let _ = std::fs::remove_dir_all(&dir);
    let (input, out) = (dir.join("in"), dir.join("out"));
    std::fs::create_dir_all(&input).unwrap();
    accel_cal::write_consumer_log(input.join("good.csv").to_str().unwrap(), 3).unwrap();
    std::os::unix::fs::symlink(dir.join("nowhere.csv"), input.join("gone.csv")).unwrap();
    std::os::unix::fs::symlink(input.join("loop.csv"), input.join("loop.csv")).unwrap();
    std::fs::create_dir_all(input.join("folder.csv")).unwrap();
    let (r, _, _) = run_captured(&[
        "--batch",
        input.to_str().unwrap(),
        "--output-dir",
        out.to_str().unwrap(),
        "--rate",
        "100",
        "--quiet",
    ]);
    let e = r.unwrap_err();
    assert!(e.contains("3 of 4 units failed"), "{e}");
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    for unit in ["gone", "loop", "folder"] {
        let row = summary
            .lines()
            .find(|l| l.starts_with(&format!("{unit},")))
            .unwrap_or_else(|| panic!("{unit} not in the summary:\n{summary}"));
        assert!(row.contains(",error,"), "{row}");
    }
    assert!(out.join("good.json").is_file());
}

/// A chamber sweep through the programs, as the issue's check runs it: fit on the first
/// cooling and the heating, correct the second cooling (no time column, `--rate`) with
/// `apply --thermal`; the autopilots' files hold their parameters; bad sweeps and other
/// units are refused.
#[test]
fn a_chamber_sweep_through_calibrate_and_apply() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("thermal-cli");
    std::fs::create_dir_all(&dir).unwrap();
    let p = |n: &str| dir.join(n).display().to_string();
    accel_cal::write_chamber_log(&p("full.csv"), 21, None).unwrap();
    accel_cal::write_chamber_log(&p("train.csv"), 21, Some(10_800.0)).unwrap();
    // The second cooling without its time column.
    let full = std::fs::read_to_string(p("full.csv")).unwrap();
    let mut test = String::from("ax,ay,az,gx,gy,gz,temp_c\n");
    for line in full.lines().skip(1) {
        let (t, rest) = line.split_once(',').unwrap();
        if t.parse::<f64>().unwrap() >= 10_800.0 {
            test.push_str(rest);
            test.push('\n');
        }
    }
    std::fs::write(p("test.csv"), &test).unwrap();
    let (r, out, _) = run_captured(&[
        "--thermal",
        &p("train.csv"),
        "--temperature-column",
        "temp_c",
        "--output",
        &p("th.json"),
        "--export",
        &format!("px4={}", p("tc.params")),
        "--export",
        &format!("ardupilot={}", p("tc.parm")),
        "--export",
        &format!("c-header={}", p("tc.h")),
        "--report",
        &p("th.svg"),
    ]);
    r.unwrap();
    assert!(
        out.contains("2 legs: cooling") && out.contains("held-out rms"),
        "{out}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("th.json")).unwrap()).unwrap();
    assert_eq!(json["kind"], "thermal");
    assert_eq!(json["accel_units"], "g");
    let px4 = std::fs::read_to_string(p("tc.params")).unwrap();
    for s in ["A", "G"] {
        for k in 0..4 {
            for axis in 0..3 {
                assert!(px4.contains(&format!("\tTC_{s}0_X{k}_{axis}\t")), "{px4}");
            }
        }
        for n in ["TREF", "TMIN", "TMAX"] {
            assert!(px4.contains(&format!("\tTC_{s}0_{n}\t")), "{px4}");
        }
    }
    let ap = std::fs::read_to_string(p("tc.parm")).unwrap();
    for n in ["ENABLE", "TMIN", "TMAX"] {
        assert!(ap.contains(&format!("INS_TCAL1_{n},")), "{ap}");
    }
    for s in ["ACC", "GYR"] {
        for k in 1..=3 {
            for a in ["X", "Y", "Z"] {
                assert!(ap.contains(&format!("INS_TCAL1_{s}{k}_{a},")), "{ap}");
            }
        }
    }
    let svg = std::fs::read_to_string(p("th.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("sensed temperature (degC)"));
    // The second cooling, corrected: the input's own columns, the z offset's minute means
    // flattened to a fraction of their raw spread.
    let corrected = apply(&[
        "--thermal",
        &p("th.json"),
        "--input",
        &p("test.csv"),
        "--rate",
        "10",
    ])
    .unwrap();
    let rows = |text: &str| -> Vec<Vec<f64>> {
        text.lines()
            .skip(1)
            .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
            .collect()
    };
    assert_eq!(corrected.lines().next(), test.lines().next());
    let (raw, fixed) = (rows(&test), rows(&corrected));
    assert_eq!(raw.len(), fixed.len());
    assert!(
        raw.iter().zip(&fixed).all(|(a, b)| a[6] == b[6]),
        "temperatures kept"
    );
    let minute_spread = |rows: &[Vec<f64>], c: usize| {
        let m: Vec<f64> = rows
            .chunks_exact(600)
            .map(|ch| ch.iter().map(|r| r[c]).sum::<f64>() / 600.0)
            .collect();
        let mean = m.iter().sum::<f64>() / m.len() as f64;
        (m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m.len() as f64).sqrt()
    };
    for c in [2, 4] {
        let (before, after) = (minute_spread(&raw, c), minute_spread(&fixed, c));
        assert!(
            after < 0.05 * before,
            "column {c}: {after:.2e} vs raw {before:.2e}"
        );
    }
    // With a calibration: the thermal correction first, then K^-1 (A - b).
    let cal = write(
        "identity.json",
        r#"{"bias":[0,0,0],"matrix":[[1,0,0],[0,1,0],[0,0,1]]}"#,
    );
    let both = apply(&[
        "--thermal",
        &p("th.json"),
        "--calibration",
        &cal,
        "--input",
        &p("test.csv"),
        "--rate",
        "10",
    ])
    .unwrap();
    assert!(
        both.starts_with("t,fx,fy,fz,roll_deg,pitch_deg\n"),
        "{}",
        &both[..80]
    );
    let fz: f64 = both
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(3)
        .unwrap()
        .parse()
        .unwrap();
    assert!((fz - fixed[0][2]).abs() < 1e-5, "{fz} vs {}", fixed[0][2]);
    // The same sensor in m/s^2 is another unit: refused.
    let mps2: String = std::iter::once(test.lines().next().unwrap().to_string() + "\n")
        .chain(raw.iter().map(|r| {
            let mut v = r.clone();
            v[..3].iter_mut().for_each(|x| *x *= 9.80665);
            v.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(",")
                + "\n"
        }))
        .collect();
    std::fs::write(p("mps2.csv"), mps2).unwrap();
    let e = apply(&[
        "--thermal",
        &p("th.json"),
        "--input",
        &p("mps2.csv"),
        "--rate",
        "10",
    ])
    .unwrap_err();
    assert!(e.contains("not the same units"), "{e}");
    // Too small a sweep, an export it cannot write.
    let short: String = full
        .lines()
        .take(3000)
        .map(|l| l.to_string() + "\n")
        .collect();
    std::fs::write(p("short.csv"), short).unwrap();
    let e = run_with(&["--thermal", &p("short.csv")]).unwrap_err();
    assert!(e.contains("at least 10 degC"), "{e}");
    let e = run_with(&["--thermal", &p("train.csv"), "--export", "imu-tk=x.calib"]).unwrap_err();
    assert!(e.contains("px4, ardupilot or c-header"), "{e}");
}

/// A detection window shorter than the detector's least (7 samples) is said, with the
/// width used, rather than widened silently.
#[test]
fn a_window_under_seven_samples_is_said() {
    let log = write("short-window.csv", "");
    accel_cal::write_consumer_log(&log, 4).unwrap();
    let (r, _, err) = run_captured(&[
        "--log", &log, "--rate", "100", "--window", "0.02", "--quiet",
    ]);
    r.unwrap_or_else(|e| panic!("{e}: {err}"));
    assert!(
        err.contains("--window 0.02 s is 2.0 samples at 100.0000 Hz")
            && err.contains("least window, 7 samples (0.070 s)"),
        "{err}"
    );
    let (r, _, err) = run_captured(&[
        "--log", &log, "--rate", "100", "--window", "0.25", "--quiet",
    ]);
    r.unwrap();
    assert!(!err.contains("least window"), "{err}");
}
