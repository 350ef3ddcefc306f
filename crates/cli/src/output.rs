//! Shared CLI plumbing: the error type with its exit code, atomic file output,
//! and the plural ending of counted words in messages.

use std::fmt;
use std::path::Path;

pub use scenes::files::plural;

/// A CLI failure: a message for the user and the process exit code.
#[derive(Debug)]
pub struct CliError {
    message: String,
    code: u8,
}

impl CliError {
    /// Bad input from the user (flag, file, parameter): exit code 2.
    pub fn usage(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: 2,
        }
    }
    /// A failure while running (I/O, a simulation stopped by its guard): exit code 1.
    pub fn runtime(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            code: 1,
        }
    }
    /// A failure with an explicit exit code.
    pub fn with_code(message: impl Into<String>, code: u8) -> Self {
        Self {
            message: message.into(),
            code,
        }
    }
    /// The process exit code for this failure.
    pub fn exit_code(&self) -> u8 {
        self.code
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// The exit code of a library error: 2 for bad input, 1 otherwise.
pub fn exit_code(e: &scenes::SceneError) -> u8 {
    if e.is_input() {
        2
    } else {
        1
    }
}

impl From<scenes::SceneError> for CliError {
    fn from(e: scenes::SceneError) -> Self {
        Self::with_code(e.message(), exit_code(&e))
    }
}

/// Write `bytes` to `path` atomically ([`scenes::files::write_atomic`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    scenes::files::write_atomic(path, bytes).map_err(CliError::from)
}
