//! The one error type of `f2e_io`: every variant names the file it is about.

use std::path::{Path, PathBuf};

/// What went wrong reading or writing a file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The operating system failed to open, read, write or rename a file
    /// (missing file, permissions, full disk). Check the path.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A file exists but its content is malformed (wrong length, not a
    /// number, NaN intrinsics, unsorted timestamps, bad header). The message
    /// says what is wrong and, for text files, on which line.
    #[error("{}: {message}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A folder given as a recording holds none of the files of one.
    #[error("{} is not a recording: {reason}", path.display())]
    NotARecording {
        /// The folder.
        path: PathBuf,
        /// Why it is not one.
        reason: String,
    },
    /// A writer was pointed at a folder that already holds files; writers
    /// never overwrite a recording.
    #[error("{}: destination exists and is not empty", path.display())]
    DestinationNotEmpty {
        /// The folder.
        path: PathBuf,
    },
    /// In-memory data handed to a writer cannot be written (a frame without
    /// an image, a mesh with out-of-range indices, a non-finite value).
    #[error("cannot write {}: {message}", path.display())]
    InvalidData {
        /// The file that was to be written.
        path: PathBuf,
        /// What is wrong with the data.
        message: String,
    },
}

impl IoError {
    /// An [`IoError::Io`] for `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// An [`IoError::Malformed`] for `path`.
    pub fn malformed(path: &Path, message: impl Into<String>) -> Self {
        Self::Malformed {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// An [`IoError::InvalidData`] for `path`.
    pub fn invalid(path: &Path, message: impl Into<String>) -> Self {
        Self::InvalidData {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Reads a whole file, mapping the error to [`IoError::Io`].
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|e| IoError::io(path, e))
}

/// Reads a whole UTF-8 file, mapping the error to [`IoError`].
pub(crate) fn read_text(path: &Path) -> Result<String, IoError> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| IoError::malformed(path, format!("not UTF-8 text: {e}")))
}
