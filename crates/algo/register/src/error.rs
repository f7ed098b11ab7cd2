//! The one error type of the crate: invalid input or configuration.
//!
//! Numerical outcomes (not converged, degenerate geometry) are fields of the
//! results, never errors.

use f2e_geom::GeomError;

/// What can go wrong before registration can even start.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum RegisterError {
    /// A cloud (or depth map) has no usable points. Check the depth range,
    /// the region of interest, or where the cloud came from.
    #[error("{0} is empty")]
    Empty(&'static str),
    /// A cloud has too few points for the requested step.
    #[error("{what} has {got} points, at least {needed} are needed")]
    TooFewPoints {
        /// Which cloud.
        what: &'static str,
        /// How many points it has.
        got: usize,
        /// The minimum.
        needed: usize,
    },
    /// A step needs normals the cloud does not carry; estimate them first
    /// (see [`crate::depth_to_cloud`] or [`crate::prepare`]).
    #[error("{0} has no normals")]
    MissingNormals(&'static str),
    /// Coloured ICP needs per-point colours on both clouds.
    #[error("{0} has no colours")]
    MissingColors(&'static str),
    /// Two arrays that must agree in length do not (depth size, image size,
    /// feature count against point count).
    #[error("size mismatch: {what} is {got}, expected {expected}")]
    SizeMismatch {
        /// Which array.
        what: &'static str,
        /// Its size.
        got: String,
        /// The size it should have.
        expected: String,
    },
    /// A value that must be finite is not (points, normals, the initial guess).
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// A configuration value outside its valid range; the message names it.
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    /// An error from the geometry core (camera, voxel grid).
    #[error(transparent)]
    Geom(#[from] GeomError),
}
