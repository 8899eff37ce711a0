//! Readers: bad input gives typed errors naming line and column; arbitrary bytes never
//! panic; JSON round trip.

use nalgebra::Vector3;
use proptest::prelude::*;
use twelve_pos::hint::Hint;
use twelve_pos::{
    Calibration, Error, FileError, Level, PositionTable, io,
    solver::{Ferraris, LeastSquares, Solver},
};

fn static_err(text: &str, positions: usize) -> Error {
    io::parse_static_csv(text.as_bytes(), "s.csv", positions).unwrap_err()
}

fn csv_at(e: &Error) -> (u64, usize) {
    csv_at_named(e, "s.csv")
}

#[test]
fn static_csv_errors_name_line_and_column() {
    let head = "position,ax,ay,az\n";
    assert_eq!(
        csv_at(&static_err(&format!("{head}1,0,0,1\n2,0,NaN,1\n"), 2)),
        (3, 3)
    );
    assert_eq!(
        csv_at(&static_err(&format!("{head}1,0,0,1\n2,0,0,inf\n"), 2)),
        (3, 4)
    );
    assert_eq!(
        csv_at(&static_err(&format!("{head}1,0,0,1\n2,zero,0,1\n"), 2)),
        (3, 2)
    );
    assert_eq!(
        csv_at(&static_err(&format!("{head}1,0,0,1\n13,0,0,1\n"), 12)),
        (3, 1)
    );
    assert_eq!(csv_at(&static_err(&format!("{head}0,0,0,1\n"), 12)), (2, 1));
    assert_eq!(csv_at(&static_err(&format!("{head}1,0,0\n"), 1)), (2, 4));
    assert_eq!(csv_at(&static_err("pos,x,y,z\n1,0,0,1\n", 1)), (1, 1));
    assert_eq!(csv_at(&static_err("", 1)), (1, 0));
    let e = static_err(&format!("{head}1,0,0,1\n3,0,0,1\n"), 3);
    assert!(
        matches!(&e, Error::File(FileError::MissingPosition { path, position: 2, expected: 3 }) if path.as_os_str() == "s.csv"),
        "{e:?}"
    );
    assert!(e.to_string().contains("position 2 of 3"));
    // Comments, padding and upper-case headers are accepted.
    let ok = io::parse_static_csv(
        " Position , AX,ay,az\n# note\n1, 1.5 ,2,3\n".as_bytes(),
        "s.csv",
        1,
    )
    .unwrap();
    assert_eq!(ok[0][0], Vector3::new(1.5, 2.0, 3.0));
}

#[test]
fn position_and_log_csv_errors() {
    let t = io::parse_positions_csv("position,fx,fy,fz\n2,0,0,1\n1,1,0,0\n".as_bytes(), "p.csv")
        .unwrap();
    assert_eq!(t.forces()[0], Vector3::x());
    for bad in [
        "position,fx,fy,fz\n1,0,0,1\n1,1,0,0\n",
        "position,fx,fy,fz\n1,0,0,1\n3,1,0,0\n",
        "position,fx,fy,fz\n1,0,0,0\n",
        "position,fx,fy,fz\n",
    ] {
        assert!(
            matches!(
                io::parse_positions_csv(bad.as_bytes(), "p.csv"),
                Err(Error::File(FileError::Csv { .. }))
            ),
            "{bad}"
        );
    }
    let log = io::parse_log_csv("t,ax,ay,az\n0.0,1,2,3\n0.02,1,2,3\n".as_bytes(), "l.csv").unwrap();
    assert_eq!(log.t.len(), 2);
    let e =
        io::parse_log_csv("t,ax,ay,az\n0.0,1,2,3\n0.0,1,2,3\n".as_bytes(), "l.csv").unwrap_err();
    assert!(
        matches!(
            e,
            Error::File(FileError::Csv {
                line: 3,
                column: 1,
                ..
            })
        ),
        "{e}"
    );
}

#[test]
fn missing_file_is_an_io_error() {
    assert!(matches!(
        io::read_static_csv("/nonexistent/x.csv", 12),
        Err(Error::File(FileError::Io { .. }))
    ));
}

