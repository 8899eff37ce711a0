//! A generic regularized particle filter (skeleton; filled in by the RPF issue).
#![forbid(unsafe_code)]
#![deny(missing_docs)]

/// Errors of the particle filter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A setting is outside its allowed range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidSetting {
        /// Name of the setting.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What is allowed.
        reason: &'static str,
    },
}
