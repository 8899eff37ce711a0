//! Still intervals on both sides of a gap: when they are one pose, and joining them.

use super::*;

/// Longest gap between two pieces of one pose that are merged, s. A hand's twitch or a
/// tremor burst lasts up to about a second (a simulated 1e-3 g tremor on a 1e-4 g sensor
/// cut one 5 s pose with a 1.04 s gap); the levels, not the gap, tell two poses apart.
pub const MERGE_GAP_S: f64 = 3.0;

/// Whether still interval `b` (after `a`) continues `a`: it starts less than
/// [`MERGE_GAP_S`] after `a` ends, and the two levels agree within the pieces' own
/// per-sample scatter (`|m_a - m_b|^2 <= s_a^2 + s_b^2`, summed over the axes), the test
/// of the whole-log rule without its check of the samples between (a stream has passed
/// them). Two poses differ by degrees (tens of mg); pieces of one by a fraction of its
/// noise.
pub fn continues(a: &StillInterval, b: &StillInterval) -> bool {
    let (la, lb) = (&a.level, &b.level);
    b.t_start - a.t_end < MERGE_GAP_S
        && one_level(
            &la.mean,
            la.spread.norm_squared(),
            &lb.mean,
            lb.spread.norm_squared(),
        )
}

/// Whether two pieces (means, per-sample variances summed over the axes) sit at one level:
/// `|m_a - m_b|^2 <= s_a^2 + s_b^2`, the test of [`continues`] and of the whole-log rule.
pub(super) fn one_level(ma: &Vector3<f64>, sa: f64, mb: &Vector3<f64>, sb: f64) -> bool {
    (ma - mb).norm_squared() <= sa + sb
}

/// `a` and the interval `b` that [`continues`] it, as one: from `a`'s first sample to
/// `b`'s last (the gap between inside), with the pieces' [pooled](Level::pooled) level
/// (the gap's samples, a twitch, are not in it).
pub fn joined(a: &StillInterval, b: &StillInterval) -> StillInterval {
    StillInterval {
        start: a.start,
        end: b.end,
        t_start: a.t_start,
        t_end: b.t_end,
        level: a.level.pooled(&b.level),
    }
}

/// Intervals of the initial-still rule (or any in time order) with each one that
/// [`continues`] the one before [`joined`] to it: what the live session reports, so that
/// a pose cut in two by a twitch is one pose, as under the whole-log rule. On the real
/// imu1 session the stream's first pose, cut after 4.3 s, becomes one pose again (22
/// poses, as `--log` finds).
pub fn merge_continued(intervals: &[StillInterval]) -> Vec<StillInterval> {
    let mut out: Vec<StillInterval> = Vec::with_capacity(intervals.len());
    for iv in intervals {
        push_or_join(&mut out, iv.clone());
    }
    out
}

/// Appends `iv` to `out`, or, when it [`continues`] the last interval, [`joined`] that one
/// to it; `true` when joined. One step of [`merge_continued`], for a stream (the live
/// session) that gets its intervals one at a time.
pub fn push_or_join(out: &mut Vec<StillInterval>, iv: StillInterval) -> bool {
    match out.last_mut() {
        Some(last) if continues(last, &iv) => {
            *last = joined(last, &iv);
            true
        }
        _ => {
            out.push(iv);
            false
        }
    }
}
