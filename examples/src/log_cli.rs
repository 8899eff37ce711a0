//! `accel-cal log`: a continuous log's still intervals detected (parts, session lists,
//! clipped poses, turn holds), reduced, solved, cross-validated and, with gyroscope
//! columns, the gyroscope calibrated from the moves.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use twelve_pos::{
    Calibration, CrossValidated, IntervalRecord, Level, io,
    prefilter::Prefilter,
    quality::NormModel,
    session::{LogCalibrated, LogCalibration},
    solver::{ModelSelection, OrientationFree, Solver},
};

use crate::calibrate::{Args, Streams, accept, detector, log_format, progress_lines, rpf_gate};
use crate::calibration_text;

/// A `--window` shorter than the detector's least window (7 samples at the log's rate) is
/// widened to it: said, with the width used, rather than silently.
fn warn_short_window(args: &Args, log: &twelve_pos::Log, path: &str, report: &Streams) {
    let (Some(w), [t0, .., t1]) = (args.detect.window, log.t.as_slice()) else {
        return;
    };
    let dt = (t1 - t0) / (log.t.len() - 1) as f64;
    if dt > 0.0 && w < 7.0 * dt {
        report.warn(&format!(
            "warning: {path}: --window {w} s is {:.1} samples at {:.4} Hz; the detector uses its least window, 7 samples ({:.3} s)",
            w / dt,
            1.0 / dt,
            7.0 * dt
        ));
    }
}

/// The log's result: the calibration, its intervals and its cross-validation (JSON), and
/// the report SVG when asked for, and the gyroscope's calibration (JSON) when the log has one.
pub(crate) type LogResult = (
    Calibration,
    Vec<IntervalRecord>,
    Option<BTreeMap<String, CrossValidated>>,
    Option<String>,
    Option<twelve_pos::gyro::GyroRecord>,
);

/// Calibrates from a continuous log: detects the still intervals, reduces and solves
/// them; returns the calibration, the intervals and the cross-validation for the JSON.
pub(crate) fn from_log(
    args: &Args,
    path: &str,
    prefilter: &dyn Prefilter,
    solver: &dyn Solver,
    report: &Streams,
) -> Result<LogResult, Box<dyn std::error::Error>> {
    let (mut log, layout) = io::read_log_with_layout(path, &log_format(args)?)?;
    warn_short_window(args, &log, path, report);
    // A part column marks a session cut into parts and joined; a session list labels
    // regions of one continuous recording, which is not cut.
    cut_at_parts(&mut log, &layout.parts);
    let parts = session_parts(args, &layout, &log)?;
    twelve_pos::detect::check_axes(&log).map_err(|e| format!("{path}: {e}"))?;
    let found = detector(args)?
        .detect(&log)
        .map_err(|e| format!("{path}: {e}"))?;
    twelve_pos::detect::check_moved(&log, &found).map_err(|e| format!("{path}: {e}"))?;
    // Short holds against every still interval found: a clipped one left out next is
    // not a hold "too short to use".
    let short = short_holds(args, &log, &found)?;
    let found = without_clipped(found, &log, path, report);
    let series: Vec<&[Vector3<f64>]> = found
        .iter()
        .map(|iv| &log.samples[iv.start..iv.end])
        .collect();
    let progress = progress_lines(rpf_gate(args, &series, report)?);
    let detected = found.len();
    // The library's steps after detection (plausibility is `accept`'s, with --force).
    let LogCalibrated {
        calibration: cal,
        intervals: found,
        levels: lv,
        ..
    } = LogCalibration::default()
        .with_prefilter(prefilter)
        .with_solver(solver)
        .with_plausibility_check(false)
        .with_progress(&progress)
        .solve(&log, found)
        .map_err(|e| format!("{path}: {detected} still intervals detected: {e}"))?;
    accept(args, &cal, path, report)?;
    report.say(&format!(
        "{path}: {} samples, {} still intervals detected, prefilter {}",
        log.t.len(),
        found.len(),
        prefilter.name()
    ));
    say_layout(report, args.regions.is_some(), &layout, &parts, &log);
    say_poses(report, &found, &cal, &parts);
    say_short_holds(args, report, path, &short)?;
    report.say(&calibration_text(&cal, None, "sensor units"));
    for w in crate::weak_warnings(&cal) {
        report.warn(&w);
    }
    let intervals = found
        .iter()
        .zip(&lv)
        .map(|(iv, l)| IntervalRecord::new(iv, l))
        .collect();
    let cv = match args.cross_validate {
        Some(k) => Some(cross_validation(solver, &lv, k, report)?),
        None => None,
    };
    // A session list's turn regions are the turns themselves, between detected poses;
    // a part column's turn parts hold their holds too, cut off from the poses.
    let held = with_turn_holds(&log, &found, &layout.parts, report);
    let gyro = crate::gyro_cli::calibrate(args, path, &log.t, &held, &cal, report)?;
    let title = crate::title_name(path);
    let svg = match (&args.report, &gyro) {
        (None, _) => None,
        (Some(_), None) => Some(twelve_pos::report::render_svg(&cal, &lv, title)?),
        (Some(_), Some(g)) => Some(twelve_pos::report::render_svg_with_gyro(
            &cal, &lv, title, g,
        )?),
    };
    Ok((cal, intervals, cv, svg, gyro))
}

