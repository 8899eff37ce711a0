//! A solver's input and result.

/// The samples, positions and levels a solver is given, and what it makes of them: the
/// data cannot be used as they are (not finite, empty, more or fewer positions than the
/// table), the positions do not determine the parameters, or the fit fails or is
/// implausible. Positions are **1-based**, as in the files.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum SolveError {
    /// A sample is NaN or infinite.
    #[error("position {position}, sample {sample}, axis {axis}: value is not finite")]
    NonFinite {
        /// 1-based position.
        position: usize,
        /// 1-based sample index within the position.
        sample: usize,
        /// `'x'`, `'y'` or `'z'`.
        axis: char,
    },
    /// A position has no samples.
    #[error("position {position} has no samples")]
    EmptyPosition {
        /// 1-based position.
        position: usize,
    },
    /// The data do not cover every position of the table.
    #[error(
        "position {position} of {expected} has no samples (the table in use has {expected} positions)"
    )]
    MissingPosition {
        /// 1-based position that is missing.
        position: usize,
        /// Number of positions the table has.
        expected: usize,
    },
    /// More sample series than the table has positions: which series belong to which
    /// position cannot be told.
    #[error(
        "{given} sample series for a table of {expected} positions: one series per table position, in order"
    )]
    ExtraPositions {
        /// Number of series given.
        given: usize,
        /// Number of positions the table has.
        expected: usize,
    },
    /// A level without a known reference force was given to a solver that needs one.
    #[error("level {position} has no reference specific force; this solver needs known positions")]
    NoReference {
        /// 1-based level index.
        position: usize,
    },
    /// Too few positions for the solver.
    #[error("{solver} needs at least {needed} position{}, got {got}; {advice}", if *needed == 1 { "" } else { "s" })]
    TooFewPositions {
        /// The solver's name.
        solver: &'static str,
        /// Minimum number.
        needed: usize,
        /// Number given.
        got: usize,
        /// What to record instead.
        advice: &'static str,
    },
    /// The positions do not determine the parameters (coplanar, repeated, badly spread).
    #[error("degenerate position set: {reason} (condition number {condition:.3e})")]
    DegenerateDesign {
        /// Condition number of the (unweighted) design.
        condition: f64,
        /// Why, and what to record instead.
        reason: String,
    },
    /// A closed-form solver did not find a position with the specific force it needs.
    #[error("{solver}: no position with reference {direction} g{context}")]
    MissingDirection {
        /// The solver's name.
        solver: &'static str,
        /// `"+x"`, `"-y"`, ...
        direction: &'static str,
        /// Where it looked (e.g. " in group 2").
        context: String,
    },
    /// The solver did not converge or could not produce a valid model.
    #[error("{solver} failed: {reason}")]
    SolverFailed {
        /// The solver's name.
        solver: &'static str,
        /// What happened and what to do.
        reason: String,
    },
    /// A result the data cannot support (see
    /// [`check_plausible`](crate::solver::check_plausible)): a scale factor not positive
    /// or not significant, or residuals far beyond placement error.
    #[error("implausible calibration: {reason}")]
    Implausible {
        /// What is wrong and the likely cause.
        reason: String,
    },
}
