//! Errors of the earplug and mould builders.

/// What can go wrong building an earplug or a mould.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EarplugError {
    /// The input mesh is empty, has bad indices or non-finite vertices. Check
    /// the file it came from.
    #[error("invalid input mesh: {0}")]
    InvalidMesh(String),
    /// A configuration value is out of its valid range (the message names it).
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    /// The ear anatomy (concha bowl, canal entrance) could not be found; give a
    /// hint (rough ear centre and outward direction) or check that the mesh is
    /// an ear model with skin-to-air normals.
    #[error("ear anatomy not found: {0}")]
    AnatomyNotFound(String),
    /// The solid came out empty, e.g. the anatomy does not match the mesh.
    #[error("empty solid: {0}")]
    EmptySolid(String),
    /// The output failed the printable-solid checks (never written silently).
    #[error("{what} failed the mesh checks: {failures}")]
    ChecksFailed {
        /// Which solid (earplug, mould half A, ...).
        what: String,
        /// The failed checks.
        failures: String,
    },
    /// Marching cubes rejected the grid (a bug or an absurd grid size).
    #[error("surface extraction failed: {0}")]
    Surface(#[from] f2e_surface::SurfaceError),
}