/// The session's parts: a session list's regions (`--regions`, each inside the log),
/// else the parts of the log's part column.
fn session_parts(
    args: &Args,
    layout: &io::LogLayout,
    log: &twelve_pos::Log,
) -> Result<Vec<io::Part>, Box<dyn std::error::Error>> {
    let parts = match &args.regions {
        Some(list) => {
            let parts = io::read_regions_json(list)?;
            if let Some(p) = parts.iter().find(|p| p.end > log.t.len()) {
                return Err(format!(
                    "--regions {list}: region {} ends at sample {}, after the log's {} samples",
                    p.label,
                    p.end,
                    log.t.len()
                )
                .into());
            }
            parts
        }
        None => layout.parts.clone(),
    };
    Ok(parts)
}

/// The columns read, the regions or parts, and the gaps in the time column.
fn say_layout(
    report: &Streams,
    regions: bool,
    layout: &io::LogLayout,
    parts: &[io::Part],
    log: &twelve_pos::Log,
) {
    report.say(&format!("  read: {layout}"));
    if regions {
        let names: Vec<&str> = parts.iter().map(|p| p.label.as_str()).collect();
        report.say(&format!("  regions: {}", names.join(", ")));
    }
    if layout.parts.len() > 1 {
        let parts: Vec<String> = layout
            .parts
            .iter()
            .map(|p| format!("{} ({} samples)", p.label, p.end - p.start))
            .collect();
        report.say(&format!(
            "  parts: {}; each part its own recording (a session cut into parts and joined): no still interval or gyroscope move runs across a part boundary, whose times are held {PART_HOLE_S} s apart",
            parts.join(", ")
        ));
    }
    let holes: Vec<_> = twelve_pos::detect::gaps(&log.t)
        .into_iter()
        .filter(|g| !layout.parts.iter().any(|p| p.start == g.before + 1))
        .collect();
    if let Some(longest) = holes
        .iter()
        .max_by(|a, b| a.length_s.total_cmp(&b.length_s))
    {
        report.say(&format!(
            "  {} gap{} in the time column (samples lost; the longest {:.3} s at t = {:.2} s): no still interval (nor gyroscope move) runs across one",
            holes.len(),
            if holes.len() == 1 { "" } else { "s" },
            longest.length_s,
            longest.t
        ));
    }
}

/// One line per pose: its span, samples, norm residual, face and part.
fn say_poses(
    report: &Streams,
    found: &[twelve_pos::detect::StillInterval],
    cal: &twelve_pos::Calibration,
    parts: &[io::Part],
) {
    for (k, (iv, r)) in found.iter().zip(&cal.norm_residuals).enumerate() {
        let mid = (iv.start + iv.end) / 2;
        let label = parts
            .iter()
            .find(|p| (p.start..p.end).contains(&mid))
            .map_or(String::new(), |p| format!("  part {}", p.label));
        let face = cal
            .faces
            .as_ref()
            .and_then(|f| f.per_pose.get(k).copied().flatten())
            .map_or(String::new(), |f| format!("  face {f}"));
        report.say(&format!(
            "  pose {:2}: {:8.2} - {:8.2} s  ({} samples)  norm residual {:+.3} mg{face}{label}",
            k + 1,
            iv.t_start,
            iv.t_end,
            iv.end - iv.start,
            r * 1e3
        ));
    }
}

