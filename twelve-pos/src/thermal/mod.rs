//! Temperature: each axis's offset change against temperature, from one still recording
//! through a temperature sweep (any orientation; one is enough).
//!
//! **Model.** Per axis, the reading's change from its value at the reference temperature
//! `T_ref` (the sweep's median unless given), `T` the sensed temperature in degC:
//! - **polynomial** (PX4's and ArduPilot's model): `d = sum_{k=1..p} c_k (T - T_ref)^k`;
//! - **rate term**: `d = sum c_k (T - T_ref)^k + l (T - T_f) / tau`, where `T_f` is `T`
//!   through a first-order lag of time constant `tau` ([`lagged`]); `(T - T_f) / tau` is
//!   the rate of temperature change (degC/s) smoothed over `tau`, so a sensor that reads
//!   differently heating and cooling at the same `T` (a thermal lag) is followed;
//! - **delay**: `d = sum c_k (T_f - T_ref)^k`: the sensing element is at the lagged
//!   temperature `T_f`, `tau` fitted.
//!
//! The correction subtracts `d`, so a calibration made near `T_ref` stays valid across
//! the sweep. Units are the sensor's (raw) per degC^k; `l` in sensor units per degC/s.
//!
//! **Blocks.** The recording is reduced to block means of [`BLOCK_S`] (1 s): a sweep
//! lasts hours, and neighbouring samples are not independent anyway. The lagged
//! temperatures are computed on every sample first, as the correction does.
//!
//! **Choice, by held-out chunks.** Every order `p` = 0..=`max_order`, without a lag
//! term, with a rate term or a delay (each `tau` of [`LAG_TAUS_S`]), is scored by
//! predicting ten-minute chunks of the sweep, dealt to five folds in turn, from the rest
//! (never random samples: neighbouring samples share their error). Chunks, not whole
//! legs: a held-out leg is an extrapolation in temperature, and a fit to one direction
//! alone cannot tell a lag from an offset. The lowest held-out rms wins, but a lag only
//! where it beats the best polynomial by [`LAG_MARGIN`] (20 %): a drift between a
//! heating and a cooling leg reads as a lag, and only a large lag is told from it. The
//! legs (where the temperature rises or falls) are found for the hysteresis and the
//! report. The best polynomial without lag is kept beside it ([`AxisFit::firmware`]):
//! it is what PX4 and ArduPilot can apply ([`firmware`]).
//!
//! **Uncertainty.** The coefficients' covariance from the residuals, inflated by their
//! serial correlation (the long-run variance over the variance, by batch means of 1 to
//! 1,000 blocks: a slow drift counts), propagated to the correction over the swept range at a steady
//! temperature: the largest sd is [`AxisFit::correction_sd`].
//!
//! **Refused** (with what to record): a sweep under [`MIN_SPAN_C`] (10 degC), a sensor
//! that moved: the accelerometer's 10 s residual from the fit turns gravity by more than
//! [`MAX_TILT_DEG`], or the gyroscope's exceeds [`MAX_RATE_RAD_S`]; both are residuals
//! from the temperature model, so an offset that moves with temperature is not taken for
//! a move. A temperature outside `[t_min_c, t_max_c]` is corrected at the range's end
//! and counted ([`Outside`]), as both autopilots do, or refused ([`OutsideRange::Refuse`]):
//! never extrapolated.
//!
//! # Example
//! ```
//! use twelve_pos::thermal::{fit_sweep, sim::ChamberCycle, Sensor, OutsideRange, SweepSettings};
//! let cycle = ChamberCycle { rate_hz: 1.0, ..ChamberCycle::default() };
//! let rec = cycle.record(7);
//! let cal = fit_sweep(&rec.t, &rec.temp_c, &rec.accel, None, SweepSettings::default())?;
//! let mut a = rec.accel.clone();
//! cal.correct_series(Sensor::Accelerometer, &rec.t, &rec.temp_c, &mut a, OutsideRange::Clamp)?;
//! // z moved by tens of mg over the sweep; corrected it stays within a few mg.
//! let spread = |v: &[twelve_pos::nalgebra::Vector3<f64>]| {
//!     let z: Vec<f64> = v.iter().map(|s| s.z).collect();
//!     z.iter().cloned().fold(f64::MIN, f64::max) - z.iter().cloned().fold(f64::MAX, f64::min)
//! };
//! assert!(spread(&a) < 0.5 * spread(&rec.accel));
//! # Ok::<(), twelve_pos::Error>(())
//! ```

