//! Calibrations that cannot be written as asked.

/// A calibration that cannot be written as asked: an unknown format, a format whose
/// content the calibration lacks, units that do not fit, or a report that cannot be drawn.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum ExportError {
    /// An unknown or unsupported calibration format name.
    #[error("unknown or unsupported format '{name}'; formats: {known}")]
    InvalidFormat {
        /// The name given.
        name: String,
        /// The names that work here.
        known: String,
    },
    /// The calibration lacks what the format holds (a gyroscope file without a
    /// gyroscope calibration).
    #[error("{format}: {reason}")]
    NothingToExport {
        /// The format's name.
        format: String,
        /// What is missing, and how to get it.
        reason: String,
    },
    /// A calibration whose units do not fit the target format.
    #[error("{what}: {expected}")]
    UnitMismatch {
        /// What was found.
        what: String,
        /// What the format needs.
        expected: String,
    },
    /// The calibration report cannot be drawn for this calibration (not an
    /// orientation-free fit, or levels that are not the fit's).
    #[error("report: {reason}")]
    Report {
        /// What does not fit.
        reason: String,
    },
}
