//! [`SimError`]: what can go wrong when simulating.

/// Errors of the simulator.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A configuration value is out of range; the message names the field.
    #[error("invalid simulator configuration: {0}")]
    InvalidConfig(String),
    /// The robot cannot follow the requested arc (move the base, shorten the arc or change the distance).
    #[error("the Ned cannot reach the sweep: {0}")]
    Unreachable(String),
    /// The external mesh is unusable (empty, non-finite, wrong units).
    #[error("invalid scene mesh: {0}")]
    InvalidMesh(String),
    /// Writing the recording failed.
    #[error("writing the recording failed: {0}")]
    Write(String),
}
