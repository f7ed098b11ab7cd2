//! Errors of the robot crate.

/// What can go wrong with robot input data. Numerical outcomes (IK not
/// converged) are fields of the results, not errors.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum RobotError {
    /// A joint vector, pose or parameter is NaN or infinite.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// Too few motions for hand-eye calibration (it needs at least 2 with
    /// non-parallel rotation axes).
    #[error("{what}: need at least {needed}, got {got}")]
    TooFew {
        /// Which input.
        what: &'static str,
        /// How many are needed.
        needed: usize,
        /// How many were given.
        got: usize,
    },
    /// The motions cannot determine the calibration (all rotation axes
    /// parallel, or no rotation). Record motions about different axes.
    #[error("degenerate input: {0}")]
    Degenerate(String),
    /// A parameter outside its valid range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
}
