//! Errors of the pipeline: each names the stage that failed.

/// What can stop a reconstruction.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// The configuration file is not valid TOML for [`crate::Config`], or names an unknown key.
    #[error("configuration: {0}")]
    Config(String),
    /// The recording (or a result folder) could not be read or written.
    #[error(transparent)]
    Io(#[from] f2e_io::IoError),
    /// A stage failed; the message says which and why.
    #[error("{stage}: {message}")]
    Stage {
        /// The stage (`trajectory`, `tsdf`, `ear model`, `earplug`, `mould`).
        stage: &'static str,
        /// What went wrong.
        message: String,
    },
    /// A file-system operation on the output folder failed.
    #[error("{path}: {source}")]
    File {
        /// The path involved.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
}

impl PipelineError {
    /// A stage failure.
    pub fn stage(stage: &'static str, err: impl std::fmt::Display) -> Self {
        Self::Stage {
            stage,
            message: err.to_string(),
        }
    }
}
