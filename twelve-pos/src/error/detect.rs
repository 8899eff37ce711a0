//! A log the detector cannot use.

/// A continuous log that the static detector (or the gyroscope's move finder) cannot use:
/// no still periods, too few poses or moves, a clock that is not a sampling clock.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum DetectError {
    /// A continuous log that static detection cannot use.
    #[error("unusable log: {reason}")]
    BadLog {
        /// What is wrong and what to record instead.
        reason: String,
    },
}
