//! The error every scene function returns: bad input, or a failure while running.

/// Why a scene could not start or did not finish. The message names what
/// and where (the parameter, the file and line, the particle and step).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// Bad input: a parameter, a configuration or aggregate file, a seed
    /// list, a time step above the critical one. Nothing was run; the CLI
    /// exits with code 2.
    #[error("{0}")]
    Input(String),
    /// A failure while running: a state that failed the guard (the last good
    /// state is written), or an output that could not be written. The CLI
    /// exits with code 1.
    #[error("{0}")]
    Runtime(String),
    /// An input file that cannot be read, or an output folder that cannot
    /// be made, before anything ran (the file system's refusal, not the
    /// content's). The CLI exits with code 2; Python raises `OSError`.
    #[error("{0}")]
    Io(String),
}

impl SceneError {
    /// A [`SceneError::Input`].
    pub fn input(message: impl Into<String>) -> Self {
        Self::Input(message.into())
    }

    /// A [`SceneError::Runtime`].
    pub fn runtime(message: impl Into<String>) -> Self {
        Self::Runtime(message.into())
    }

    /// A [`SceneError::Io`].
    pub fn io(message: impl Into<String>) -> Self {
        Self::Io(message.into())
    }

    /// Whether the error is bad input (content or file) rather than a
    /// failure while running.
    pub fn is_input(&self) -> bool {
        matches!(self, Self::Input(_) | Self::Io(_))
    }

    /// The message.
    pub fn message(&self) -> &str {
        match self {
            Self::Input(m) | Self::Runtime(m) | Self::Io(m) => m,
        }
    }
}

/// Result of the scene functions.
pub type Result<T, E = SceneError> = std::result::Result<T, E>;
