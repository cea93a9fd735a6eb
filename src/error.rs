//! The library's one error type: every failure names the file, line or field at fault and what
//! was expected, so that a researcher can fix the input without reading our source.

use std::path::PathBuf;

/// Errors of the groundrl library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file at fault.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A YAML document did not match its schema (unknown field, wrong type, missing field).
    #[error("{file}: {message}")]
    Yaml {
        /// The YAML file.
        file: String,
        /// What was wrong, with the field path and position.
        message: String,
    },
    /// The configuration parsed but is inconsistent.
    #[error("{file}: {field}: {message}")]
    Config {
        /// The configuration file.
        file: String,
        /// The field at fault, as a dotted path (e.g. `valuations.on_ladder`).
        field: String,
        /// What is wrong and what to write instead.
        message: String,
    },
    /// A rule file is malformed or does not fit the object layout (file:line:column in the message).
    #[error(transparent)]
    Logic(#[from] crate::logic::LogicError),
    /// A proxy grid file is malformed.
    #[error("{file}: {message}")]
    Proxy {
        /// The proxy file.
        file: String,
        /// What was wrong.
        message: String,
    },
    /// A checkpoint is malformed or does not match the configuration.
    #[error("checkpoint {file}: {message}")]
    Checkpoint {
        /// The checkpoint file.
        file: String,
        /// What does not match.
        message: String,
    },
    /// A tensor had an unexpected shape at a module boundary.
    #[error("shape mismatch in {context}: expected {expected}, got {got:?}")]
    Shape {
        /// Where the check failed.
        context: &'static str,
        /// The expected shape, in words.
        expected: String,
        /// The shape that arrived.
        got: Vec<usize>,
    },
    /// The Python side (interpreter, virtualenv, ale-py, ROMs) is missing or broken; the message
    /// says what to run.
    #[error("Python side: {0}")]
    Python(String),
    /// An environment snapshot is malformed, corrupted, or of another game or env setup.
    #[error("env snapshot: {0}")]
    Snapshot(String),
    /// The emulator failed while running.
    #[error("emulator: {0}")]
    Emulator(String),
    /// An argument given through the API is invalid.
    #[error("{0}")]
    Invalid(String),
    /// The terminal could not be set up, read or drawn on (the TUI).
    #[error("terminal: {0}")]
    Terminal(String),
    /// An error of the tensor library.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
}

/// Result alias of the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }

    pub(crate) fn config(file: &str, field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Config { file: file.to_string(), field: field.into(), message: message.into() }
    }
}

/// Checks a tensor's rank and named dimensions at a module entry.
pub(crate) fn check_shape(
    context: &'static str,
    t: &candle_core::Tensor,
    expected: &[Option<usize>],
) -> Result<()> {
    let dims = t.dims();
    let ok = dims.len() == expected.len()
        && dims.iter().zip(expected).all(|(d, e)| e.is_none_or(|e| e == *d));
    if ok {
        Ok(())
    } else {
        let expected = expected
            .iter()
            .map(|e| e.map_or("_".to_string(), |e| e.to_string()))
            .collect::<Vec<_>>()
            .join(", ");
        Err(Error::Shape { context, expected: format!("[{expected}]"), got: dims.to_vec() })
    }
}