#[test]
fn calibration_json_round_trip() {
    let lv: Vec<Level> = PositionTable::classic_six()
        .forces()
        .iter()
        .map(|f| {
            Level::from_mean(
                Some(*f),
                f * 1.01 + Vector3::repeat(0.02),
                Vector3::repeat(1e-3),
                10,
            )
        })
        .collect();
    let cal: Calibration = Ferraris.solve(&lv).unwrap();
    let file = cal.to_file();
    let text = serde_json::to_string(&file).unwrap();
    let back = io::parse_calibration_json(&text, "c.json").unwrap();
    assert_eq!(back, file);
    assert_eq!(back.model().unwrap(), cal.model);
    // Noise-free least squares (chi-square 0/0) must still write valid, readable JSON.
    let twelve: Vec<Level> = PositionTable::paper_twelve()
        .forces()
        .iter()
        .map(|f| Level::from_mean(Some(*f), f * 2.0, Vector3::zeros(), 10))
        .collect();
    let ls = LeastSquares::default().solve(&twelve).unwrap().to_file();
    let text = serde_json::to_string(&ls).unwrap();
    assert_eq!(io::parse_calibration_json(&text, "ls.json").unwrap(), ls);
    let err = io::parse_calibration_json("{\"bias\": [1, 2]}", "c.json").unwrap_err();
    assert!(
        matches!(err, Error::File(FileError::Json { line: 1, .. })),
        "{err}"
    );
    let singular = r#"{"bias":[0,0,0],"matrix":[[1,0,0],[0,1,0],[0,0,0]]}"#;
    assert!(
        io::parse_calibration_json(singular, "c.json")
            .unwrap()
            .model()
            .is_err()
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn readers_never_panic_on_csv_like_lines(
        header in prop::sample::select(vec!["position,ax,ay,az", "position,fx,fy,fz", "t,ax,ay,az", "a,b"]),
        lines in prop::collection::vec(
            prop::collection::vec(
                prop::sample::select(vec!["1", "12", "0", "-3", "1e309", "NaN", "inf", "", " 2.5 ", "x", "\"q\"", "99999999999999999999"]),
                0..6,
            ),
            0..12,
        ),
    ) {
        let mut text = String::from(header);
        for l in &lines {
            text.push('\n');
            text.push_str(&l.join(","));
        }
        for r in [
            io::parse_static_csv(text.as_bytes(), "fuzz", 12).map(|_| ()),
            io::parse_positions_csv(text.as_bytes(), "fuzz").map(|_| ()),
            io::parse_log_csv(text.as_bytes(), "fuzz").map(|_| ()),
        ] {
            if let Err(e) = r {
                prop_assert!(!e.to_string().is_empty());
            }
        }
    }
}

#[test]
fn log_reader_errors_name_line_and_column() {
    use twelve_pos::io::{LogFormat, parse_log};
    let f = LogFormat::default();
    // A short row: line 4, the first missing cell.
    let e = parse_log(
        "x: 1\nt,ax,ay,az\n0,1,2,3\n0.01,1,2\n".as_bytes(),
        "l.csv",
        &f,
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("l.csv:4:4:"), "{e}");
    // A bad cell names its column by position and name.
    let e = parse_log("t;ax;ay;az\n0;1;x;3\n".as_bytes(), "l.csv", &f).unwrap_err();
    assert_eq!(
        e.to_string(),
        "l.csv:2:3: expected a number for ay, found 'x'"
    );
    // No header with the named columns, but a header-like line: say which. Bare x, y, z
    // (any sensor's file may use them) are not taken for the accelerometer.
    let e = parse_log("time,x,y,z\n0,1,2,3\n".as_bytes(), "l.csv", &f).unwrap_err();
    assert!(
        e.hints() == [Hint::NameColumns]
            && e.to_string()
                .starts_with("l.csv:1: the header 'time,x,y,z'"),
        "{e}"
    );
    // Times that cannot place the samples name the way out: a repeated stamp (whole
    // milliseconds at 1 kHz), a time that goes back, a clock time instead of seconds.
    let times = [
        (
            "time_ms,ax,ay,az\n0,1,2,3\n1,1,2,3\n1,1,2,3\n",
            "l.csv:4:1: time 0.001 s repeats",
            Hint::TimesFromRate,
        ),
        (
            "t,ax,ay,az\n0,1,2,3\n1,1,2,3\n0.5,1,2,3\n",
            "l.csv:4:1: time 0.5 s does not increase",
            Hint::TimesFromRate,
        ),
        (
            "time,ax,ay,az\n2024-01-01 12:00:00.000,0,0,1\n",
            "l.csv:2:1: the time column holds a clock time",
            Hint::TimesFromRate,
        ),
    ];
    for (text, start, advice) in times {
        let e = parse_log(text.as_bytes(), "l.csv", &f).unwrap_err();
        assert!(
            e.to_string().starts_with(start) && e.hints().contains(&advice),
            "{e}"
        );
    }
    // No time column and no rate.
    let e = parse_log("ax,ay,az\n1,2,3\n".as_bytes(), "l.csv", &f).unwrap_err();
    assert!(e.hints().contains(&Hint::GiveRate), "{e}");
    // Three numbers per line without a rate.
    let e = parse_log("1 2 3\n".as_bytes(), "l.csv", &f).unwrap_err();
    assert!(
        e.to_string().contains("'ax ay az' and the sampling rate")
            && e.hints() == [Hint::ColumnsByPosition],
        "{e}"
    );
    // Microseconds read as seconds.
    let e = parse_log(
        "t,ax,ay,az\n0,1,2,3\n10000,1,2,3\n20000,1,2,3\n".as_bytes(),
        "l.csv",
        &f,
    )
    .unwrap_err();
    assert!(e.hints().contains(&Hint::TimeUnit("us")), "{e}");
    // Nanoseconds (an Android log's boot-time stamps) read as seconds, then as ns.
    let ns = "t,ax,ay,az\n81234567890123,1,2,3\n81234577890123,1,2,3\n81234587890123,1,2,3\n";
    let e = parse_log(ns.as_bytes(), "l.csv", &f).unwrap_err();
    assert!(e.hints().contains(&Hint::TimeUnit("ns")), "{e}");
    let ok = parse_log(
        ns.as_bytes(),
        "l.csv",
        &f.clone().with_time_unit(io::TimeUnit::Nanoseconds),
    )
    .unwrap();
    assert!((ok.t[2] - ok.t[0] - 0.02).abs() < 1e-9, "{:?}", ok.t);
    // A time column found by a name that carries its unit, which then sets the unit
    // (phyphox: "Time (s)"), unless a unit is given.
    let acc = LogFormat::default().with_columns(["acc x", "acc y", "acc z"]);
    let ms = acc.clone().with_time_unit(io::TimeUnit::Milliseconds);
    for (header, step, fmt) in [
        ("\"Time (s)\"", 0.01, &acc),
        ("time_ms", 10.0, &acc),
        ("Timestamp [us]", 1e4, &acc),
        ("time (\u{3bc}s)", 1e4, &acc),
        ("t-ns", 1e7, &acc),
        ("\"Time (s)\"", 10.0, &ms),
    ] {
        let text = format!(
            "{header},Acc X,Acc Y,Acc Z\n0,1,2,3\n{step},1,2,3\n{},1,2,3\n",
            2.0 * step
        );
        let r = parse_log(text.as_bytes(), "l.csv", fmt);
        assert!(
            (r.as_ref().unwrap().t[1] - 0.01).abs() < 1e-12,
            "{header}: {r:?}"
        );
    }
    // A time column left unused (arrival times): times from the rate, which is then needed.
    let text = "t,ax,ay,az\n0.5,1,2,3\n0.5001,1,2,3\n0.6,1,2,3\n";
    let none = f.clone().without_time_column();
    let ok = parse_log(
        text.as_bytes(),
        "l.csv",
        &none.clone().with_rate(100.0).unwrap(),
    )
    .unwrap();
    assert_eq!(ok.t, vec![0.0, 0.01, 0.02]);
    let e = parse_log(text.as_bytes(), "l.csv", &none).unwrap_err();
    assert_eq!(e.hints(), [Hint::GiveRate], "{e}");
    let e = parse_log("1 2 3\n1 2 3\n".as_bytes(), "l.csv", &none).unwrap_err();
    assert_eq!(e.hints(), [Hint::GiveRate], "{e}");
    // A unit the reader does not know is not a time column.
    let e = parse_log("time (h),ax,ay,az\n0,1,2,3\n".as_bytes(), "l.csv", &f).unwrap_err();
    assert!(e.to_string().contains("no time column"), "{e}");
    // A UTF-8 byte-order mark and a decimal comma with semicolons are accepted.
    let ok = parse_log(
        "\u{feff}t;ax;ay;az\n0;0,5;0;1\n0,01;0,5;0;1\n".as_bytes(),
        "l.csv",
        &f,
    )
    .unwrap();
    assert_eq!(ok.samples[1].x, 0.5);
    assert_eq!(ok.t[1], 0.01);
}

/// The MPU-9150 logs as recorded (`ax ay az wx wy wz`, no header, no time column, 100 Hz):
/// a rate means there is no time column, and columns can be named by 1-based position.
#[test]
fn headerless_logs_with_a_rate_and_positional_columns() {
    let text = "-8.42090 0.06710 5.24511 0.03515 0.00213 0.04155\n\
                -8.47839 -0.01432 5.18763 0.03089 0.00107 0.02983\n\
                -8.37774 -0.04787 5.04391 0.02876 -0.00426 0.02663\n";
    let rate = io::LogFormat::default().with_rate(100.0).unwrap();
    let log = io::parse_log(text.as_bytes(), "imu0.log", &rate).unwrap();
    assert_eq!(log.t, vec![0.0, 0.01, 0.02]);
    assert_eq!(log.samples[1], Vector3::new(-8.47839, -0.01432, 5.18763));
    // The gyroscope columns as if they were the accelerometer's, by position.
    let fmt = rate.clone().with_columns(["4", "5", "6"]);
    let log = io::parse_log(text.as_bytes(), "imu0.log", &fmt).unwrap();
    assert_eq!(log.samples[2], Vector3::new(0.02876, -0.00426, 0.02663));
    // Without a rate the first column is time (imu_tk's layout) ...
    let imu_tk = "0.00 0 0 1\n0.01 0 0 1\n";
    let log = io::parse_log_csv(imu_tk.as_bytes(), "t.txt").unwrap();
    assert_eq!((log.t[1], log.samples[1].z), (0.01, 1.0));
    // ... and a time column named by position wins over the rate.
    let fmt = rate.with_time_column("1").with_columns(["2", "3", "4"]);
    let log = io::parse_log(imu_tk.as_bytes(), "t.txt", &fmt).unwrap();
    assert_eq!(log.t, vec![0.0, 0.01]);
    // Positions beyond the row, and names where no header can hold them, are errors.
    let far = io::LogFormat::default()
        .with_rate(100.0)
        .unwrap()
        .with_columns(["5", "6", "7"]);
    let e = io::parse_log(text.as_bytes(), "imu0.log", &far).unwrap_err();
    assert!(
        e.to_string()
            .contains("found 6 numbers, the layout needs 7"),
        "{e}"
    );
    let named = io::LogFormat::default().with_columns(["acc_x", "acc_y", "acc_z"]);
    let e = io::parse_log(text.as_bytes(), "imu0.log", &named).unwrap_err();
    assert!(e.to_string().contains("1-based position"), "{e}");
}

/// Non-UTF-8 bytes: a Latin-1 degree sign in a logger's preamble is read past; in a
/// sample it is a cell that is not a number, named by line and column (it used to make
/// the whole file unreadable: "stream did not contain valid UTF-8").
#[test]
fn latin1_bytes_are_read_past_or_named() {
    let mut ok = b"logger v1, 21\xb0C\nt,ax,ay,az\n".to_vec();
    ok.extend_from_slice(b"0,0,0,1\n0.01,0,0,1\n");
    let log = io::parse_log(&ok[..], "l.csv", &io::LogFormat::default()).unwrap();
    assert_eq!(log.samples.len(), 2);
    let bad = b"t,ax,ay,az\n0,0,0,1\n0.01,0,0\xb0,1\n";
    let e = io::parse_log(&bad[..], "l.csv", &io::LogFormat::default()).unwrap_err();
    assert_eq!(csv_at_named(&e, "l.csv"), (3, 3), "{e}");
}

/// The line and column of a CSV error from `path`.
fn csv_at_named(e: &Error, path: &str) -> (u64, usize) {
    match e {
        Error::File(FileError::Csv {
            line,
            column,
            path: p,
            ..
        }) => {
            assert_eq!(p, std::path::Path::new(path));
            (*line, *column)
        }
        other => panic!("expected a CSV error, got {other:?}"),
    }
}

/// Input that is not text stops at its line and column after at most one line's worth
/// of bytes: a NUL byte (binary, UTF-16) or a line without an end (`/dev/zero`). An
/// endless reader proves the bound: the readers would never return without it.
#[test]
fn binary_and_endless_input_is_refused_at_its_line() {
    let log = "t,ax,ay,az\n0,0,0,1\n0.01,0,\0,1\n";
    let e = io::parse_log_csv(log.as_bytes(), "b.csv").unwrap_err();
    assert_eq!(csv_at_named(&e, "b.csv"), (3, 8), "{e}");
    let e =
        io::parse_static_csv("position,ax,ay,az\n1,0,\0,1\n".as_bytes(), "s.csv", 1).unwrap_err();
    assert_eq!(csv_at(&e), (2, 5), "{e}");
    // An endless line of digits: no NUL, so only the length bound can stop it.
    let endless = std::io::repeat(b'1');
    let e = io::parse_log_csv(endless, "zero").unwrap_err();
    assert_eq!(csv_at_named(&e, "zero"), (1, io::MAX_LINE_BYTES + 1), "{e}");
    let e = io::parse_static_csv(std::io::repeat(b'1'), "s.csv", 1).unwrap_err();
    assert_eq!(csv_at(&e), (1, io::MAX_LINE_BYTES + 1), "{e}");
    // Text right at the bound passes.
    let mut text = String::new();
    let line = "1".repeat(io::MAX_LINE_BYTES) + "\n";
    std::io::Read::read_to_string(&mut io::TextReader::new(line.as_bytes()), &mut text).unwrap();
    assert_eq!(text.len(), io::MAX_LINE_BYTES + 1);
}

/// Logs as other tools write them: the accelerometer (and gyroscope) columns found by
/// their usual names, gravity-free channels never taken for the accelerometer, two
/// candidate sets refused, `//` and `%` preambles skipped; the layout says what was read.
#[test]
fn usual_column_names_of_other_tools() {
    use twelve_pos::io::{LogFormat, Sensor, parse_log_with_layout};
    let f = LogFormat::default();
    let read = |text: &str| parse_log_with_layout(text.as_bytes(), "l.csv", &f);
    let cases = [
        // phyphox "Acceleration with g".
        (
            "\"Time (s)\",\"Acceleration x (m/s^2)\",\"Acceleration y (m/s^2)\",\"Acceleration z (m/s^2)\"\n0,1,2,3\n0.01,1,2,3\n",
            [
                "Acceleration x (m/s^2)",
                "Acceleration y (m/s^2)",
                "Acceleration z (m/s^2)",
            ],
            Some("Time (s)"),
        ),
        // Xsens MT Manager: `//` preamble, tabs; the gravity-free FreeAcc_X is not taken.
        (
            "// General information:\n//  MT Manager version: 2022.0.0\nt\tFreeAcc_X\tFreeAcc_Y\tFreeAcc_Z\tAcc_X\tAcc_Y\tAcc_Z\n0\t0\t0\t0\t1\t2\t3\n0.01\t0\t0\t0\t1\t2\t3\n",
            ["Acc_X", "Acc_Y", "Acc_Z"],
            Some("t"),
        ),
        // Units after the axis, a MATLAB comment, linear acceleration beside.
        (
            "% logger\ntimestamp,lin_acc_x,lin_acc_y,lin_acc_z,accel_x_mg,accel_y_mg,accel_z_mg\n0,0,0,0,1,2,3\n0.01,0,0,0,1,2,3\n",
            ["accel_x_mg", "accel_y_mg", "accel_z_mg"],
            Some("timestamp"),
        ),
        // SensorLog (iOS); its user acceleration is not taken.
        (
            "loggingTime,motionUserAccelerationX(G),motionUserAccelerationY(G),motionUserAccelerationZ(G),accelerometerAccelerationX(G),accelerometerAccelerationY(G),accelerometerAccelerationZ(G)\n0,0,0,0,1,2,3\n",
            [
                "accelerometerAccelerationX(G)",
                "accelerometerAccelerationY(G)",
                "accelerometerAccelerationZ(G)",
            ],
            // Its `loggingTime` is a clock time: read with a rate.
            None,
        ),
    ];
    let rate = f.clone().with_rate(100.0).unwrap();
    for (text, want, time) in cases {
        let (log, layout) = match time {
            Some(_) => read(text).unwrap(),
            None => {
                let e = read(text).unwrap_err();
                assert!(e.to_string().contains("no time column"), "{e}");
                parse_log_with_layout(text.as_bytes(), "l.csv", &rate).unwrap()
            }
        };
        assert_eq!(layout.columns, want, "{text}");
        assert_eq!(
            layout.time.as_ref().map(|(n, _)| n.as_str()),
            time,
            "{text}"
        );
        assert!(layout.by_usual_name);
        assert_eq!(
            log.samples[0],
            nalgebra::Vector3::new(1.0, 2.0, 3.0),
            "{text}"
        );
    }
    // phyphox's tab export with decimal commas: names with spaces, split at tabs only.
    let tab = "\"Time (s)\"\t\"Acceleration x (m/s^2)\"\t\"Acceleration y (m/s^2)\"\t\"Acceleration z (m/s^2)\"\n0,00\t1,5\t2\t3\n0,01\t1,5\t2\t3\n";
    let (log, layout) = read(tab).unwrap();
    assert_eq!(layout.columns[0], "Acceleration x (m/s^2)");
    assert_eq!((log.t[1], log.samples[0].x), (0.01, 1.5));
    // An Xsens MT Manager export as written: its time column is SampleTimeFine, in
    // ticks of a 10 kHz clock.
    let xsens = "// General information:\n//  MT Manager version: 2022.0.0\nPacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n1\t1000000\t0\t0\t9.81\t0\t0\t0\n2\t1000100\t0\t0\t9.81\t0\t0\t0\n";
    let (log, layout) = read(xsens).unwrap();
    assert!((log.t[1] - log.t[0] - 0.01).abs() < 1e-12, "{:?}", log.t);
    assert_eq!(
        layout.to_string(),
        "columns: Acc_X, Acc_Y, Acc_Z (found by their usual names); time: SampleTimeFine in 100 us ticks"
    );
    // ax, ay, az beside other usual names: two sets, refused naming both (issue 40:
    // one taken silently was a wrong result).
    let e = read("t,acc_x,acc_y,acc_z,ax,ay,az\n0,0,0,0,1,2,3\n").unwrap_err();
    assert!(
        e.to_string().contains("ax,ay,az and acc_x,acc_y,acc_z"),
        "{e}"
    );
    // A name written twice (compared without case): refused, naming the columns.
    let e = read("t,acc_x,acc_y,acc_z,Acc_X\n0,0,0,1,0\n").unwrap_err();
    assert!(
        e.to_string().contains("'acc_x' twice (columns 2 and 5"),
        "{e}"
    );
    // Two sets: refused, naming both.
    let e = read("t,acc_x,acc_y,acc_z,accel_x,accel_y,accel_z\n0,1,2,3,1,2,3\n").unwrap_err();
    assert!(
        e.to_string()
            .contains("acc_x,acc_y,acc_z and accel_x,accel_y,accel_z")
            && e.hints() == [Hint::NameColumns],
        "{e}"
    );
    // Named columns are read as named, not by usual names.
    let named = f.clone().with_columns(["accel_x", "accel_y", "accel_z"]);
    let text = "t,acc_x,acc_y,acc_z,accel_x,accel_y,accel_z\n0,1,2,3,4,5,6\n";
    let (log, layout) = parse_log_with_layout(text.as_bytes(), "l.csv", &named).unwrap();
    assert_eq!((log.samples[0].x, layout.by_usual_name), (4.0, false));
    // The gyroscope by its usual names, with the accelerometer's time settings.
    let gyro = f.clone().with_usual_columns(Sensor::Gyroscope);
    let text = "t,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n0,1,2,3,0.1,0.2,0.3\n";
    let (log, layout) = parse_log_with_layout(text.as_bytes(), "l.csv", &gyro).unwrap();
    assert_eq!(layout.columns, ["Gyr_X", "Gyr_Y", "Gyr_Z"]);
    assert_eq!(log.samples[0].z, 0.3);
    // Without a header the gyroscope cannot be found by name.
    let e = parse_log_with_layout("0 1 2 3 4 5 6\n".as_bytes(), "l.csv", &gyro).unwrap_err();
    assert_eq!(e.hints(), [Hint::GyroColumnsByPosition], "{e}");
    // The layout says what was read, also without a header.
    let (_, layout) = parse_log_with_layout("0 1 2 3\n".as_bytes(), "l.csv", &f).unwrap();
    assert_eq!(
        layout.to_string(),
        "columns: column 2, column 3, column 4; time: column 1 in s"
    );
}

/// A UTF-16 file with its byte-order mark (Windows PowerShell's `>` writes UTF-16LE) reads
/// as the same text in UTF-8, little- or big-endian, for logs and static samples; without
/// the mark it is refused at its first NUL byte with advice.
#[test]
fn utf16_with_a_byte_order_mark_reads_as_utf8() {
    use twelve_pos::io::{LogFormat, parse_log};
    let log = "# logger\r\nt,acc_x,acc_y,acc_z\r\n0,1,2,3\r\n0.01,1.5,2,3\r\n";
    let want = parse_log(log.as_bytes(), "l.csv", &LogFormat::default()).unwrap();
    let le: Vec<u8> = [0xFF, 0xFE]
        .into_iter()
        .chain(log.encode_utf16().flat_map(u16::to_le_bytes))
        .collect();
    let be: Vec<u8> = [0xFE, 0xFF]
        .into_iter()
        .chain(log.encode_utf16().flat_map(u16::to_be_bytes))
        .collect();
    for bytes in [&le, &be] {
        let got = parse_log(bytes.as_slice(), "l.csv", &LogFormat::default()).unwrap();
        assert_eq!(got, want);
    }
    let stat = "position,ax,ay,az\n1,0,0,1\n2,0,0,-1\n";
    let le: Vec<u8> = [0xFF, 0xFE]
        .into_iter()
        .chain(stat.encode_utf16().flat_map(u16::to_le_bytes))
        .collect();
    let got = io::parse_static_by_number(le.as_slice(), "s.csv").unwrap();
    assert_eq!(
        got,
        io::parse_static_by_number(stat.as_bytes(), "s.csv").unwrap()
    );
    // No mark: the NUL byte of the first character, with advice.
    let bare: Vec<u8> = log.encode_utf16().flat_map(u16::to_le_bytes).collect();
    let e = parse_log(bare.as_slice(), "l.csv", &LogFormat::default()).unwrap_err();
    assert!(e.to_string().contains("UTF-16"), "{e}");
}

/// A default time column of clock times is left unused when a rate is given (the rate
/// times the log); named, it is still refused, with what to do.
#[test]
fn a_rate_times_a_log_whose_time_column_is_a_clock() {
    use twelve_pos::io::{LogFormat, parse_log_with_layout};
    let text = "timestamp,ax,ay,az\n2024-01-01 12:00:00.00,0,0,1\n2024-01-01 12:00:00.01,0,0,1\n";
    let rate = LogFormat::default().with_rate(100.0).unwrap();
    let (log, layout) = parse_log_with_layout(text.as_bytes(), "l.csv", &rate).unwrap();
    assert_eq!(log.t, vec![0.0, 0.01]);
    assert_eq!(layout.time, None);
    let e = parse_log_with_layout(text.as_bytes(), "l.csv", &LogFormat::default()).unwrap_err();
    assert!(e.to_string().contains("holds a clock time"), "{e}");
    let named = rate.with_time_column("timestamp");
    let e = parse_log_with_layout(text.as_bytes(), "l.csv", &named).unwrap_err();
    assert!(e.to_string().contains("holds a clock time"), "{e}");
}

/// Line ends: `\r` alone (classic Mac) reads as lines, as `\n` and `\r\n` do, also when
/// a `\r\n` is split between two reads (a reader that gives one byte at a time); a bad
/// cell is named at its line.
#[test]
fn carriage_returns_alone_end_lines() {
    use std::io::Read;
    use twelve_pos::io::{LogFormat, parse_log};
    struct OneByte<'a>(&'a [u8]);
    impl Read for OneByte<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let Some((&b, rest)) = self.0.split_first() else {
                return Ok(0);
            };
            buf[0] = b;
            self.0 = rest;
            Ok(1)
        }
    }
    let unix = "t,ax,ay,az\n0,0,0,1\n0.01,0,0,1\n0.02,0,0,1\n";
    let want = parse_log(unix.as_bytes(), "u.csv", &LogFormat::default()).unwrap();
    for ending in ["\r", "\r\n"] {
        let text = unix.replace('\n', ending);
        let log = parse_log(text.as_bytes(), "l.csv", &LogFormat::default()).unwrap();
        assert_eq!(log.t, want.t, "{ending:?}");
        let log = parse_log(OneByte(text.as_bytes()), "l.csv", &LogFormat::default()).unwrap();
        assert_eq!(log.t, want.t, "{ending:?} one byte at a time");
    }
    let bad = "t,ax,ay,az\r0,0,0,1\r0.01,0,x,1\r";
    let e = parse_log(bad.as_bytes(), "l.csv", &LogFormat::default()).unwrap_err();
    assert!(e.to_string().starts_with("l.csv:3:3:"), "{e}");
}

