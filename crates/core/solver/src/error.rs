//! Errors of the solver: bad input only. Numerical outcomes (not converged) are
//! fields of [`crate::SolveReport`].

/// What went wrong when building or solving a problem.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SolverError {
    /// A handle does not name a variable of this problem, or names one of a
    /// different type. Happens when handles from another `Problem` are mixed in.
    #[error("variable {0} is not in this problem or has another type")]
    UnknownVariable(usize),
    /// A factor id does not belong to this problem.
    #[error("factor {0} is not in this problem")]
    UnknownFactor(usize),
    /// A factor's information matrix has the wrong size, is not symmetric, not
    /// finite or has a negative eigenvalue.
    #[error("factor of kind `{kind}`: bad information matrix: {reason}")]
    BadInformation {
        /// The factor's kind.
        kind: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A factor returned a residual or Jacobian of the wrong shape or with
    /// non-finite entries.
    #[error("factor of kind `{kind}`: {reason}")]
    BadLinearization {
        /// The factor's kind.
        kind: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A variable's initial value has a non-finite component.
    #[error("variable {0} has a non-finite value")]
    NonFiniteValue(usize),
    /// A configuration value is out of range.
    #[error("bad solver configuration: {0}")]
    BadConfig(String),
    /// The normal equations could not be factorised even with the largest
    /// damping (only for marginals, which use no damping): the problem has a
    /// free gauge or an unconstrained variable.
    #[error("the information matrix is singular: fix a variable or add a prior ({0})")]
    Singular(String),
}
