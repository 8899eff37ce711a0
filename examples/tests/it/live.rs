//! `calibrate --live` as a user runs it: the example binary on a paced pipe, in a
//! pseudo-terminal, interrupted by a signal, and fed garbage. (The binary is built by
//! `cargo test` with the package's examples.)

use std::{
    io::{BufRead, BufReader, Write},
    path::PathBuf,
    process::{Command, Stdio},
    time::{Duration, Instant},
};

fn binary() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_accel-cal"))
}

fn tmp(name: &str) -> String {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("live");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name).display().to_string()
}

/// `accel-cal log` in-process on the same file: the reference result.
fn log_result(log: &str) -> twelve_pos::CalibrationFile {
    let out = tmp(&format!("{}.log.json", log.len()));
    let args = accel_cal::cli::calibration(["accel-cal", "log", log, "--output", &out, "--quiet"])
        .unwrap();
    accel_cal::calibrate::run(&args).unwrap();
    twelve_pos::io::read_calibration_json(&out).unwrap()
}

/// The binary reading the live stream from a pipe, run to the end of input
/// (`--target-mg 0`), writing `out`; `extra` adds options.
fn spawn_live(out: &str, extra: &[&str]) -> std::process::Child {
    Command::new(binary())
        .args(["live", "-", "--target-mg", "0", "--output", out])
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn same(a: &twelve_pos::CalibrationFile, b: &twelve_pos::CalibrationFile) {
    assert_eq!(a.bias, b.bias, "bias to the last digit");
    assert_eq!(a.matrix, b.matrix, "matrix to the last digit");
    assert_eq!(a.provenance.intervals, b.provenance.intervals);
}

#[test]
fn a_paced_pipe_gives_the_log_result_to_the_last_digit() {
    let log = tmp("paced.csv");
    accel_cal::write_log_csv(&log, 12, 11).unwrap();
    let reference = log_result(&log);
    let out = tmp("paced.json");
    let mut child = spawn_live(&out, &[]);
    let mut stdin = child.stdin.take().unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    // 10x real time: the log is 100 Hz, so 1000 lines per second, in bursts of 20.
    let start = Instant::now();
    for (k, chunk) in text.lines().collect::<Vec<_>>().chunks(20).enumerate() {
        for line in chunk {
            writeln!(stdin, "{line}").unwrap();
        }
        stdin.flush().unwrap();
        let due = start + Duration::from_millis(20 * (k as u64 + 1));
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    drop(stdin);
    let output = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{err}");
    assert!(err.contains("session ended: end of input"), "{err}");
    assert!(err.contains("pose 12:"), "{err}");
    let live = twelve_pos::io::read_calibration_json(&out).unwrap();
    same(&reference, &live);
    assert_eq!(live.provenance.stop.as_deref(), Some("end of input"));
}

#[test]
fn in_a_terminal_the_status_shows_poses_and_the_next_direction() {
    let log = tmp("tty.csv");
    accel_cal::write_log_csv(&log, 8, 12).unwrap();
    let out = tmp("tty.json");
    // script(1) runs the program on a pseudo-terminal; the file is followed like a
    // growing file and the session ends on the 0.5 s stall after its end.
    let cmd = format!(
        "{} live {log} --target-mg 0 --stall-timeout 0.5 --output {out}",
        binary().display()
    );
    let output = Command::new("script")
        .args(["-qfec", &cmd, "/dev/null"])
        .output()
        .expect("script(1) from util-linux");
    let screen = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{screen}");
    assert!(screen.contains("pose  3:"), "{screen}");
    assert!(screen.contains("next: hold"), "{screen}");
    assert!(screen.contains("covered"), "{screen}");
    assert!(screen.contains("the stream stalled for 0.5 s"), "{screen}");
    assert!(std::fs::metadata(&out).is_ok());
}

/// Ctrl-C (SIGINT), SIGTERM (a service stopped), SIGHUP (the terminal closed) and
/// SIGQUIT (Ctrl-\\) after 8 poses: each ends the session, which solves and writes them.
#[test]
fn a_signal_ends_the_session_with_what_was_captured() {
    for signal in ["INT", "TERM", "HUP", "QUIT"] {
        interrupted_by(signal);
    }
}

fn interrupted_by(signal: &str) {
    let log = tmp(&format!("sig{signal}.csv"));
    accel_cal::write_log_csv(&log, 30, 13).unwrap();
    let out = tmp(&format!("sig{signal}.json"));
    let mut child = spawn_live(&out, &["--stall-timeout", "30"]);
    let mut stdin = child.stdin.take().unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<String> = text.lines().map(str::to_string).collect();
    // Half of the session, then keep the pipe open (a board still connected).
    let feeder = std::thread::spawn(move || {
        for line in &lines[..lines.len() / 2] {
            if writeln!(stdin, "{line}").is_err() {
                return;
            }
        }
        let _ = stdin.flush();
        std::thread::sleep(Duration::from_secs(20));
    });
    let stderr = child.stderr.take().unwrap();
    let mut seen = Vec::new();
    for line in BufReader::new(stderr).lines() {
        let line = line.unwrap();
        let ready = line.starts_with("pose  8:");
        seen.push(line);
        if ready {
            break;
        }
    }
    Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    drop(feeder);
    assert!(status.success(), "SIG{signal}: {seen:?}");
    let file = twelve_pos::io::read_calibration_json(&out).unwrap();
    assert_eq!(
        file.provenance.stop.as_deref(),
        Some("interrupted (Ctrl-C or a termination signal)")
    );
    assert!(file.provenance.intervals.as_ref().unwrap().len() >= 8);
    assert!(!std::path::Path::new(&format!("{out}.partial")).exists());
}

#[test]
fn garbage_and_a_cut_last_line_lose_no_pose() {
    let log = tmp("clean.csv");
    accel_cal::write_log_csv(&log, 10, 14).unwrap();
    let reference = log_result(&log);
    let text = std::fs::read_to_string(&log).unwrap();
    let mut dirty = String::new();
    for (k, line) in text.lines().enumerate() {
        dirty.push_str(line);
        dirty.push('\n');
        if k % 997 == 500 {
            dirty.push_str("\u{1b}[0m garbage from the serial port\n0.5,zz,1,2\n");
        }
    }
    dirty.push_str("99999.9,0.1"); // cut mid-line, no newline
    let out = tmp("dirty.json");
    let mut child = spawn_live(&out, &["--quiet"]);
    child
        .stdin
        .take()
        .unwrap()
        .write_all(dirty.as_bytes())
        .unwrap();
    let output = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{err}");
    assert!(err.contains("(line ignored)"), "{err}");
    assert!(err.contains("expected a number"), "{err}");
    let ignored = err.matches("(line ignored)").count();
    assert!(ignored >= 9, "{ignored}: {err}");
    let live = twelve_pos::io::read_calibration_json(&out).unwrap();
    same(&reference, &live);
}

#[test]
fn a_gap_in_the_stream_is_bridged_and_loses_no_pose() {
    let log = tmp("gap.csv");
    accel_cal::write_log_csv(&log, 20, 15).unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // Drop 50 samples (0.5 s) two thirds of the way in: a serial dropout.
    let cut = lines.len() * 2 / 3;
    let gapped: Vec<&str> = lines[..cut]
        .iter()
        .chain(&lines[cut + 50..])
        .copied()
        .collect();
    let out = tmp("gap.json");
    let mut child = spawn_live(&out, &[]);
    child
        .stdin
        .take()
        .unwrap()
        .write_all((gapped.join("\n") + "\n").as_bytes())
        .unwrap();
    let output = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&output.stderr);
    // The session goes on over the hole, and says so.
    assert!(output.status.success(), "{err}");
    assert!(err.contains("1 longer gaps bridged"), "{err}");
    let file = twelve_pos::io::read_calibration_json(&out).unwrap();
    let poses = file.provenance.intervals.as_ref().unwrap().len();
    assert_eq!(poses, 20, "{err}");
}

/// Issue 18: one non-UTF-8 byte, a few corrupted sample lines and a time that goes
/// backwards once lose no pose and do not end the session (they used to: a Latin-1 degree
/// sign ended it with no JSON; a corrupted line counted as a gap).
#[test]
fn bad_bytes_and_lost_lines_do_not_end_the_session() {
    let log = tmp("bytes.csv");
    accel_cal::write_log_csv(&log, 12, 21).unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    let mut dirty: Vec<u8> = Vec::new();
    for (k, line) in text.lines().enumerate() {
        match k {
            // A Latin-1 degree sign in a comment line, then one inside a sample line.
            300 => dirty.extend_from_slice(b"# temperature 21\xb0C\n"),
            // A corrupted sample (lost: the next sample is two intervals later).
            900 | 1800 => {
                dirty.extend_from_slice(b"0.\xb012,zz\n");
                continue;
            }
            // A time that goes backwards once.
            2400 => dirty.extend_from_slice(b"0.001,0,0,1\n"),
            _ => {}
        }
        dirty.extend_from_slice(line.as_bytes());
        dirty.push(b'\n');
    }
    let live = |bytes: &[u8], name: &str| {
        let out = tmp(name);
        let mut child = spawn_live(&out, &["--quiet"]);
        child.stdin.take().unwrap().write_all(bytes).unwrap();
        let output = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&output.stderr).into_owned();
        assert!(output.status.success(), "{err}");
        (twelve_pos::io::read_calibration_json(&out).unwrap(), err)
    };
    let (clean, _) = live(text.as_bytes(), "bytes-clean.json");
    let (file, err) = live(&dirty, "bytes.json");
    assert!(err.contains("2 lost samples filled"), "{err}");
    // --quiet: the outcome and the warnings, not the guidance (issue 40).
    assert!(
        !err.contains("pose  1:") && !err.contains("live session on"),
        "{err}"
    );
    // A live session's units are the sensor's (they read "m/s^2 (simulated)" before).
    assert_eq!(file.provenance.units.as_deref(), Some("sensor units"));
    assert_eq!(file.provenance.stop, clean.provenance.stop);
    let poses = |f: &twelve_pos::CalibrationFile| f.provenance.intervals.as_ref().unwrap().len();
    assert!(poses(&clean) >= 10, "{}", poses(&clean));
    assert_eq!(poses(&file), poses(&clean), "every pose kept");
}

