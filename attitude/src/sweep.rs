//! Calibration sweeps: tilt the sensor through known angles, compute the angle from the
//! raw output before calibration (nominal model) and after (calibrated model), and
//! tabulate the errors as the paper's Table 4 and Table 5 do.
//!
//! Angles are radians in the data; [`std::fmt::Display`] prints degrees.

use std::fmt;

use accel_model::{ErrorModel, sim::SensorSim};
use nalgebra::Vector3;
use rand::Rng;

use crate::Attitude;

/// Which angle a sweep varies (the other stays 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Axis {
    /// Rotation about x.
    Roll,
    /// Rotation about y.
    Pitch,
}

impl Axis {
    fn of(self, a: &Attitude) -> f64 {
        match self {
            Axis::Roll => a.roll,
            Axis::Pitch => a.pitch,
        }
    }

    fn attitude(self, angle: f64) -> Attitude {
        match self {
            Axis::Roll => Attitude::new(angle, 0.0),
            Axis::Pitch => Attitude::new(0.0, angle),
        }
    }
}

/// One sweep stop: the true angle (radians) and the raw output there (sensor units,
/// usually averaged over the stop).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPoint {
    /// True (turntable) angle, radians.
    pub input: f64,
    /// Raw output, sensor units.
    pub reading: Vector3<f64>,
}

/// One row of Table 4 (radians).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SweepRow {
    /// True angle.
    pub input: f64,
    /// Angle from the output corrected with the nominal model.
    pub before: f64,
    /// Angle from the output corrected with the calibration.
    pub after: f64,
}

impl SweepRow {
    /// |before - input|.
    pub fn error_before(&self) -> f64 {
        (self.before - self.input).abs()
    }
    /// |after - input|.
    pub fn error_after(&self) -> f64 {
        (self.after - self.input).abs()
    }
}

/// Table 4: per-angle outputs and absolute errors, before and after calibration.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct SweepTable {
    /// The angle swept.
    pub axis: Axis,
    /// One row per stop.
    pub rows: Vec<SweepRow>,
}

impl SweepTable {
    /// Evaluates `points` with the nominal model (`before`, e.g. identity for a sensor in g)
    /// and the calibrated one (`after`).
    ///
    /// # Example
    /// ```
    /// use accel_model::ErrorModel;
    /// use accel_attitude::{Attitude, sweep::{Axis, SweepPoint, SweepTable}};
    /// let truth = ErrorModel::new(nalgebra::Vector3::new(0.02, 0.0, 0.0), nalgebra::Matrix3::identity())?;
    /// let points: Vec<SweepPoint> = [-0.5f64, 0.0, 0.5].iter().map(|&p| SweepPoint {
    ///     input: p, reading: truth.measure(&Attitude::new(0.0, p).specific_force()) }).collect();
    /// let t = SweepTable::evaluate(Axis::Pitch, &points, &ErrorModel::identity(), &truth);
    /// assert!(t.mean_abs_after() < 1e-12 && t.mean_abs_before() > 0.01);
    /// # Ok::<(), accel_model::Error>(())
    /// ```
    pub fn evaluate(
        axis: Axis,
        points: &[SweepPoint],
        before: &ErrorModel,
        after: &ErrorModel,
    ) -> Self {
        let angle = |m: &ErrorModel, a: &Vector3<f64>| {
            axis.of(&Attitude::from_specific_force(&m.correct(a)))
        };
        let rows = points
            .iter()
            .map(|p| SweepRow {
                input: p.input,
                before: angle(before, &p.reading),
                after: angle(after, &p.reading),
            })
            .collect();
        Self { axis, rows }
    }

    /// Mean absolute error before calibration, radians (NaN for an empty table).
    pub fn mean_abs_before(&self) -> f64 {
        mean(self.rows.iter().map(SweepRow::error_before))
    }
    /// Mean absolute error after calibration, radians.
    pub fn mean_abs_after(&self) -> f64 {
        mean(self.rows.iter().map(SweepRow::error_after))
    }
    /// Root-mean-square error before calibration, radians.
    pub fn rmse_before(&self) -> f64 {
        mean(self.rows.iter().map(|r| r.error_before().powi(2))).sqrt()
    }
    /// Root-mean-square error after calibration, radians.
    pub fn rmse_after(&self) -> f64 {
        mean(self.rows.iter().map(|r| r.error_after().powi(2))).sqrt()
    }
}

