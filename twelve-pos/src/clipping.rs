//! Poses whose reading sits at the sensor's limit: a saturated (clipped) axis reads its
//! full-scale value instead of gravity, and a fit through such a pose is wrong (a scale
//! 13 % off at a reduced chi-square of 3e5, no warning, before this check).

use nalgebra::Vector3;

use std::ops::Range;

/// A pose (a still interval's samples) with an axis at the log's extreme value.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Clipped {
    /// The pose's index in the list given.
    pub interval: usize,
    /// 0, 1, 2 for x, y, z.
    pub axis: usize,
    /// The extreme value it sits at (sensor units).
    pub value: f64,
    /// The share of the interval's samples at it.
    pub share: f64,
}

/// The poses (`samples[range]`, still intervals) clipped on an axis: the axis reaches the log's
/// largest (or smallest) value in at least 5 % of the interval's samples, and it does so
/// one-sidedly, more than three times as often as it reaches the interval's other
/// extreme (noise, however coarsely quantised, reaches both ends alike), or it never
/// leaves that value while another axis varies. The log's extremes are taken over all
/// samples, moves included: a still pose at the very largest reading of a session with
/// moves is at the sensor's limit.
///
/// # Example
/// ```
/// use twelve_pos::{clipping::clipped_poses, nalgebra::Vector3};
/// // z clipped at 1.5 (the noise above it cut), x and y noisy.
/// let s: Vec<Vector3<f64>> = (0..200)
///     .map(|k| Vector3::new((k % 7) as f64 * 1e-3, (k % 5) as f64 * 1e-3, (1.4 + (k % 9) as f64 * 0.02).min(1.5)))
///     .collect();
/// let c = clipped_poses(&s, &[0..200]);
/// assert_eq!((c.len(), c[0].axis, c[0].value), (1, 2, 1.5));
/// ```
pub fn clipped_poses(samples: &[Vector3<f64>], poses: &[Range<usize>]) -> Vec<Clipped> {
    let mut out = Vec::new();
    if samples.is_empty() {
        return out;
    }
    let extremes: Vec<(f64, f64)> = (0..3)
        .map(|a| {
            samples
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                    (lo.min(s[a]), hi.max(s[a]))
                })
        })
        .collect();
    for (k, r) in poses.iter().enumerate() {
        let Some(pose) = samples.get(r.start..r.end.min(samples.len())) else {
            continue;
        };
        let n = pose.len();
        if n < 10 {
            continue;
        }
        let varies = |a: usize| pose.iter().any(|s| s[a] != pose[0][a]);
        for axis in 0..3 {
            let (lo_all, hi_all) = extremes[axis];
            let (lo, hi) = pose
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), s| {
                    (l.min(s[axis]), h.max(s[axis]))
                });
            let count = |v: f64| pose.iter().filter(|s| s[axis] == v).count();
            let (at_hi, at_lo) = (count(hi), count(lo));
            let constant = hi == lo && (0..3).any(|b| b != axis && varies(b));
            let one_sided =
                |here: usize, there: usize| here as f64 >= 0.05 * n as f64 && here > 3 * there + 5;
            let found = if hi == hi_all && (constant || one_sided(at_hi, at_lo)) {
                Some((hi, at_hi))
            } else if lo == lo_all && (constant || one_sided(at_lo, at_hi)) {
                Some((lo, at_lo))
            } else {
                None
            };
            if let Some((value, count)) = found {
                out.push(Clipped {
                    interval: k,
                    axis,
                    value,
                    share: count as f64 / n as f64,
                });
            }
        }
    }
    out
}
