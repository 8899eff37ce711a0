//! `accel-cal live SRC`: a guided session on a stream (standard input, a device or a
//! growing file). Still poses are detected as the samples arrive
//! ([`twelve_pos::live::OnlineDetector`], the batch detector's rule and arithmetic in
//! constant memory); after each pose one line says what was captured and what to hold
//! next; the session stops at the target, at the end of input, after a stall or on
//! Ctrl-C, and then solves and writes exactly what `log` writes for the same samples.

use std::{
    io::{BufRead, BufReader, IsTerminal, Read},
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
        mpsc,
    },
    time::{Duration, Instant},
};

use nalgebra::Vector3;
use twelve_pos::{
    detect::StillInterval,
    io::LogLines,
    live::{Event, LiveSession},
};

use crate::calibrate::{Args, Streams};
use crate::gyro_cli::GyroUnit;

use twelve_pos::live::{DEFAULT_TARGET_MG, MIN_POSES};

/// What ended the session.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// The predicted norm error reached the target.
    Target,
    /// The input ended.
    EndOfInput,
    /// No data for the stall timeout.
    Stalled(f64),
    /// Ctrl-C, SIGTERM, SIGHUP or SIGQUIT.
    Interrupted,
    /// The stream broke the detector's rules (a gap, a start that is not still): the
    /// poses captured before are still solved and written, then the program fails.
    Failed(String),
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::Target => write!(f, "target reached"),
            Stop::EndOfInput => write!(f, "end of input"),
            Stop::Stalled(s) => write!(f, "the stream stalled for {s} s"),
            Stop::Interrupted => write!(f, "interrupted (Ctrl-C or a termination signal)"),
            Stop::Failed(why) => write!(f, "stopped: {why}"),
        }
    }
}

/// What the reader thread passes on.
enum Incoming {
    /// One line, its end included.
    Line(String),
    /// A line that was not passed on (longer than [`twelve_pos::io::MAX_LINE_BYTES`]):
    /// reported and skipped, never counted as a gap.
    Skipped(String),
    /// The source failed to read: the session ends, keeping what it captured.
    Failed(std::io::Error),
}

/// Lines of the source, read on their own thread so that the session can notice a stall
/// and Ctrl-C; a growing file is followed at its end (`tail -f`). Memory is bounded: a
/// line longer than [`twelve_pos::io::MAX_LINE_BYTES`] is dropped as it arrives.
fn spawn_reader(src: &str) -> Result<mpsc::Receiver<Incoming>, String> {
    let (tx, rx) = mpsc::sync_channel(4096);
    if src != "-" {
        // Checked here (a missing file fails at once); opened on the reader's thread,
        // since opening a FIFO blocks until a writer comes, and the stall timeout must
        // run meanwhile.
        let meta = std::fs::metadata(src).map_err(|e| format!("{src}: {e}"))?;
        if meta.is_dir() {
            return Err(format!("{src}: is a directory"));
        }
    }
    let follow = src != "-";
    let path = src.to_string();
    std::thread::spawn(move || read_lines(&path, follow, &tx));
    Ok(rx)
}

