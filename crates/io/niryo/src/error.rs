//! The crate's error type.

/// What can go wrong talking to the arm (or serving as one).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NiryoError {
    /// The socket failed (connection refused, reset, timed out). Check the
    /// robot's address and that no other client holds its single connection.
    #[error("robot connection: {0}")]
    Io(#[from] std::io::Error),
    /// A message was not valid JSON or lacked a required field.
    #[error("malformed robot message: {0}")]
    Malformed(String),
    /// A message was longer than the 2-byte length prefix allows (65535 bytes).
    #[error("robot message of {0} bytes exceeds 65535")]
    TooLong(usize),
    /// The robot answered `KO`; the message is the robot's own.
    #[error("robot refused {command}: {message}")]
    Refused {
        /// The command that failed.
        command: String,
        /// The robot's explanation.
        message: String,
    },
    /// The connection closed before a reply arrived.
    #[error("robot closed the connection")]
    Closed,
    /// A caller-supplied value was out of range (joint limits, velocity,
    /// trajectory configuration).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
}