/// A live session on a real log with gyroscope columns calibrates the gyroscope too, as
/// `--log` does from the same stream: the same 22 poses (the stream ends its first pose
/// after 4.3 s and starts a second piece of the same orientation, which it joins, as
/// `--log` merges them; before the live session joined pieces it had 23), every entry of
/// the live `K_g` within 3 of the log's stated standard deviations of it (measured: at
/// most 0.18; 2.07 with 23 poses), its bias within 3, its moves fit to at most 1.5x the
/// log's rms (0.086 against 0.085 deg).
#[test]
fn a_live_session_calibrates_the_gyroscope_of_the_stream() {
    let log = format!(
        "{}/../twelve-pos/tests/data/mpu9150-mikoff/imu1.log",
        env!("CARGO_MANIFEST_DIR")
    );
    let gyro = ["--rate", "100", "--gyro-columns", "4,5,6"];
    let out = tmp("live_gyro.json");
    let status = Command::new(binary())
        .args(["live", &log, "--target-mg", "0", "--stall-timeout", "0.5"])
        .args(["--output", &out, "--quiet"])
        .args(gyro)
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let live = twelve_pos::io::read_calibration_json(&out).unwrap();
    let reference = tmp("log_gyro.json");
    let args = accel_cal::cli::calibration(
        [
            &["accel-cal", "log", &log, "--output", &reference, "--quiet"],
            &gyro[..],
        ]
        .concat(),
    )
    .unwrap();
    accel_cal::calibrate::run(&args).unwrap();
    let logged = twelve_pos::io::read_calibration_json(&reference).unwrap();
    let poses =
        |f: &twelve_pos::CalibrationFile| f.provenance.intervals.as_ref().map_or(0, Vec::len);
    let (live_poses, log_poses) = (poses(&live), poses(&logged));
    let (g, r) = (
        live.provenance.gyro.expect("live gyroscope"),
        logged.provenance.gyro.expect("log gyroscope"),
    );
    for i in 0..3 {
        let z = (g.bias[i] - r.bias[i]) / r.bias_std[i];
        assert!(z.abs() < 3.0, "bias {i}: {z} sd");
        for j in 0..3 {
            let z = (g.matrix[i][j] - r.matrix[i][j]) / r.matrix_std[i][j];
            assert!(z.abs() < 3.0, "K_g {i}{j}: {z} sd");
        }
    }
    assert!(
        g.rms_deg < 1.5 * r.rms_deg,
        "{} vs {} deg",
        g.rms_deg,
        r.rms_deg
    );
    assert_eq!(g.moves.len() + 1, live_poses);
    assert_eq!(live_poses, log_poses, "the same poses as --log");
}