/// A JSON file on one line longer than a log's line limit (a minified calibration with
/// many intervals) is read; a log with such a line is still refused, at its line.
#[test]
fn a_one_line_json_over_a_log_lines_limit_is_read() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("one-line-json");
    std::fs::create_dir_all(&dir).unwrap();
    let interval = r#"{"mean": [0.01, -0.02, 1.0], "samples": 200, "t_end": 3.0, "t_start": 1.0}"#;
    let n = io::MAX_LINE_BYTES / interval.len() + 10;
    let json = format!(
        r#"{{"bias": [0, 0, 0], "matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "intervals": [{}]}}"#,
        vec![interval; n].join(",")
    );
    assert!(json.len() > io::MAX_LINE_BYTES && !json.contains('\n'));
    let path = dir.join("minified.json");
    std::fs::write(&path, &json).unwrap();
    let file = io::read_calibration_json(&path).unwrap();
    assert_eq!(file.provenance.intervals.map(|v| v.len()), Some(n));
    let log = dir.join("long-line.csv");
    std::fs::write(
        &log,
        format!("t,ax,ay,az\n{}\n", "1".repeat(io::MAX_LINE_BYTES + 1)),
    )
    .unwrap();
    let e = io::read_log(&log, &io::LogFormat::default()).unwrap_err();
    assert!(e.to_string().contains("longer than"), "{e}");
}