/// The reader thread: opens `path` (`-`: standard input) and passes on each line, each
/// line too long to keep, and a read error (then stops); `follow`: at the end of a file,
/// wait for more (a device or a FIFO), as `tail -f` does.
fn read_lines(path: &str, follow: bool, tx: &mpsc::SyncSender<Incoming>) {
    let max = twelve_pos::io::MAX_LINE_BYTES;
    let reader: Box<dyn Read + Send> = if path == "-" {
        Box::new(std::io::stdin())
    } else {
        match std::fs::File::open(path) {
            Ok(f) => Box::new(f),
            Err(e) => {
                let _ = tx.send(Incoming::Failed(e));
                return;
            }
        }
    };
    // A UTF-16 stream with its byte-order mark (a file Windows PowerShell wrote) is
    // read as UTF-8, as `log` reads it.
    let mut r = BufReader::new(twelve_pos::io::utf8_reader(reader));
    // Bytes, not UTF-8: one Latin-1 degree sign must not end the session. The line is
    // decoded lossily and, when it is a sample, fails to parse and is reported and
    // skipped.
    let mut partial: Vec<u8> = Vec::new();
    let mut number = 0u64;
    // Inside a line already reported as too long: dropped up to its end.
    let mut dropping = false;
    loop {
        let room = (max + 1).saturating_sub(partial.len()) as u64;
        let read = (&mut r).take(room.max(1)).read_until(b'\n', &mut partial);
        let message = match read {
            Ok(0) if follow => {
                std::thread::sleep(Duration::from_millis(20));
                continue;
            }
            Ok(0) => {
                // The input ended, possibly mid-line: that line is the last.
                if !partial.is_empty() && !dropping {
                    let line = String::from_utf8_lossy(&partial).into_owned();
                    let _ = tx.send(Incoming::Line(line));
                }
                return;
            }
            Ok(_) => {
                let ended = partial.ends_with(b"\n");
                if ended {
                    number += 1;
                }
                if dropping {
                    partial.clear();
                    dropping = !ended;
                    continue;
                }
                if ended {
                    let line = String::from_utf8_lossy(&partial).into_owned();
                    partial.clear();
                    Incoming::Line(line)
                } else if partial.len() > max {
                    partial.clear();
                    dropping = true;
                    Incoming::Skipped(format!(
                        "line {}: longer than {max} bytes without a line end (binary data?)",
                        number + 1
                    ))
                } else {
                    continue;
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => Incoming::Failed(e),
        };
        let last = matches!(message, Incoming::Failed(_));
        if tx.send(message).is_err() || last {
            return;
        }
    }
}

/// A live session levels each pose by its mean: the other prefilters need each pose's
/// samples at once.
fn mean_prefilter_only(args: &Args) -> Result<(), String> {
    if args.filter.prefilter == crate::calibrate::PrefilterKind::Mean {
        Ok(())
    } else {
        Err(
            "a live session uses the mean prefilter (the others need each pose's samples at once)"
                .into(),
        )
    }
}

/// The session's first line: what to do, and when it stops.
fn announce(
    streams: &Streams,
    src: &str,
    detector: &twelve_pos::detect::Detector,
    target: f64,
    stall: Duration,
) {
    streams.note(&format!(
        "live session on {}: hold the sensor still for {} s, then hold each direction named below for 2 s; stops at {target} mg predicted norm error (at least {MIN_POSES} poses), at the end of input, after {} s without data, or on Ctrl-C",
        src_name(src),
        detector.initial_still_s(),
        stall.as_secs_f64()
    ));
}

/// What the reader thread passed on, as the session loop takes it.
enum Next {
    Line(String),
    /// A line left out, with the warning to print.
    Skipped(String),
    /// Nothing yet, within the stall timeout.
    Wait,
    Stop(Stop),
}

/// The next line from the reader thread, waiting at most 100 ms; a read error or the
/// end of input stops the session, as does no data for `stall` since `last_data`.
fn next_line(
    rx: &mpsc::Receiver<Incoming>,
    src: &str,
    (last_data, stall): (Instant, Duration),
) -> Next {
    match rx.recv_timeout(Duration::from_millis(100)) {
        Ok(Incoming::Line(l)) => Next::Line(l),
        Ok(Incoming::Skipped(why)) => {
            Next::Skipped(format!("warning: {}: {why} (line ignored)", src_name(src)))
        }
        // A read error ends the session; what was captured is still solved and written.
        Ok(Incoming::Failed(e)) => {
            Next::Stop(Stop::Failed(format!("reading {}: {e}", src_name(src))))
        }
        Err(mpsc::RecvTimeoutError::Timeout) if last_data.elapsed() >= stall => {
            Next::Stop(Stop::Stalled(stall.as_secs_f64()))
        }
        Err(mpsc::RecvTimeoutError::Timeout) => Next::Wait,
        Err(mpsc::RecvTimeoutError::Disconnected) => Next::Stop(Stop::EndOfInput),
    }
}

/// Runs a live session on `src` (`-` for standard input).
///
/// # Errors
/// Unusable settings or source; the detector's errors that end a session (a gap, a
/// start that is not still) after reporting what was captured; the final solve's.
pub fn run(args: &Args, src: &str, streams: &Streams) -> Result<(), Box<dyn std::error::Error>> {
    mean_prefilter_only(args)?;
    let interrupted = interrupt_flag();
    let target = args.session.target_mg.unwrap_or(DEFAULT_TARGET_MG);
    let stall = Duration::from_secs_f64(args.session.stall_timeout.unwrap_or(5.0).max(0.05));
    let rx = spawn_reader(src)?;
    let mut lines = LogLines::new(crate::calibrate::log_format(args)?, src_name(src));
    let detector = crate::calibrate::detector(args)?;
    let terminal = std::io::stderr().is_terminal() && !args.quiet;
    announce(streams, src, &detector, target, stall);
    let mut session =
        LiveSession::new(detector, args.layout.rate)?.with_target(target, MIN_POSES)?;
    let mut garbage = 0usize;
    let mut last_data = Instant::now();
    let mut last_draw = Instant::now();
    let mut gyro = GyroColumns::new(args)?;
    let stop = loop {
        if interrupted.load(Ordering::SeqCst) {
            break Stop::Interrupted;
        }
        let line = match next_line(&rx, src, (last_data, stall)) {
            Next::Line(l) => l,
            Next::Skipped(why) => {
                garbage += 1;
                streams.warn(&why);
                continue;
            }
            Next::Wait => continue,
            Next::Stop(stop) => break stop,
        };
        last_data = Instant::now();
        let line = line.trim_end_matches(['\n', '\r']);
        let before = lines.layout().is_some();
        let sample = lines.push(line);
        // Once, when the header (or a headerless file's first line) says what is read.
        if let (false, Some(layout)) = (before, lines.layout()) {
            streams.note(&format!("read: {layout}"));
        }
        gyro.push(
            line,
            sample.as_ref().ok().copied().flatten().map(|(t, _)| t),
        );
        let sample = match sample {
            Ok(s) => s,
            Err(e) => {
                garbage += 1;
                streams.warn(&format!("warning: {e} (line ignored)"));
                continue;
            }
        };
        let Some((t, a)) = sample else { continue };
        // A detector error ends the session, keeping what was captured: the detector's
        // state is that of the last good sample, so it can still be finished.
        let events = match session.push(t, a) {
            Ok(events) => events,
            Err(e) => break Stop::Failed(e.to_string()),
        };
        if report(&events, streams) {
            break Stop::Target;
        }
        if terminal && last_draw.elapsed() > Duration::from_millis(200) {
            last_draw = Instant::now();
            draw_progress(&lines, &session);
        }
    };
    if terminal {
        eprint!("\r\x1b[K");
    }
    let run = Run {
        lines: &lines,
        stop,
        garbage,
        gyro,
    };
    end_session(args, src, &mut session, run, streams)
}

/// How the reading loop ended, and what it read.
struct Run<'a> {
    lines: &'a LogLines,
    stop: Stop,
    garbage: usize,
    gyro: GyroColumns,
}

/// The gyroscope columns of a live stream, read from the same lines as the accelerometer
/// (`--gyro-columns`, or found by their usual names): their samples at the
/// accelerometer's times. Columns that fail on a line the accelerometer read are dropped
/// (with `--gyro-columns`, said at the end).
struct GyroColumns {
    /// `None` with `--no-gyro`.
    track: Option<GyroTrack>,
    named: bool,
    /// `--gyro-unit`.
    given_unit: Option<GyroUnit>,
}

struct GyroTrack {
    lines: LogLines,
    t: Vec<f64>,
    rates: Vec<Vector3<f64>>,
    /// Samples whose gyroscope cells could not be read, held from the one before.
    held: usize,
    failed: Option<String>,
}

impl GyroColumns {
    fn new(args: &Args) -> Result<Self, Box<dyn std::error::Error>> {
        let fmt = crate::calibrate::log_format(args)?;
        let track = args.gyro.format(&fmt)?.map(|f| GyroTrack {
            lines: LogLines::new(f, "gyroscope columns"),
            t: Vec::new(),
            rates: Vec::new(),
            held: 0,
            failed: None,
        });
        Ok(Self {
            track,
            named: args.gyro.gyro_columns.is_some(),
            given_unit: args.gyro.gyro_unit,
        })
    }

    /// One line of the stream; `t` the accelerometer's time when it read a sample from it.
    fn push(&mut self, line: &str, t: Option<f64>) {
        let Some(track) = self.track.as_mut().filter(|k| k.failed.is_none()) else {
            return;
        };
        match (track.lines.push(line), t) {
            (Ok(Some((_, g))), Some(t)) => {
                track.t.push(t);
                track.rates.push(g);
            }
            // A line the accelerometer skipped (garbage, a header) is skipped here too.
            (Ok(_), None) | (Err(_), None) => {}
            (Ok(None), Some(_)) => track.failed = Some("no sample on a line with one".into()),
            // One bad cell in the gyroscope columns of a good line (a corrupted byte) does
            // not cost the session's gyroscope: the sample before is held (10 ms of a move
            // at 100 Hz), and more than 1 % of them fails the columns.
            (Err(e), Some(t)) => match track.rates.last().copied() {
                Some(g) if track.held < track.rates.len() / 100 + 1 => {
                    track.t.push(t);
                    track.rates.push(g);
                    track.held += 1;
                }
                _ => track.failed = Some(e.to_string()),
            },
        }
    }

    /// Times, rates and their unit (`--gyro-unit`, else the one the columns' names carry,
    /// else rad/s), when the columns read every sample.
    fn take(self, streams: &Streams) -> Option<(Vec<f64>, Vec<Vector3<f64>>, GyroUnit)> {
        let found = self.track.filter(|k| k.failed.is_none() && !k.t.is_empty());
        match &found {
            None if self.named => streams.warn("warning: --gyro-columns: the gyroscope columns could not be read from the stream; gyroscope not calibrated"),
            Some(k) if k.held > 0 => streams.warn(&format!(
                "warning: {} gyroscope samples could not be read (bad cells); each was held from the sample before",
                k.held
            )),
            _ => {}
        }
        let given = self.given_unit;
        found.map(|k| {
            let unit = crate::log_args::gyro_unit(given, k.lines.layout()).unwrap_or_default();
            (k.t, k.rates, unit)
        })
    }
}

/// Set by Ctrl-C and, on Unix, by SIGTERM, SIGHUP and SIGQUIT (a service stopped, a
/// terminal closed, Ctrl-\\): the session then ends, solves and writes its poses.
fn interrupt_flag() -> Arc<AtomicBool> {
    let interrupted = Arc::new(AtomicBool::new(false));
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM};
        for signal in [SIGINT, SIGTERM, SIGHUP, SIGQUIT] {
            // Each session registers its own flag (tests run several in one process).
            let _ = signal_hook::flag::register(signal, interrupted.clone());
        }
    }
    #[cfg(not(unix))]
    {
        let flag = interrupted.clone();
        // A second session in the same process keeps the first handler.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    interrupted
}

