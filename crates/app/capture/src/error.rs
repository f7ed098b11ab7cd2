//! The crate's error type.

/// What can go wrong in the capture server, its storage or the replay client.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CaptureError {
    /// A file or socket operation failed; the message names the path or peer.
    #[error("{context}: {source}")]
    Io {
        /// What was being done (with the path).
        context: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A phone message broke the protocol (bad field, wrong size, bad order);
    /// the message says which rule.
    #[error("protocol: {0}")]
    Protocol(String),
    /// A label, side or capture kind that cannot name a folder safely.
    #[error("invalid scan name: {0}")]
    InvalidName(String),
    /// The pairing token was missing or wrong.
    #[error("pairing refused: {0}")]
    Unauthorized(String),
    /// The server is busy with this client's earlier messages; resend later.
    #[error("busy: {0}")]
    Busy(String),
    /// A recording folder could not be read for replay or listing.
    #[error("recording {path}: {message}")]
    Recording {
        /// The folder.
        path: String,
        /// What is wrong with it.
        message: String,
    },
    /// The replay client's connection failed or the server refused a message.
    #[error("replay: {0}")]
    Replay(String),
    /// Server configuration (bind address, data folder) is unusable.
    #[error("configuration: {0}")]
    Config(String),
}

impl CaptureError {
    /// Wraps an I/O error with what was being done.
    pub fn io(context: impl Into<String>, source: std::io::Error) -> Self {
        Self::Io {
            context: context.into(),
            source,
        }
    }
}
