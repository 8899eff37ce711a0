/// Errors of the `accel-model` crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter was NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// Which parameter.
        what: &'static str,
    },
    /// The matrix `K` cannot be inverted reliably.
    #[error(
        "matrix K is singular or ill-conditioned (condition number {condition:.3e}, limit {limit:.1e})"
    )]
    SingularMatrix {
        /// 2-norm condition number (ratio of largest to smallest singular value).
        condition: f64,
        /// The largest condition number accepted.
        limit: f64,
    },
    /// A setting is outside its allowed range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Name of the setting.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What is allowed.
        reason: &'static str,
    },
}
