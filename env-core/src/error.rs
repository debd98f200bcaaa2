//! The one error type of GripRace: every failure names what is wrong and where, and says what
//! kind of failure it is, so that callers (and Python) can tell a bad config from a malformed
//! file, a solver that gave up, or a missing file.
//!
//! Context is added with [`Error::context`] / [`ResultExt::context`], never by re-formatting
//! the message into a new error: the kind (and its fields) survive.
//!
//! ```
//! use griprace_env_core::error::{Error, ErrorKind, ResultExt};
//! let r: griprace_env_core::Result<()> = Err(Error::config("planner.v_max", "must be > 0"));
//! let e = r.context("car \"ego\"").unwrap_err();
//! assert_eq!(e.kind(), ErrorKind::Config);
//! assert_eq!(e.to_string(), "car \"ego\": planner.v_max: must be > 0");
//! ```

use std::fmt;

/// Result alias used throughout GripRace.
pub type Result<T> = std::result::Result<T, Error>;

/// Everything that can go wrong.
///
/// Each variant carries a message that names the file, the line (1-based, `0` when the problem
/// concerns the whole file), the key and the expected range where they apply. The Python
/// bindings raise `griprace.GripRaceError` subclasses that also subclass the builtin each kind
/// raised before: [`Error::NotFound`] → `FileNotFoundError`, [`Error::Io`] → `OSError`, the
/// others → `ValueError`.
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
    /// A malformed track, map, table or scenario file: names the file, the line and the
    /// problem.
    #[error("{}", fmt_parse(.path, *.line, .msg))]
    Parse {
        /// The path (or a name such as `builtin:lvms_oval`).
        path: String,
        /// 1-based line number; 0 when the problem concerns the whole file.
        line: usize,
        /// What is wrong, with the field and the expected range.
        msg: String,
    },
    /// An invalid configuration value: the key path and what is expected (the message names
    /// the key; when it does not start with it, the key is put in front).
    #[error("{}", fmt_config(.key, .msg))]
    Config {
        /// The key path (`planner.v_max`, `car[1].start.n`).
        key: String,
        /// What is wrong and what is expected.
        msg: String,
    },
    /// A numerical solver that did not converge (the raceline OCP).
    #[error("{msg} (solver status {status}, {iterations} iterations)")]
    Solver {
        /// The solver's status.
        status: String,
        /// Iterations run.
        iterations: usize,
        /// What failed.
        msg: String,
    },
    /// An invalid argument (wrong shape, out of range, NaN…).
    #[error("{0}")]
    Invalid(String),
    /// The work was interrupted (a pending Ctrl-C, see [`crate::cancel`]); nothing was
    /// written.
    #[error("interrupted{}", if .0.is_empty() { String::new() } else { format!(": {}", .0) })]
    Interrupted(String),
    /// Another error with what was being done when it happened.
    #[error("{context}: {source}")]
    Context {
        /// What was being done (`scenario lvms.toml`, `car "ego"`).
        context: String,
        /// The error.
        source: Box<Error>,
    },
}

/// The kind of an [`Error`], looking through [`Error::Context`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// [`Error::NotFound`].
    NotFound,
    /// [`Error::Io`].
    Io,
    /// [`Error::Parse`].
    Parse,
    /// [`Error::Config`].
    Config,
    /// [`Error::Solver`].
    Solver,
    /// [`Error::Invalid`].
    Invalid,
    /// [`Error::Interrupted`].
    Interrupted,
}

fn fmt_config(key: &str, msg: &str) -> String {
    if key.is_empty() || msg.starts_with(key) {
        msg.to_string()
    } else {
        format!("{key}: {msg}")
    }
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

    /// A config error at `key`.
    pub fn config(key: impl fmt::Display, msg: impl fmt::Display) -> Self {
        Error::Config {
            key: key.to_string(),
            msg: msg.to_string(),
        }
    }

    /// A solver failure.
    pub fn solver(status: impl fmt::Display, iterations: usize, msg: impl fmt::Display) -> Self {
        Error::Solver {
            status: status.to_string(),
            iterations,
            msg: msg.to_string(),
        }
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

    /// An [`Error::Invalid`] raised while checking a configuration as an [`Error::Config`]
    /// (its key: the message's leading key path, as every check names it first); other
    /// errors unchanged.
    pub fn into_config(self) -> Self {
        match self {
            Error::Invalid(msg) => {
                let end = msg.find([' ', '=', ':', '(']).unwrap_or(msg.len());
                Error::Config {
                    key: msg[..end].to_string(),
                    msg,
                }
            }
            Error::Context { context, source } => Error::Context {
                context,
                source: Box::new(source.into_config()),
            },
            e => e,
        }
    }

    /// The error with `context` (what was being done) in front; the kind is kept.
    pub fn context(self, context: impl fmt::Display) -> Self {
        Error::Context {
            context: context.to_string(),
            source: Box::new(self),
        }
    }

    /// The kind of the error (of its innermost source for [`Error::Context`]).
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::NotFound { .. } => ErrorKind::NotFound,
            Error::Io { .. } => ErrorKind::Io,
            Error::Parse { .. } => ErrorKind::Parse,
            Error::Config { .. } => ErrorKind::Config,
            Error::Solver { .. } => ErrorKind::Solver,
            Error::Invalid(_) => ErrorKind::Invalid,
            Error::Interrupted(_) => ErrorKind::Interrupted,
            Error::Context { source, .. } => source.kind(),
        }
    }

    /// The innermost error (through every [`Error::Context`]).
    pub fn root(&self) -> &Error {
        match self {
            Error::Context { source, .. } => source.root(),
            e => e,
        }
    }
}

