//! The continuous log that still detection, the live session and the log calibration
//! work on, and the largest reading any of them accepts. Its readers live in
//! [`io`](crate::io) (feature `io`), so that detection does not depend on them.

use nalgebra::Vector3;

/// A continuous log: sample times (s) and raw samples (sensor units). Build one from
/// your own data, or read one with `io::read_log` (feature `io`).
///
/// # Example
/// ```
/// use twelve_pos::{Log, nalgebra::Vector3};
/// // 1 s at rest, z axis up, at 100 Hz: specific force +1 g on z.
/// let log = Log {
///     t: (0..100).map(|i| i as f64 * 0.01).collect(),
///     samples: vec![Vector3::new(0.0, 0.0, 1.0); 100],
/// };
/// assert_eq!(log.t.len(), log.samples.len());
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Log {
    /// Time of each sample, seconds, strictly increasing.
    pub t: Vec<f64>,
    /// Raw output per sample, sensor units.
    pub samples: Vec<Vector3<f64>>,
}

/// Largest magnitude accepted in a sample cell, sensor units. No accelerometer output
/// reaches it (a 32-bit ADC tops out at 2.1e9 counts), while a value beyond it (1e308,
/// a corrupted cell) would overflow the solvers' sums into "singular K" far from its
/// cause; the readers reject it at its line and column instead.
pub const MAX_ABS_READING: f64 = 1e10;