mod error;
pub mod firmware;
mod fit;
mod lag;
#[cfg(feature = "report")]
pub mod plot;
pub mod sim;
#[cfg(test)]
mod tests;

use nalgebra::Vector3;

pub use error::ThermalError;
pub use fit::{LAG_MARGIN, fit_sweep};
pub use lag::{LAG_TAUS_S, lagged};

/// Block length the recording is averaged over before fitting, s (1).
pub const BLOCK_S: f64 = 1.0;
/// Smallest temperature span accepted, degC (10).
pub const MIN_SPAN_C: f64 = 10.0;
/// Largest angle by which the accelerometer's 10 s residual from the temperature model
/// may turn gravity, degrees (2): more, the sensor moved.
pub const MAX_TILT_DEG: f64 = 2.0;
/// Largest 10 s gyroscope residual from the temperature model, rad/s (0.02, about 1
/// deg/s): more, it turned.
pub const MAX_RATE_RAD_S: f64 = 0.02;
/// A leg shorter than this span is merged into its neighbour, degC (2).
pub const MIN_LEG_C: f64 = 2.0;

/// How an axis follows a lag of the sensed temperature, when it does.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Lag {
    /// `+ coefficient (T - T_f) / tau`: sensor units per degC/s.
    Rate {
        /// Time constant of `T_f`, s.
        tau_s: f64,
        /// Sensor units per degC/s.
        coefficient: f64,
    },
    /// The polynomial is of `T_f`, not `T`.
    Delay {
        /// Time constant of `T_f`, s.
        tau_s: f64,
    },
}

impl Lag {
    /// The lag's time constant, s.
    pub fn tau_s(&self) -> f64 {
        match *self {
            Lag::Rate { tau_s, .. } | Lag::Delay { tau_s } => tau_s,
        }
    }
}

/// One axis's offset change against temperature.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct AxisFit {
    /// `c_1 .. c_p` (sensor units per degC^k); empty for order 0 (no temperature effect
    /// that predicts held-out blocks).
    pub coefficients: Vec<f64>,
    /// The lag, when kept.
    pub lag: Option<Lag>,
    /// The reading at the reference temperature, steady (sensor units): the offset the
    /// change is relative to.
    pub at_reference: f64,
    /// `c_1, c_2, c_3` of the best polynomial without lag (order by the same held-out
    /// blocks, unused orders 0): what PX4 and ArduPilot apply.
    pub firmware: [f64; 3],
    /// Held-out rms residual of the chosen model (sensor units).
    pub held_out_rms: f64,
    /// Held-out rms of [`firmware`](Self::firmware).
    pub held_out_rms_firmware: f64,
    /// Held-out rms of the third-order polynomial without lag (PX4's model).
    pub held_out_rms_cubic: f64,
    /// Held-out rms with no correction (the reading's own spread about its mean).
    pub held_out_rms_none: f64,
    /// Largest sd of the correction over the swept range (sensor units).
    pub correction_sd: f64,
    /// Largest |heating - cooling| difference of the block means at the same temperature
    /// (2 degC bins that hold both), sensor units; `None` without both directions.
    pub hysteresis: Option<f64>,
}

impl AxisFit {
    /// The offset change (sensor units) at sensed temperature `temp_c` and lagged
    /// temperature `lagged_c` (this axis's `T_f`; ignored without a lag), relative to
    /// `reference_c` (degC).
    pub fn change(&self, reference_c: f64, temp_c: f64, lagged_c: f64) -> f64 {
        let (x, extra) = match self.lag {
            None => (temp_c - reference_c, 0.0),
            Some(Lag::Rate { tau_s, coefficient }) => (
                temp_c - reference_c,
                coefficient * (temp_c - lagged_c) / tau_s,
            ),
            Some(Lag::Delay { .. }) => (lagged_c - reference_c, 0.0),
        };
        polynomial(&self.coefficients, x) + extra
    }

