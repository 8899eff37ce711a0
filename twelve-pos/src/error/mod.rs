//! The crate's errors, by concern: a file that cannot be read or written
//! ([`FileError`]), data a solver cannot use ([`SolveError`]), a log the detector
//! cannot use ([`DetectError`]), a noise recording ([`NoiseError`]), an export
//! ([`ExportError`]) and a temperature sweep ([`ThermalError`](crate::thermal::ThermalError)),
//! each converted (`From`) into the one [`Error`] that every function returns.

mod detect;
mod export;
mod file;
mod noise;
mod solve;

pub use detect::DetectError;
pub use export::ExportError;
pub use file::FileError;
pub use noise::NoiseError;
pub use solve::SolveError;

/// Errors of the `twelve-pos` crate. Positions are reported **1-based**, as in the files.
///
/// One variant per concern, each holding that concern's enum: match on
/// `Error::Solve(SolveError::TooFewPositions { .. })` for a solver's input, on
/// `Error::File(_)` for a file that cannot be read or written (malformed text, a
/// missing file, an implausible time column, with the path, line and column). A setting
/// outside its range is [`InvalidSetting`](Error::InvalidSetting) whichever part it
/// configures. The messages are the concern's own (`#[error(transparent)]`).
///
/// # Example
/// ```
/// use twelve_pos::{Error, SolveError, solver::{LeastSquares, Solver}};
/// match LeastSquares::default().solve(&[]) {
///     Err(Error::Solve(SolveError::TooFewPositions { needed, .. })) => assert_eq!(needed, 4),
///     other => panic!("{other:?}"),
/// }
/// ```
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file (or named stream) that cannot be read or written as asked.
    #[error(transparent)]
    File(#[from] FileError),
    /// Samples, positions or a fit a solver cannot use.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A continuous log the detector cannot use.
    #[error(transparent)]
    Detect(#[from] DetectError),
    /// A recording that cannot be analysed for noise.
    #[error(transparent)]
    Noise(#[from] NoiseError),
    /// A calibration that cannot be written as asked.
    #[error(transparent)]
    Export(#[from] ExportError),
    /// A temperature sweep or its correction ([`thermal`](crate::thermal)).
    #[error(transparent)]
    Thermal(#[from] crate::thermal::ThermalError),
    /// A setting is outside its allowed range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidSetting {
        /// Name of the setting.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What is allowed.
        reason: String,
    },
    /// An error of the underlying error model (e.g. a singular estimated `K`).
    #[error(transparent)]
    Model(#[from] accel_model::Error),
    /// An error of the particle filter.
    #[error(transparent)]
    Filter(#[from] rpf::Error),
}

impl Error {
    /// The hints (ways out) this error's message holds: see [`crate::hint`].
    pub fn hints(&self) -> Vec<crate::hint::Hint> {
        crate::hint::Hint::in_text(&self.to_string())
    }
}

/// A number for a message: as written when it is short (`0.01`, `250`), in scientific
/// notation with 4 significant digits otherwise (`1.0000e308`, not 309 digits).
pub(crate) fn short(v: f64) -> String {
    let plain = v.to_string();
    if plain.len() <= 12 {
        plain
    } else {
        format!("{v:.4e}")
    }
}