/// The same corruption in a live stream: the gyroscope sample is held from the one before
/// (said), and the session's gyroscope is calibrated about as without it: every K_g entry
/// within 0.5 of its sd of the clean stream's (measured at most 0.33, K_g yy: the held
/// sample sits in a 1 rad/s move and is 0.013 rad/s off, 1.3e-4 rad of angle against a
/// move residual of about 1.5e-3 rad; at most 0.11 when the moves' residuals, and so the
/// sds, were twice as large).
#[test]
fn a_bad_gyroscope_cell_in_a_live_stream_is_held() {
    let log = format!(
        "{}/../twelve-pos/tests/data/mpu9150-mikoff/imu1.log",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&log).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[2999].split_whitespace().map(String::from).collect();
    cells[3] = format!("{}\u{fffd}1", cells[3]);
    lines[2999] = cells.join(" ");
    let bad = tmp("bad_gyro_cell.log");
    std::fs::write(&bad, lines.join("\n") + "\n").unwrap();
    let run = |src: &str, out: &str| {
        let o = Command::new(binary())
            .args(["live", src, "--target-mg", "0", "--stall-timeout", "0.5"])
            .args(["--output", out, "--rate", "100", "--gyro-columns", "4,5,6"])
            .output()
            .unwrap();
        assert!(o.status.success());
        let file = twelve_pos::io::read_calibration_json(out).unwrap();
        (
            file.provenance.gyro.expect("gyroscope"),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (clean, _) = run(&log, &tmp("clean_gyro.json"));
    let (held, err) = run(&bad, &tmp("held_gyro.json"));
    assert!(
        err.contains("1 gyroscope samples could not be read"),
        "{err}"
    );
    for i in 0..3 {
        for j in 0..3 {
            let z = (held.matrix[i][j] - clean.matrix[i][j]) / clean.matrix_std[i][j];
            assert!(
                z.abs() < 0.5,
                "K_g {i}{j}: {z} sd (ridge {} clean, {} held)",
                clean.ridge,
                held.ridge
            );
        }
    }
}