/// The progress line on a terminal: samples, poses, and whether a pose is being held.
fn draw_progress(lines: &LogLines, session: &LiveSession) {
    let holding = session
        .holding()
        .map_or("moving".to_string(), |s| format!("holding still {s:.1} s"));
    eprint!(
        "\r\x1b[K  {} samples, {} poses, {holding}",
        lines.samples(),
        session.poses().len()
    );
}

/// However the session stopped: the pose being held counts (as in `log`), what was
/// captured is solved and written, and a failure is reported after that.
fn end_session(
    args: &Args,
    src: &str,
    session: &mut LiveSession,
    run: Run,
    streams: &Streams,
) -> Result<(), Box<dyn std::error::Error>> {
    let Run {
        lines,
        stop,
        garbage,
        gyro,
    } = run;
    // The end of the stream: a pose still being held counts, as in `log`.
    if stop != Stop::Target {
        match session.finish() {
            Ok(events) => {
                report(&events, streams);
            }
            Err(e) if session.poses().is_empty() => {
                // The stream's own fault (irregular sampling, a start in motion) is the
                // cause, not that the stream then ended too soon.
                let why = match &stop {
                    Stop::Failed(why) => why.clone(),
                    _ => e.to_string(),
                };
                return Err(format!("{}: {why}", src_name(src)).into());
            }
            Err(e) => streams.warn(&format!("warning: {e}")),
        }
    }
    // The session's outcome is said also with --quiet when something was lost or the
    // session did not end as asked (a stall, a signal, a fault in the stream).
    let outcome = format!(
        "session ended: {stop}; {} poses from {} samples ({garbage} lines ignored, {} lost samples filled, {} longer gaps bridged)",
        session.poses().len(),
        lines.samples(),
        session.filled(),
        session.gaps()
    );
    let lost = garbage + session.filled() + session.gaps() > 0;
    if lost || !matches!(stop, Stop::Target | Stop::EndOfInput) {
        streams.warn(&outcome);
    } else {
        streams.note(&outcome);
    }
    let failed = match &stop {
        Stop::Failed(why) => Some(why.clone()),
        _ => None,
    };
    finish(args, src, session, stop, gyro.take(streams), streams)?;
    match failed {
        Some(why) => Err(format!(
            "{}: {why}; the {} poses captured before were solved and written",
            src_name(src),
            session.poses().len()
        )
        .into()),
        None => Ok(()),
    }
}

