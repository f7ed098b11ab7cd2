//! Errors of the fusion stage (bad input only).

/// What went wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FusionError {
    /// Fewer than two frames, or timestamps and clouds of different lengths.
    #[error("bad fusion input: {0}")]
    BadInput(String),
    /// A configuration value is out of range (the message names the field).
    #[error("bad fusion configuration: {0}")]
    BadConfig(String),
    /// Two consecutive frames could not be registered and no other source
    /// (robot, IMU) links them: the trajectory would fall apart.
    #[error(
        "frames {0} and {1} are linked by nothing: registration failed and no robot or IMU data"
    )]
    Disconnected(usize, usize),
    /// Registration failed on bad input.
    #[error("registration: {0}")]
    Register(#[from] f2e_register::RegisterError),
    /// The solver rejected the graph.
    #[error("solver: {0}")]
    Solver(#[from] f2e_solver::SolverError),
}