/// The holds too short for `--min-duration`, with the duration that would use them.
fn say_short_holds(
    args: &Args,
    report: &Streams,
    path: &str,
    short: &[twelve_pos::detect::StillInterval],
) -> Result<(), Box<dyn std::error::Error>> {
    if !short.is_empty() {
        let list: Vec<String> = short
            .iter()
            .map(|iv| format!("{:.2} s at {:.2} s", iv.t_end - iv.t_start, iv.t_start))
            .collect();
        report.warn(&format!(
            "note: {path}: {} hold{} too short to use (under --min-duration {} s): {}; hold each pose for a second or more, or give --min-duration {:.2} to use them (their levels are noisier)",
            short.len(),
            if short.len() == 1 { " was" } else { "s were" },
            detector(args)?.min_duration_s(),
            list.join(", "),
            short
                .iter()
                .map(|iv| iv.t_end - iv.t_start)
                .fold(f64::INFINITY, f64::min)
                .max(0.05)
                * 0.95
        ));
    }
    Ok(())
}

/// Parts whose label ends in `rot` (imucal's `x_rot`, `y_rot`, `z_rot`) are turns: the
/// hand holds the box briefly before and after, and the part's first and last
/// [`TURN_HOLD_SEARCH_S`] hold its quietest [`TURN_HOLD_S`]. Those holds join the
/// detected poses for the gyroscope (not for the accelerometer), so each turn is a move
/// from its start to its end; a hold that overlaps a detected pose is that pose.
/// The still intervals less those with an axis at the sensor's limit
/// ([`twelve_pos::clipping`]), each left out named on stderr.
fn without_clipped(
    found: Vec<twelve_pos::detect::StillInterval>,
    log: &twelve_pos::Log,
    path: &str,
    report: &Streams,
) -> Vec<twelve_pos::detect::StillInterval> {
    let ranges: Vec<_> = found.iter().map(|iv| iv.start..iv.end).collect();
    let clipped = twelve_pos::clipping::clipped_poses(&log.samples, &ranges);
    if clipped.is_empty() {
        return found;
    }
    let what: Vec<String> = clipped
        .iter()
        .map(|c| {
            format!(
                "t = {:.1} s: {} at {} ({:.0} % of its samples)",
                found[c.interval].t_start,
                ["x", "y", "z"][c.axis],
                c.value,
                100.0 * c.share
            )
        })
        .collect();
    report.warn(&format!(
        "warning: {path}: {} still interval{} clipped (an axis at the sensor's limit, its reading not gravity's): {}; left out (a wider range records them)",
        what.len(),
        if what.len() == 1 { "" } else { "s" },
        what.join("; ")
    ));
    found
        .into_iter()
        .enumerate()
        .filter(|(k, _)| !clipped.iter().any(|c| c.interval == *k))
        .map(|(_, iv)| iv)
        .collect()
}

fn with_turn_holds(
    log: &twelve_pos::Log,
    found: &[twelve_pos::detect::StillInterval],
    parts: &[io::Part],
    report: &Streams,
) -> Vec<twelve_pos::detect::StillInterval> {
    let mut out = found.to_vec();
    // The median step (parts are held apart by holes, which the median ignores).
    let mut steps: Vec<f64> = log.t.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return out;
    }
    steps.sort_by(f64::total_cmp);
    let dt = steps[steps.len() / 2];
    let samples = |s: f64| (s / dt).round() as usize;
    let (hold, search) = (samples(TURN_HOLD_S).max(3), samples(TURN_HOLD_SEARCH_S));
    let mut added = Vec::new();
    for p in parts
        .iter()
        .filter(|p| p.label.to_ascii_lowercase().ends_with("rot"))
    {
        let ends = [
            p.start..(p.start + search).min(p.end),
            p.end.saturating_sub(search).max(p.start)..p.end,
        ];
        for range in ends {
            let Some(iv) = twelve_pos::detect::quietest(log, range, hold) else {
                continue;
            };
            if !out.iter().any(|f| f.start < iv.end && iv.start < f.end) {
                out.push(iv);
                added.push(p.label.as_str());
            }
        }
    }
    if !added.is_empty() {
        added.dedup();
        report.say(&format!(
            "  turn parts {}: the quietest {TURN_HOLD_S} s of each one's first and last {TURN_HOLD_SEARCH_S} s taken as its holds for the gyroscope",
            added.join(", ")
        ));
    }
    out.sort_by_key(|iv| iv.start);
    out
}