/// `.context(…)` on results.
pub trait ResultExt<T> {
    /// The error with `context` in front ([`Error::context`]).
    fn context(self, context: impl fmt::Display) -> Result<T>;

    /// The error with the context `f()` in front, computed only on an error.
    fn with_context<C: fmt::Display>(self, f: impl FnOnce() -> C) -> Result<T>;
}

impl<T> ResultExt<T> for Result<T> {
    fn context(self, context: impl fmt::Display) -> Result<T> {
        self.map_err(|e| e.context(context))
    }

    fn with_context<C: fmt::Display>(self, f: impl FnOnce() -> C) -> Result<T> {
        self.map_err(|e| e.context(f()))
    }
}

/// The largest input file any reader accepts (256 MiB): a larger one is refused before it is
/// read, as is anything that is not a regular file (a FIFO, a device, a directory), which could
/// block or never end.
pub const MAX_INPUT_BYTES: u64 = 256 << 20;

/// Reads a whole file to a string with errors that name the file; refuses what is not a regular
/// file or exceeds [`MAX_INPUT_BYTES`]; drops a leading UTF-8 byte-order mark.
pub fn read_to_string(path: &std::path::Path) -> Result<String> {
    check_input(path)?;
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path.display(), e))?;
    // A UTF-8 byte-order mark (spreadsheet exports) is not part of the first field.
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}

/// Reads a whole binary file with the checks of [`read_to_string`].
pub fn read_bytes(path: &std::path::Path) -> Result<Vec<u8>> {
    check_input(path)?;
    std::fs::read(path).map_err(|e| Error::io(path.display(), e))
}

fn check_input(path: &std::path::Path) -> Result<()> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path.display(), e))?;
    if !meta.is_file() {
        return Err(Error::io(
            path.display(),
            std::io::Error::other(
                "not a regular file (a directory, FIFO or device cannot be read as input)",
            ),
        ));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(Error::invalid(format!(
            "{}: {} bytes, more than the {} MiB an input file may have",
            path.display(),
            meta.len(),
            MAX_INPUT_BYTES >> 20
        )));
    }
    Ok(())
}

/// Writes a file atomically: `write` fills a temporary file in the same directory, which is
/// flushed to disk and then renamed over `path`. A failure (of `write` too) or an interruption
/// leaves `path` as it was, never truncated or half-written.
pub fn write_atomic(
    path: &std::path::Path,
    write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> Result<()> {
    use std::io::Write as _;
    let io = |e| Error::io(path.display(), e);
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => std::path::Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".griprace-").suffix(".tmp");
    #[cfg(unix)]
    {
        // The file that replaces `path` is read by others as a plain written file would be.
        use std::os::unix::fs::PermissionsExt as _;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(io)?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        write(&mut w).map_err(io)?;
        w.flush().map_err(io)?;
    }
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

/// [`write_atomic`] of a byte string.
pub fn write_file(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_atomic_write_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("map.json");
        write_file(&path, b"old contents").unwrap();
        let e = write_atomic(&path, |w| {
            w.write_all(b"half of the new")?;
            Err(std::io::Error::other("interrupted"))
        })
        .unwrap_err();
        assert!(e.to_string().contains("map.json"), "{e}");
        assert_eq!(std::fs::read(&path).unwrap(), b"old contents");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "a temporary file was left behind");
        write_file(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
    }

    #[test]
    fn inputs_must_be_regular_files() {
        let dir = tempfile::tempdir().unwrap();
        let e = read_to_string(dir.path()).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
    }
}