/// The poses with their sample indices into `t` (the gyroscope's record of the stream),
/// by time: the session counts filled samples, the record does not.
fn on_times(poses: &[StillInterval], t: &[f64]) -> Vec<StillInterval> {
    poses
        .iter()
        .map(|p| {
            let mut q = p.clone();
            q.start = t.partition_point(|&x| x < p.t_start);
            q.end = t.partition_point(|&x| x <= p.t_end);
            q
        })
        .collect()
}

fn src_name(src: &str) -> &str {
    if src == "-" { "standard input" } else { src }
}

/// Prints one line per captured pose; true when the target was reached.
fn report(events: &[Event], streams: &Streams) -> bool {
    let mut reached = false;
    for event in events {
        match event {
            Event::Pose(p) => {
                let err = p.predicted_mg.map_or_else(
                    || "n/a until 7 poses".to_string(),
                    |mg| format!("{mg:.2} mg"),
                );
                streams.note(&format!(
                    "pose {:2}: held {:.1} s, {} | covered {}/26 | predicted norm error {err} | next: hold {}",
                    p.number,
                    p.pose.t_end - p.pose.t_start,
                    p.direction_name,
                    p.covered,
                    p.next
                ));
            }
            Event::Merged(p) => streams.note(&format!(
                "pose {:2}: continued after a twitch, held {:.1} s in all",
                p.number,
                p.pose.t_end - p.pose.t_start
            )),
            Event::TargetReached { .. } => reached = true,
            _ => {}
        }
    }
    reached
}