/// Counts exported with dot thousands separators and `;` between cells (`16.384` beside
/// `512`) are refused naming a grouped cell; the same layout with decimals in g, and a
/// comma-separated file of decimals, read as before.
#[test]
fn dot_thousands_separators_are_refused_not_read_as_decimals() {
    let rows = |cells: &[[&str; 3]]| {
        let mut text = String::from("t;ax;ay;az\n");
        for (k, c) in cells.iter().enumerate() {
            text.push_str(&format!("{};{};{};{}\n", k, c[0], c[1], c[2]));
        }
        text
    };
    let grouped = rows(&[
        ["512", "-23", "16.384"],
        ["498", "-1.024", "16.402"],
        ["-7", "3", "15.998"],
    ]);
    let e = io::parse_log(grouped.as_bytes(), "eu.csv", &io::LogFormat::default()).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("thousands separators") && text.contains("'-1.024'"),
        "{text}"
    );
    assert_eq!(csv_at_named(&e, "eu.csv"), (3, 3));
    let decimals = rows(&[
        ["0.012", "-0.023", "1.002"],
        ["0.011", "-0.024", "0.998"],
        ["0.01", "1", "1.001"],
    ]);
    let log = io::parse_log(decimals.as_bytes(), "g.csv", &io::LogFormat::default()).unwrap();
    assert_eq!(log.samples[1].z, 0.998);
    let comma = "t,ax,ay,az\n0,512,-23,16.384\n1,498,-1.024,16.402\n";
    assert!(io::parse_log(comma.as_bytes(), "c.csv", &io::LogFormat::default()).is_ok());
}
