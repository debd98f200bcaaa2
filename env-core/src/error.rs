//! The one error type of the core: every failure names what is wrong and where.

use std::fmt;

/// Result alias used throughout the core.
pub type Result<T> = std::result::Result<T, Error>;

/// Everything that can go wrong when loading or building tracks and GripMaps.
///
/// Each variant carries a message that names the file, the line (1-based, `0` when the problem
/// concerns the whole file), the field and the expected range where they apply. The Python
/// bindings map [`Error::NotFound`] to `FileNotFoundError`, [`Error::Io`] to `OSError` and the
/// other variants to `ValueError`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file that does not exist.
    #[error("{path}: no such file")]
    NotFound {
        /// The path as given.
        path: String,
    },
    /// Any other I/O failure.
    #[error("{path}: {source}")]
    Io {
        /// The path as given.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A malformed file: names the file, the line and the problem.
    #[error("{}", fmt_parse(.path, *.line, .msg))]
    Parse {
        /// The path (or a name such as `builtin:lvms_oval`).
        path: String,
        /// 1-based line number; 0 when the problem concerns the whole file.
        line: usize,
        /// What is wrong, with the field and the expected range.
        msg: String,
    },
    /// An invalid argument or option (wrong shape, out of range, NaN…).
    #[error("{0}")]
    Invalid(String),
}

fn fmt_parse(path: &str, line: usize, msg: &str) -> String {
    if line == 0 {
        format!("{path}: {msg}")
    } else {
        format!("{path}:{line}: {msg}")
    }
}

impl Error {
    /// A parse error at `path:line`.
    pub fn parse(path: impl fmt::Display, line: usize, msg: impl fmt::Display) -> Self {
        Error::Parse {
            path: path.to_string(),
            line,
            msg: msg.to_string(),
        }
    }

    /// An invalid-argument error.
    pub fn invalid(msg: impl fmt::Display) -> Self {
        Error::Invalid(msg.to_string())
    }

    /// Wraps an I/O error for `path`, turning "not found" into [`Error::NotFound`].
    pub fn io(path: impl fmt::Display, e: std::io::Error) -> Self {
        if e.kind() == std::io::ErrorKind::NotFound {
            Error::NotFound {
                path: path.to_string(),
            }
        } else {
            Error::Io {
                path: path.to_string(),
                source: e,
            }
        }
    }
}

/// Reads a whole file to a string with errors that name the file.
pub fn read_to_string(path: &std::path::Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path.display(), e))
}
