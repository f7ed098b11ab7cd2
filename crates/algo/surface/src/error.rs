//! The error type of f2e_surface: invalid input, never numerical outcomes.

/// What can go wrong when surfaces are built from data.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum SurfaceError {
    /// A configuration value is out of range (for example a non-positive
    /// voxel size, or a truncation band thinner than two voxels). The message
    /// names the field; fix the configuration.
    #[error("invalid surface configuration: {0}")]
    InvalidConfig(String),
    /// An array does not have the length its dimensions imply (a depth map
    /// shorter than `width * height`, an SDF grid shorter than `nx * ny * nz`).
    #[error("length mismatch: {what} has {got} values, expected {expected}")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length its dimensions imply.
        expected: usize,
    },
    /// A pose, origin or parameter that must be finite is NaN or infinite.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// The input is empty or too small for the operation (no cameras, a grid
    /// with fewer than two samples along an axis, an empty mesh).
    #[error("not enough input: {0}")]
    NotEnoughInput(String),
    /// The input geometry is out of the range the algorithm supports (for
    /// example a surface farther from the origin than the TSDF's voxel index
    /// range).
    #[error("input out of range: {0}")]
    OutOfRange(String),
}
