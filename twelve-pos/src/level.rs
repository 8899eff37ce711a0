use nalgebra::Vector3;
use rayon::prelude::*;

use crate::{Error, PositionTable, prefilter::Prefilter};

/// One static position reduced to a level: what solvers see.
///
/// All vectors are per axis (x, y, z) in **sensor units**.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// Ideal specific force in g (sensor frame) if the position is known, `None` for a
    /// hand-placed pose or a detected still interval.
    pub reference: Option<Vector3<f64>>,
    /// Estimated output level `A`.
    pub mean: Vector3<f64>,
    /// Standard error of `mean`.
    pub std_error: Vector3<f64>,
    /// The prefilter's estimate of the per-sample noise standard deviation.
    pub spread: Vector3<f64>,
    /// Number of raw samples behind the level.
    pub count: usize,
}

impl Level {
    /// A level with a known reference, from a mean and its standard error, for callers
    /// who have their own averages. `spread` is set to `std_error * sqrt(count)`.
    pub fn from_mean(
        reference: Option<Vector3<f64>>,
        mean: Vector3<f64>,
        std_error: Vector3<f64>,
        count: usize,
    ) -> Self {
        Self {
            reference,
            mean,
            std_error,
            spread: std_error * (count as f64).sqrt(),
            count,
        }
    }
}

/// Reduces each position's raw samples to a [`Level`] with `prefilter`, positions in
/// parallel (rayon). With a table, `samples[p]` must belong to table position `p` and the
/// levels carry its reference force.
///
/// # Errors
/// [`Error::MissingPosition`] when `samples` has fewer positions than the table (or more),
/// [`Error::EmptyPosition`], [`Error::NonFinite`] (1-based position and sample), and the
/// prefilter's own errors.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use twelve_pos::{levels, prefilter::Mean};
/// let samples = vec![vec![Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.0, 0.0, 1.2)]];
/// let lv = levels(&Mean, &samples, None)?;
/// assert!((lv[0].mean.z - 1.1).abs() < 1e-12);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn levels<P: Prefilter + ?Sized>(
    prefilter: &P,
    samples: &[Vec<Vector3<f64>>],
    table: Option<&PositionTable>,
) -> Result<Vec<Level>, Error> {
    if let Some(t) = table
        && samples.len() != t.len()
    {
        return Err(Error::MissingPosition {
            position: samples.len().min(t.len()) + 1,
            expected: t.len(),
        });
    }
    for (p, s) in samples.iter().enumerate() {
        validate_samples(p, s)?;
    }
    samples
        .par_iter()
        .enumerate()
        .map(|(p, s)| {
            let mut level = prefilter.estimate(p as u64, s)?;
            level.reference = table.map(|t| t.forces()[p]);
            Ok(level)
        })
        .collect()
}

/// Checks one position's samples: non-empty and finite. `p` is 0-based.
pub(crate) fn validate_samples(p: usize, samples: &[Vector3<f64>]) -> Result<(), Error> {
    if samples.is_empty() {
        return Err(Error::EmptyPosition { position: p + 1 });
    }
    for (i, a) in samples.iter().enumerate() {
        if let Some(axis) = (0..3).find(|&k| !a[k].is_finite()) {
            return Err(Error::NonFinite {
                position: p + 1,
                sample: i + 1,
                axis: ['x', 'y', 'z'][axis],
            });
        }
    }
    Ok(())
}
