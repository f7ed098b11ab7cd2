//! Errors of the geometry core.

/// What can go wrong when geometry is built from data.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum GeomError {
    /// A matrix that should be a rotation is not (not orthonormal, or reflection,
    /// or non-finite). Check where it came from; `So3::from_matrix_orthonormalized`
    /// accepts nearly-orthonormal input.
    #[error("not a rotation matrix: {0}")]
    NotARotation(String),
    /// A value that must be finite is NaN or infinite.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// Camera intrinsics that cannot describe a pinhole camera.
    #[error("invalid camera intrinsics: {0}")]
    InvalidIntrinsics(String),
    /// Array lengths that should agree do not.
    #[error("length mismatch: {what} has {got}, expected {expected}")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length it should have.
        expected: usize,
    },
    /// A size or parameter outside its valid range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
}