    /// The change of [`firmware`](Self::firmware) at `temp_c`.
    pub fn firmware_change(&self, reference_c: f64, temp_c: f64) -> f64 {
        polynomial(&self.firmware, temp_c - reference_c)
    }
}

/// `sum_k c[k] x^(k+1)`.
fn polynomial(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, ck| (acc + ck) * x)
}

/// A run of the sweep where the temperature rose (heating) or fell (cooling).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct Leg {
    /// Its first sample's time, s (the recording's clock).
    pub start_s: f64,
    /// Its last sample's time, s.
    pub end_s: f64,
    /// Heating (`true`) or cooling.
    pub heating: bool,
    /// Temperature at its start (1 s block mean), degC.
    pub from_c: f64,
    /// At its end, degC.
    pub to_c: f64,
}

/// A temperature calibration from one sweep.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct ThermalCalibration {
    /// Reference temperature, degC: the change is zero there.
    pub reference_c: f64,
    /// Lowest sensed temperature of the sweep, degC.
    pub t_min_c: f64,
    /// Highest, degC.
    pub t_max_c: f64,
    /// The legs found: where the temperature rose or fell.
    pub legs: Vec<Leg>,
    /// Per accelerometer axis.
    pub accel: Vec<AxisFit>,
    /// Per gyroscope axis, when given.
    pub gyro: Option<Vec<AxisFit>>,
}

/// Which sensor's fits to apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sensor {
    /// [`ThermalCalibration::accel`].
    Accelerometer,
    /// [`ThermalCalibration::gyro`].
    Gyroscope,
}

/// What to do with a temperature outside the swept range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OutsideRange {
    /// Correct at the nearest end of the range (PX4 and ArduPilot do) and count it.
    #[default]
    Clamp,
    /// Refuse ([`ThermalError::OutsideRange`]).
    Refuse,
}

/// The samples a correction held at the range's end.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outside {
    /// How many.
    pub count: usize,
    /// The lowest sensed temperature met, degC.
    pub lowest_c: f64,
    /// The highest, degC.
    pub highest_c: f64,
}

impl ThermalCalibration {
    /// The fits of `sensor`.
    ///
    /// # Errors
    /// [`ThermalError::NoGyroscope`] for a gyroscope the sweep did not have.
    pub fn fits(&self, sensor: Sensor) -> Result<&[AxisFit], ThermalError> {
        match sensor {
            Sensor::Accelerometer => Ok(&self.accel),
            Sensor::Gyroscope => self.gyro.as_deref().ok_or(ThermalError::NoGyroscope),
        }
    }

