//! What a temperature sweep or its correction can get wrong, each with what to do.

/// Errors of [`fit_sweep`](super::fit_sweep) and of applying a
/// [`ThermalCalibration`](super::ThermalCalibration). Converts into the crate's
/// [`Error`](crate::Error) (`Error::Thermal`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ThermalError {
    /// Times, temperatures and readings differ in length.
    #[error("{what}: {got} values for {expected} samples")]
    Mismatched {
        /// Which series.
        what: &'static str,
        /// Values given.
        got: usize,
        /// Samples (the times').
        expected: usize,
    },
    /// A time, temperature or reading that is NaN or infinite.
    #[error("sample {sample}: the {what} is not finite")]
    NotFinite {
        /// 0-based sample.
        sample: usize,
        /// `time`, `temperature`, `accelerometer reading` or `gyroscope reading`.
        what: &'static str,
    },
    /// Times that do not increase.
    #[error("sample {sample}: the time does not increase")]
    TimeNotIncreasing {
        /// 0-based sample.
        sample: usize,
    },
    /// The sweep spans too few degrees.
    #[error(
        "the sweep spans {span_c:.1} degC, under {min_c}: record the sensor still through at least {min_c} degC (better the whole operating range, heating and cooling)"
    )]
    SpanTooSmall {
        /// Span of the 1 s block means, degC.
        span_c: f64,
        /// The least accepted, degC.
        min_c: f64,
    },
    /// Too short to fit.
    #[error(
        "the sweep holds {blocks} blocks of 1 s, under {needed}: record the sweep for minutes to hours"
    )]
    TooShort {
        /// 1 s blocks.
        blocks: usize,
        /// The least accepted.
        needed: usize,
    },
    /// The gravity direction moved beyond what temperature explains.
    #[error(
        "the gravity direction moved by {tilt_deg:.1} deg at {at_s:.0} s beyond what temperature explains (more than {max_deg}): the sensor moved; fix it in one orientation for the whole sweep"
    )]
    Moved {
        /// Largest angle of the 10 s residual, degrees.
        tilt_deg: f64,
        /// When, s from the start.
        at_s: f64,
        /// The limit, degrees.
        max_deg: f64,
    },
    /// The gyroscope turned.
    #[error(
        "the gyroscope turned at {rate_rad_s:.3} rad/s at {at_s:.0} s beyond what temperature explains (more than {max_rad_s}): the sensor moved; fix it for the whole sweep (or give the gyroscope's unit, if it is not rad/s)"
    )]
    Turned {
        /// Largest 10 s residual rate, rad/s.
        rate_rad_s: f64,
        /// When, s from the start.
        at_s: f64,
        /// The limit, rad/s.
        max_rad_s: f64,
    },
    /// A temperature outside the swept range, when asked to refuse rather than hold the
    /// correction at the range's end.
    #[error(
        "sample {sample}: {temp_c:.2} degC is outside the swept range {t_min_c:.2}..{t_max_c:.2} degC: the correction is not extrapolated"
    )]
    OutsideRange {
        /// 0-based sample.
        sample: usize,
        /// Its temperature, degC.
        temp_c: f64,
        /// The sweep's lowest temperature, degC.
        t_min_c: f64,
        /// Its highest, degC.
        t_max_c: f64,
    },
    /// A gyroscope correction asked of a calibration without one.
    #[error("the thermal calibration has no gyroscope: fit it from a sweep with gyroscope columns")]
    NoGyroscope,
    /// A setting outside its range.
    #[error("{name} = {value}: {allowed}")]
    Setting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// An export needs the readings in a unit this calibration does not say.
    #[error("{format} needs {needed}; this calibration's {sensor} is in '{units}'{advice}")]
    Units {
        /// The export.
        format: &'static str,
        /// `accelerometer` or `gyroscope`.
        sensor: &'static str,
        /// The unit it holds.
        units: String,
        /// What the export needs.
        needed: &'static str,
        /// What to do.
        advice: &'static str,
    },
}