/// The final solve and outputs, as `log` does them; the JSON is written to a temporary
/// file and renamed, so an interrupted session never leaves half a file.
fn finish(
    args: &Args,
    src: &str,
    session: &LiveSession,
    stop: Stop,
    gyro: Option<(Vec<f64>, Vec<Vector3<f64>>, GyroUnit)>,
    streams: &Streams,
) -> Result<(), Box<dyn std::error::Error>> {
    let levels = session.levels();
    let method = args.solve.method.unwrap_or(crate::calibrate::Method::Auto);
    let solver = crate::calibrate::solver(args, method)?;
    let cal = solver.solve(&levels).map_err(|e| {
        format!(
            "{}: {} poses captured ({stop}): {e}",
            src_name(src),
            levels.len()
        )
    })?;
    crate::calibrate::accept(args, &cal, src_name(src), streams)?;
    streams.say(&crate::calibration_text(&cal, None, "sensor units"));
    for w in crate::weak_warnings(&cal) {
        streams.warn(&w);
    }
    let intervals = session
        .poses()
        .iter()
        .map(|iv| twelve_pos::IntervalRecord::new(iv, &iv.level))
        .collect();
    let recording = crate::calibrate::Recording::Intervals(intervals);
    let mut file = crate::calibrate::json_file(args, &cal, "mean", recording);
    file.provenance.stop = Some(stop.to_string());
    file.provenance.gyro = gyro.and_then(|(t, rates, unit)| {
        let poses = on_times(session.poses(), &t);
        crate::gyro_cli::from_rates(
            src_name(src),
            &t,
            (&rates, unit, args.gyro.gyro_counts_per_dps),
            &poses,
            &cal,
            streams,
        )
    });
    if let Some(out) = &args.out.output {
        if out == "-" {
            streams.write_json(&file)?;
        } else {
            // Whole or absent (a temporary in the same directory, then a rename). A
            // session cannot be recorded again: when the file cannot be written (a full
            // disk), the calibration goes to standard output instead of being lost.
            if let Err(e) = twelve_pos::io::write_calibration_json(out, &file) {
                streams.warn(&format!(
                    "error: {e}; the session's calibration follows on standard output"
                ));
                streams.write_json(&file)?;
                return Err(format!("{e} (the calibration was written to standard output)").into());
            }
            streams.say(&format!("wrote {out}"));
        }
    }
    // The report after the calibration: its failure does not cost the session.
    if let Some(svg) = &args.report {
        twelve_pos::report::write_svg(svg, &cal, &levels, crate::title_name(src_name(src)))?;
    }
    Ok(())
}