fn mean(it: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = it.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    s / n as f64
}

impl fmt::Display for SweepTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self.axis {
            Axis::Roll => "roll",
            Axis::Pitch => "pitch",
        };
        writeln!(
            f,
            "| input {name} (deg) | before (deg) | after (deg) | abs error before (deg) | abs error after (deg) |"
        )?;
        writeln!(f, "|---:|---:|---:|---:|---:|")?;
        for r in &self.rows {
            writeln!(
                f,
                "| {:.0} | {:.2} | {:.2} | {:.2} | {:.2} |",
                r.input.to_degrees(),
                r.before.to_degrees(),
                r.after.to_degrees(),
                r.error_before().to_degrees(),
                r.error_after().to_degrees()
            )?;
        }
        writeln!(
            f,
            "| mean abs error | | | {:.2} | {:.2} |",
            self.mean_abs_before().to_degrees(),
            self.mean_abs_after().to_degrees()
        )
    }
}

/// Table 5: roll and pitch RMSE per method.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RmseTable {
    /// `(method, roll RMSE rad, pitch RMSE rad)`.
    pub rows: Vec<(String, f64, f64)>,
}

impl RmseTable {
    /// Adds a method evaluated on a roll sweep and a pitch sweep (the "after" columns).
    pub fn push(&mut self, method: impl Into<String>, roll: &SweepTable, pitch: &SweepTable) {
        self.rows
            .push((method.into(), roll.rmse_after(), pitch.rmse_after()));
    }
}

impl fmt::Display for RmseTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "| method | roll RMSE (deg) | pitch RMSE (deg) |")?;
        writeln!(f, "|---|---:|---:|")?;
        for (m, r, p) in &self.rows {
            writeln!(f, "| {m} | {:.3} | {:.3} |", r.to_degrees(), p.to_degrees())?;
        }
        Ok(())
    }
}

/// Simulates a sweep on a virtual turntable: at each angle (radians) the sensor is
/// held still for `samples` samples (with the simulator's noise, shocks and placement
/// error) and the mean raw output is recorded.
///
/// # Errors
/// The simulator's errors for invalid settings.
pub fn simulate<R: Rng + ?Sized>(
    sim: &SensorSim,
    axis: Axis,
    angles: &[f64],
    samples: usize,
    rng: &mut R,
) -> Result<Vec<SweepPoint>, accel_model::Error> {
    let forces: Vec<Vector3<f64>> = angles
        .iter()
        .map(|&a| axis.attitude(a).specific_force())
        .collect();
    let rec = sim.static_session(&forces, samples.max(1), rng)?;
    Ok(angles
        .iter()
        .zip(&rec.samples)
        .map(|(&input, s)| SweepPoint {
            input,
            reading: s.iter().sum::<Vector3<f64>>() / s.len() as f64,
        })
        .collect())
}

/// The paper's Table 4 stops: -60 to 60 degrees in 10 degree steps, in radians.
pub fn paper_angles() -> Vec<f64> {
    (-6..=6).map(|k| (10.0 * k as f64).to_radians()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;
    use rand::{SeedableRng, rngs::StdRng};

    #[test]
    fn bias_error_gives_expected_pitch_error() {
        // A pure x bias of beta g gives pitch error ~ beta cos(theta) rad for small beta.
        let beta = 0.01;
        let truth = ErrorModel::new(Vector3::new(beta, 0.0, 0.0), Matrix3::identity()).unwrap();
        let sim = SensorSim::new(truth.clone());
        let pts = simulate(
            &sim,
            Axis::Pitch,
            &paper_angles(),
            1,
            &mut StdRng::seed_from_u64(0),
        )
        .unwrap();
        let t = SweepTable::evaluate(Axis::Pitch, &pts, &ErrorModel::identity(), &truth);
        for r in &t.rows {
            let want = beta * r.input.cos();
            assert!(
                (r.error_before() - want).abs() < 2e-4,
                "{} {}",
                r.error_before(),
                want
            );
            assert!(r.error_after() < 1e-12);
        }
        assert!(t.to_string().contains("mean abs error"));
    }
}
