//! A log's sampling clock: its period, the steps that are gaps, and the jitter it may
//! have.

use super::*;
use crate::DetectError;

/// Most steps between samples, as a fraction of a log's, that may be more than 50 %
/// shorter than its median period: 0.25. A phone's or a radio link's timestamps jitter
/// (Android's sensor events by 10-30 %, now and then two in one millisecond), which the
/// detector, whose windows count samples, does not mind; a time column where a quarter
/// of the steps are that irregular is not a sampling clock.
pub const MAX_IRREGULAR_FRACTION: f64 = 0.25;

/// A step between samples over this many sample periods is a gap ([`gaps`]) in a log
/// whose clock does not jitter; one under [`SHORT_STEP`] periods is irregular. The batch
/// and the live detector share both. A jittering clock widens the gap limit: see
/// [`gap_limit`].
pub const GAP_STEP: f64 = 1.5;

/// Standard deviations of a clock's jitter above its period at which a step is a gap
/// ([`gap_limit`]): 6, so that a phone's timestamps jittering by 30-40 % (Gaussian)
/// make a false gap once in about 1e9 steps, while a hole of a few periods in a clean
/// clock's log stays a gap.
pub const GAP_JITTER_SIGMAS: f64 = 6.0;

/// The step (s) over which a hole between two samples is a gap, for steps `dts` (s)
/// with median `dt` (s): [`GAP_STEP`] periods, or the period plus [`GAP_JITTER_SIGMAS`]
/// robust standard deviations of the steps (1.4826 times their median absolute
/// deviation from `dt`), whichever is larger. A crystal-clocked logger's steps hardly
/// vary, so one lost sample is a gap; a phone's sensor events jitter by tens of
/// percent, and a step of 1.6 periods there is the clock, not a lost sample.
///
/// # Example
/// ```
/// use twelve_pos::detect::gap_limit;
/// let clean = [0.01; 8];
/// assert!((gap_limit(&clean, 0.01) - 0.015).abs() < 1e-12);
/// // Steps jittering by +-40 %: only a step beyond the jitter is a gap.
/// let jitter = [0.006, 0.014, 0.01, 0.006, 0.014, 0.01, 0.014, 0.006];
/// assert!(gap_limit(&jitter, 0.01) > 0.03);
/// ```
pub fn gap_limit(dts: &[f64], dt: f64) -> f64 {
    let mut dev: Vec<f64> = dts.iter().map(|d| (d - dt).abs()).collect();
    let sigma = if dev.is_empty() {
        0.0
    } else {
        1.4826 * crate::prefilter::median_in_place(&mut dev)
    };
    (GAP_STEP * dt).max(dt + GAP_JITTER_SIGMAS * sigma)
}

/// A log's sampling clock: its median period and the step that makes a gap.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Period {
    /// Median sample period, s.
    pub dt: f64,
    /// Steps over this (s) are gaps ([`gap_limit`]).
    pub gap_s: f64,
}

/// See [`GAP_STEP`].
pub const SHORT_STEP: f64 = 0.5;

/// The median sample period of increasing times and the gap limit. Gaps (steps over
/// [`gap_limit`]: lost samples) are allowed, and [`gaps`] finds them; a median that is not positive, more
/// than [`MAX_IRREGULAR_FRACTION`] of the steps under half the period, or gaps that hold
/// more than half of the log's time (samples stamped on arrival, in bursts: a USB or
/// radio link's packets) are an error.
pub(crate) fn sample_period(t: &[f64]) -> Result<Period, Error> {
    if t.len() < 2 {
        return Err(Error::Detect(DetectError::BadLog {
            reason: format!("{} sample times: no sample period", t.len()),
        }));
    }
    let dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let dt = crate::prefilter::median_in_place(&mut dts.clone());
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(Error::Detect(DetectError::BadLog {
            reason: format!("the median time step is {dt} s; times must increase"),
        }));
    }
    let is_short = |d: &f64| *d < SHORT_STEP * dt;
    let short = dts.iter().filter(|d| is_short(d)).count();
    if short as f64 > MAX_IRREGULAR_FRACTION * dts.len() as f64 {
        let k = dts.iter().position(is_short).unwrap_or(0);
        return Err(Error::Detect(DetectError::BadLog {
            reason: format!(
                "irregular sampling: {} of {} steps are under half the log's period of {} s \
                 (the first at t = {} s: {} s); is the time column the sampling time? \
                 If not, {}, or resample the log",
                short,
                dts.len(),
                crate::error::short(dt),
                crate::error::short(t[k]),
                crate::error::short(dts[k]),
                crate::hint::Hint::TimesFromRate
            ),
        }));
    }
    let span = t[t.len() - 1] - t[0];
    let gap_s = gap_limit(&dts, dt);
    let in_gaps: f64 = dts.iter().filter(|&&d| d > gap_s).sum();
    if in_gaps > 0.5 * span {
        return Err(Error::Detect(DetectError::BadLog {
            reason: format!(
                "the samples come in bursts: {:.0} % of the log's {span:.3} s lies in steps over \
                 {:.1} times its median period of {} s, so the times are arrival times, \
                 not sampling times; {}",
                100.0 * in_gaps / span,
                gap_s / dt,
                crate::error::short(dt),
                crate::hint::Hint::TimesFromRate
            ),
        }));
    }
    Ok(Period { dt, gap_s })
}

/// A hole in a log's time column: more than [`GAP_STEP`] sample periods between two
/// samples (samples lost by the logger or its link).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Gap {
    /// Index of the last sample before the hole.
    pub before: usize,
    /// Time of that sample, s.
    pub t: f64,
    /// Length of the hole, s (the step between the two samples).
    pub length_s: f64,
}

/// The gaps of a log's times `t` (s): every step over [`gap_limit`] (1.5 median
/// periods for a clock that does not jitter; none when the times have no period: see [`Detector::detect`]'s errors).
/// [`Detector::detect`] allows them but lets no still interval run across one, since
/// the sensor may have moved while nothing was recorded (a pose is found on both sides
/// and merged only when its levels agree).
///
/// # Example
/// ```
/// use twelve_pos::detect::gaps;
/// // 100 Hz with 50 ms lost after the tenth sample.
/// let t: Vec<f64> = (0..40).map(|k| k as f64 * 0.01 + if k >= 10 { 0.05 } else { 0.0 }).collect();
/// let g = gaps(&t);
/// assert_eq!((g.len(), g[0].before), (1, 9));
/// assert!((g[0].length_s - 0.06).abs() < 1e-9);
/// assert!(gaps(&[]).is_empty() && gaps(&[0.0]).is_empty());
/// ```
pub fn gaps(t: &[f64]) -> Vec<Gap> {
    sample_period(t).map_or_else(|_| Vec::new(), |p| gaps_at(t, p.gap_s))
}

/// [`gaps`] for a known gap limit `gap_s` (s).
pub(super) fn gaps_at(t: &[f64], gap_s: f64) -> Vec<Gap> {
    t.windows(2)
        .enumerate()
        .filter(|(_, w)| w[1] - w[0] > gap_s)
        .map(|(k, w)| Gap {
            before: k,
            t: w[0],
            length_s: w[1] - w[0],
        })
        .collect()
}
