//! Errors of the IMU crate.

/// What can go wrong with IMU input data. Numerical outcomes (a weak
/// correlation, a poorly conditioned calibration) are fields of the results,
/// not errors.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum ImuError {
    /// A measurement, pose or parameter is NaN or infinite. Check the decoder
    /// that produced it.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// Timestamps that must increase strictly do not (at the given index).
    /// Sort and de-duplicate the samples first.
    #[error("{what}: timestamps not strictly increasing at index {index}")]
    NotSorted {
        /// Which input.
        what: &'static str,
        /// The first offending index.
        index: usize,
    },
    /// The requested interval is empty or reversed (`t1_ns <= t0_ns`).
    #[error("empty interval: t0 = {t0_ns} ns, t1 = {t1_ns} ns")]
    EmptyInterval {
        /// Interval start.
        t0_ns: i64,
        /// Interval end.
        t1_ns: i64,
    },
    /// The samples do not cover the requested interval: there must be a sample
    /// at or before `t0_ns` and one at or after `t1_ns`.
    #[error(
        "IMU samples [{first_ns}, {last_ns}] ns do not cover the interval [{t0_ns}, {t1_ns}] ns"
    )]
    NotCovered {
        /// Interval start.
        t0_ns: i64,
        /// Interval end.
        t1_ns: i64,
        /// First sample time (0 if there are no samples).
        first_ns: i64,
        /// Last sample time (0 if there are no samples).
        last_ns: i64,
    },
    /// Too few inputs for the estimate.
    #[error("{what}: need at least {needed}, got {got}")]
    TooFew {
        /// Which input.
        what: &'static str,
        /// How many are needed.
        needed: usize,
        /// How many were given.
        got: usize,
    },
    /// The input cannot determine the estimate (parallel rotation axes, a
    /// constant signal, no overlap between signals). Record more varied motion.
    #[error("degenerate input: {0}")]
    Degenerate(String),
    /// A parameter outside its valid range (a non-positive `dt_s`, noise density or
    /// search range).
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
}