    /// Removes the offset change from every reading of `sensor` in place: samples at
    /// times `t` (s, increasing) and sensed temperatures `temp_c` (degC). The lagged
    /// temperatures are computed from this series ([`lagged`]), so give the whole
    /// recording, not single samples. Returns the samples outside the swept range (held
    /// at its end with [`OutsideRange::Clamp`]).
    ///
    /// # Errors
    /// [`ThermalError::Mismatched`], [`ThermalError::NotFinite`],
    /// [`ThermalError::TimeNotIncreasing`], [`ThermalError::NoGyroscope`], and
    /// [`ThermalError::OutsideRange`] with [`OutsideRange::Refuse`].
    pub fn correct_series(
        &self,
        sensor: Sensor,
        t: &[f64],
        temp_c: &[f64],
        readings: &mut [Vector3<f64>],
        outside: OutsideRange,
    ) -> Result<Outside, ThermalError> {
        let fits = self.fits(sensor)?;
        check_series(t, temp_c, readings.len(), sensor)?;
        if let Some(k) = (0..readings.len()).find(|&k| !readings[k].iter().all(|v| v.is_finite())) {
            return Err(ThermalError::NotFinite {
                sample: k,
                what: reading_name(sensor),
            });
        }
        let mut seen = Outside {
            count: 0,
            lowest_c: f64::INFINITY,
            highest_c: f64::NEG_INFINITY,
        };
        let held: Vec<f64> = temp_c
            .iter()
            .map(|&c| c.clamp(self.t_min_c, self.t_max_c))
            .collect();
        for (k, &c) in temp_c.iter().enumerate() {
            seen.lowest_c = seen.lowest_c.min(c);
            seen.highest_c = seen.highest_c.max(c);
            if c != held[k] {
                if outside == OutsideRange::Refuse {
                    return Err(ThermalError::OutsideRange {
                        sample: k,
                        temp_c: c,
                        t_min_c: self.t_min_c,
                        t_max_c: self.t_max_c,
                    });
                }
                seen.count += 1;
            }
        }
        for (axis, fit) in fits.iter().enumerate().take(3) {
            // The lag filter runs on the held temperature: what the fit saw, at most.
            let lag = fit.lag.map(|l| lagged(t, &held, l.tau_s()));
            for (k, r) in readings.iter_mut().enumerate() {
                let f = lag.as_ref().map_or(held[k], |v| v[k]);
                r[axis] -= fit.change(self.reference_c, held[k], f);
            }
        }
        Ok(seen)
    }
}

/// The name of a sensor's readings in messages.
fn reading_name(sensor: Sensor) -> &'static str {
    match sensor {
        Sensor::Accelerometer => "accelerometer reading",
        Sensor::Gyroscope => "gyroscope reading",
    }
}

/// Times and temperatures for `n` readings: equal lengths, finite, times increasing.
fn check_series(t: &[f64], temp_c: &[f64], n: usize, sensor: Sensor) -> Result<(), ThermalError> {
    for (what, got) in [("temperatures", temp_c.len()), (reading_name(sensor), n)] {
        if got != t.len() {
            return Err(ThermalError::Mismatched {
                what,
                got,
                expected: t.len(),
            });
        }
    }
    for k in 0..t.len() {
        if !t[k].is_finite() {
            return Err(ThermalError::NotFinite {
                sample: k,
                what: "time",
            });
        }
        if !temp_c[k].is_finite() {
            return Err(ThermalError::NotFinite {
                sample: k,
                what: "temperature",
            });
        }
        if k > 0 && t[k] <= t[k - 1] {
            return Err(ThermalError::TimeNotIncreasing { sample: k });
        }
    }
    Ok(())
}

/// Settings of [`fit_sweep`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SweepSettings {
    /// Highest polynomial order tried (default 3, PX4's and ArduPilot's).
    pub max_order: usize,
    /// The reference temperature, degC (default: the sweep's median).
    pub reference_c: Option<f64>,
    /// Whether lag terms are tried (default `true`).
    pub lag: bool,
}

impl Default for SweepSettings {
    fn default() -> Self {
        Self {
            max_order: 3,
            reference_c: None,
            lag: true,
        }
    }
}

impl SweepSettings {
    /// The highest order tried, 0..=5.
    ///
    /// # Errors
    /// [`ThermalError::Setting`] above 5 (a higher order only fits the noise).
    pub fn with_max_order(mut self, p: usize) -> Result<Self, ThermalError> {
        if p > 5 {
            return Err(ThermalError::Setting {
                name: "max_order",
                value: p as f64,
                allowed: "0..=5 (higher orders fit the noise of a sweep)",
            });
        }
        self.max_order = p;
        Ok(self)
    }

    /// The reference temperature, degC.
    ///
    /// # Errors
    /// [`ThermalError::Setting`] when not finite.
    pub fn with_reference_c(mut self, c: f64) -> Result<Self, ThermalError> {
        if !c.is_finite() {
            return Err(ThermalError::Setting {
                name: "reference_c",
                value: c,
                allowed: "a finite temperature in degC",
            });
        }
        self.reference_c = Some(c);
        Ok(self)
    }

    /// Whether lag terms are tried.
    #[must_use]
    pub fn with_lag(mut self, lag: bool) -> Self {
        self.lag = lag;
        self
    }
}
