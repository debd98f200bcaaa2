//! Core errors → Python exceptions, and a guard that keeps Rust panics out of Python.

use griprace_env_core::Error;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// The Python exception for a core error, carrying the core's message.
pub fn to_py(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::NotFound { .. } => PyFileNotFoundError::new_err(msg),
        Error::Io { .. } => PyOSError::new_err(msg),
        Error::Parse { .. } | Error::Invalid(_) => PyValueError::new_err(msg),
    }
}

/// `.py()` on a core `Result`: maps the error with [`to_py`].
pub trait PyResultExt<T> {
    /// The result with the core error translated.
    fn py(self) -> PyResult<T>;
}

impl<T> PyResultExt<T> for griprace_env_core::Result<T> {
    fn py(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

/// Runs `f`, turning a Rust panic into a `RuntimeError` instead of letting it reach Python.
pub fn guard<T>(what: &str, f: impl FnOnce() -> T) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|p| {
        let detail = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_string());
        PyRuntimeError::new_err(format!("internal error in {what}: {detail}"))
    })
}

/// A `ValueError` with `msg`.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// A Python progress callback `progress(t)` called from Rust code running without the GIL:
/// each call re-acquires it; the first exception stops further calls and is kept for
/// [`Progress::finish`] to raise once the Rust side is done.
pub struct Progress {
    cb: Option<Py<PyAny>>,
    failed: Option<PyErr>,
}

impl Progress {
    /// Wraps `cb` (none: calls do nothing).
    pub fn new(cb: Option<Py<PyAny>>) -> Progress {
        Progress { cb, failed: None }
    }

    /// Calls the callback with `t` (unless an earlier call raised).
    pub fn call(&mut self, t: f64) {
        if let (Some(cb), None) = (&self.cb, &self.failed) {
            Python::attach(|py| {
                if let Err(e) = cb.call1(py, (t,)) {
                    self.failed = Some(e);
                }
            });
        }
    }

    /// The callback's exception, if it raised.
    pub fn finish(self) -> PyResult<()> {
        match self.failed {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}
