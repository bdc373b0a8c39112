//! Errors: bad input files name the file, line, column and field; everything else says what
//! failed.

use std::fmt;
use std::path::PathBuf;

/// Where in an input file something is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file (or `<built-in NAME>` for built-in scenarios).
    pub file: PathBuf,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file.display(), self.line, self.column)
    }
}

/// A scenario or arena file that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{location}: `{field}`: {message}")]
pub struct InputError {
    /// Where.
    pub location: Location,
    /// The field's path, such as `copters[1].position`.
    pub field: String,
    /// What is wrong, and what would be accepted.
    pub message: String,
}

/// Everything that can go wrong in finken-sim.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A bad scenario or arena file.
    #[error("{0}")]
    Input(#[from] InputError),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A name that is neither a built-in scenario nor a file.
    #[error("no built-in scenario or file named `{name}` (built-in: {known})")]
    UnknownScenario {
        /// The name given.
        name: String,
        /// The built-in names.
        known: String,
    },
    /// The run was stopped (Ctrl-C, SIGTERM) before its end.
    #[error("interrupted")]
    Interrupted,
    /// The log could not be written.
    #[error("log {path}: {message}")]
    Log {
        /// The log file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

/// The result type of finken-sim.
pub type Result<T, E = Error> = std::result::Result<T, E>;