/// Holds still long enough for a level (half the minimum duration, at least one detection
/// window) that the minimum duration left out and that overlap no pose used: what a
/// session of short holds (cheap boards, 0.7-2 s) should be told it lost.
fn short_holds(
    args: &Args,
    log: &twelve_pos::Log,
    found: &[twelve_pos::detect::StillInterval],
) -> Result<Vec<twelve_pos::detect::StillInterval>, Box<dyn std::error::Error>> {
    let d = detector(args)?;
    let shortest = (d.min_duration_s() / 2.0).max(d.window_s());
    if shortest >= d.min_duration_s() {
        return Ok(Vec::new());
    }
    // A log the relaxed rule cannot read is not this note's to report.
    let Ok(relaxed) = d.with_min_duration(shortest)?.detect(log) else {
        return Ok(Vec::new());
    };
    Ok(relaxed
        .into_iter()
        .filter(|iv| !found.iter().any(|f| f.start < iv.end && iv.start < f.end))
        .collect())
}

/// The length of a labelled turn's hold, s.
const TURN_HOLD_S: f64 = 0.25;
/// Where a labelled turn's holds are looked for: its first and last this many s.
const TURN_HOLD_SEARCH_S: f64 = 1.5;

/// The hole left between two parts of a log with a label column, s.
const PART_HOLE_S: f64 = 1.0;

/// A log whose label column cuts it into parts (imucal's annotated session: the parts of
/// a longer recording, joined, their sample index renumbered) is not continuous at a part
/// boundary: the sensor turned from one face to the next between the two samples, unseen.
/// Each boundary gets a hole of [`PART_HOLE_S`] in the times, which the library reads as
/// lost samples: no still interval, and no gyroscope move, runs across it.
fn cut_at_parts(log: &mut twelve_pos::Log, parts: &[io::Part]) {
    if parts.len() < 2 {
        return;
    }
    for (k, p) in parts.iter().enumerate().skip(1) {
        for t in &mut log.t[p.start..p.end] {
            *t += PART_HOLE_S * k as f64;
        }
    }
}

/// `--cross-validate K`: the chosen solver and the fixed full and scale models scored on
/// held-out poses, printed and as JSON.
fn cross_validation(
    solver: &dyn Solver,
    lv: &[Level],
    folds: usize,
    report: &Streams,
) -> Result<BTreeMap<String, CrossValidated>, Box<dyn std::error::Error>> {
    let full = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Full));
    let scale = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Scale));
    let candidates: [(&str, &dyn Solver); 3] =
        [("chosen", solver), ("full", &full), ("scale", &scale)];
    // More folds than a session has poses to hold out is leave-one-out: said, not refused
    // (the pose count is known only after detection).
    let asked = folds;
    let folds = folds.min(lv.len().saturating_sub(1)).max(2);
    let lowered = if folds < asked {
        format!(
            " (lowered from {asked}: {} poses, one held out per fold)",
            lv.len()
        )
    } else {
        String::new()
    };
    report.say(&format!(
        "cross-validation, {folds} folds{lowered} (poses i mod {folds} held out, pose 1 kept): held-out norm error, mg"
    ));
    let mut scores = BTreeMap::new();
    for (name, s) in candidates {
        match twelve_pos::validate::cross_validate(s, lv, folds) {
            Ok(cv) => {
                let z = cv
                    .z_rms
                    .map_or(String::new(), |z| format!(", rms of error / stated {z:.2}"));
                report.say(&format!("  {name:6}: rms {:.3} mg{z}", cv.rms_mg));
                scores.insert(name.into(), CrossValidated::Scored(cv));
            }
            Err(e) => {
                report.say(&format!("  {name:6}: not scored: {e}"));
                let error = e.to_string();
                scores.insert(name.into(), CrossValidated::Failed { error });
            }
        }
    }
    Ok(scores)
}
