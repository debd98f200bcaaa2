//! Core errors → Python exceptions (the `griprace.exceptions` hierarchy, defined in Python
//! and looked up once, as polars does), and a guard that keeps Rust panics out of Python.

use griprace_env_core::Error;
use griprace_env_core::error::ErrorKind;
use pyo3::exceptions::{
    PyFileNotFoundError, PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The `griprace.exceptions` classes, by kind (none when the package is not importable:
/// `_core` used on its own; then the builtins are raised).
static CLASSES: PyOnceLock<Option<[Py<PyType>; 7]>> = PyOnceLock::new();

fn classes(py: Python<'_>) -> Option<&[Py<PyType>; 7]> {
    CLASSES
        .get_or_init(py, || {
            let m = py.import("griprace.exceptions").ok()?;
            let get = |n: &str| -> Option<Py<PyType>> {
                m.getattr(n)
                    .ok()?
                    .cast_into::<PyType>()
                    .ok()
                    .map(|t| t.unbind())
            };
            Some([
                get("DataNotFoundError")?,
                get("GripRaceIOError")?,
                get("TrackError")?,
                get("ConfigError")?,
                get("SolverError")?,
                get("InvalidInputError")?,
                get("InternalError")?,
            ])
        })
        .as_ref()
}

/// Runs the long call `f` (a raceline solve, a scenario run, a session…) on a worker thread
/// inside [`guard`], while this thread, without the GIL, runs Python's signal handlers every
/// 20 ms: a Ctrl-C (a handler that raises) asks the call to stop
/// ([`griprace_env_core::cancel::request`]); it does at its next check and returns
/// `Error::Interrupted`, raised as `KeyboardInterrupt` by [`to_py`]. Python callbacks of `f`
/// (drivers, estimators, progress) take the GIL on the worker as they would here.
pub fn interruptible<T: Send>(
    py: Python<'_>,
    what: &str,
    f: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    begin_call();
    // The worker's own stop token: a failing callback ([`Progress`]) ends the call at its next
    // check without stopping other calls.
    let token = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let out = std::thread::scope(|s| {
        let worker = s.spawn(move || {
            griprace_env_core::cancel::with_token(token, || {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
            })
        });
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(20)));
            if py.check_signals().is_err() {
                // The KeyboardInterrupt is raised again once the call has stopped.
                griprace_env_core::cancel::request();
            }
        }
        worker.join().expect("the worker's panics are caught")
    });
    end_call();
    out.map_err(|p| panic_error(what, p))
}

/// How long [`interruptible_detached`] waits, after a Ctrl-C, for its call to stop by itself.
const STOP_WAIT: std::time::Duration = std::time::Duration::from_millis(300);

/// [`interruptible`] for a call whose first check may be far off (a raceline solve: the
/// solver's set-up, a second or more on a long track, has none): `f` owns its data and runs on
/// a thread of its own with a stop token ([`griprace_env_core::cancel::with_token`]). On a
/// Ctrl-C the call is asked to stop and given [`STOP_WAIT`]; if it has not stopped by then, the
/// `KeyboardInterrupt` is raised at once and the thread, its token set, stops at its first
/// check and drops its result, even if a later call has cleared the shared flag. So `f` must
/// have no effect but its result: whatever is written belongs after the call.
pub fn interruptible_detached<T: Send + 'static>(
    py: Python<'_>,
    what: &str,
    f: impl FnOnce() -> T + Send + 'static,
) -> PyResult<T> {
    begin_call();
    let token = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let worker_token = token.clone();
    let worker = std::thread::spawn(move || {
        griprace_env_core::cancel::with_token(worker_token, || {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        })
    });
    let mut asked: Option<std::time::Instant> = None;
    while !worker.is_finished() {
        py.detach(|| std::thread::sleep(std::time::Duration::from_millis(20)));
        // A Ctrl-C here, or `interrupt()` from another thread (the shared flag).
        if asked.is_none()
            && (py.check_signals().is_err() || griprace_env_core::cancel::requested())
        {
            griprace_env_core::cancel::request();
            token.store(true, Ordering::SeqCst);
            asked = Some(std::time::Instant::now());
        }
        if asked.is_some_and(|t| t.elapsed() >= STOP_WAIT) {
            end_call();
            return Err(PyKeyboardInterrupt::new_err(format!(
                "interrupted: {what} (it stops in the background at its next check)"
            )));
        }
    }
    end_call();
    worker
        .join()
        .expect("the worker's panics are caught")
        .map_err(|p| panic_error(what, p))
}

/// Long calls running ([`interruptible`]).
static ACTIVE: AtomicUsize = AtomicUsize::new(0);

/// A long call starts: the first of concurrent long calls clears an earlier interrupt; later
/// ones keep a pending one (a Ctrl-C stops them all).
fn begin_call() {
    if ACTIVE.fetch_add(1, Ordering::SeqCst) == 0 {
        griprace_env_core::cancel::clear();
    }
}

/// A long call ends: the last one clears the interrupt it may have left (an abandoned call of
/// [`interruptible_detached`] still stops, by its token), so that the checks of later calls
/// outside [`interruptible`] (a random field, a smoothing) do not see a stale one.
fn end_call() {
    if ACTIVE.fetch_sub(1, Ordering::SeqCst) == 1 {
        griprace_env_core::cancel::clear();
    }
}

/// Asks every running long call to stop at its next check, as Ctrl-C does (for a Python thread
/// pool whose workers run long calls: the main thread gets the KeyboardInterrupt).
#[pyfunction]
pub fn interrupt() {
    // With no long call running there is nothing to stop (and no flag to leave behind).
    if ACTIVE.load(Ordering::SeqCst) > 0 {
        griprace_env_core::cancel::request();
    }
}

fn raise(kind: ErrorKind, msg: String) -> PyErr {
    if kind == ErrorKind::Interrupted {
        return PyKeyboardInterrupt::new_err(msg);
    }
    let k = match kind {
        ErrorKind::NotFound => 0,
        ErrorKind::Io => 1,
        ErrorKind::Parse => 2,
        ErrorKind::Config => 3,
        ErrorKind::Solver => 4,
        ErrorKind::Invalid | ErrorKind::Interrupted => 5,
    };
    Python::attach(|py| match classes(py) {
        Some(c) => PyErr::from_type(c[k].bind(py).clone(), (msg,)),
        None => match kind {
            ErrorKind::NotFound => PyFileNotFoundError::new_err(msg),
            ErrorKind::Io => PyOSError::new_err(msg),
            _ => PyValueError::new_err(msg),
        },
    })
}

/// The Python exception for a core error, carrying the core's message.
pub fn to_py(e: Error) -> PyErr {
    raise(e.kind(), e.to_string())
}

/// A `griprace.ConfigError` (a `ValueError`) with `msg`.
pub fn config_error(msg: impl Into<String>) -> PyErr {
    raise(ErrorKind::Config, msg.into())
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

/// Runs `f`, turning a Rust panic into a `griprace.InternalError` (a `RuntimeError`) instead of
/// letting it reach Python as a `PanicException` (a `BaseException`).
pub fn guard<T>(what: &str, f: impl FnOnce() -> T) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|p| panic_error(what, p))
}

/// A caught panic as a `griprace.InternalError`.
fn panic_error(what: &str, p: Box<dyn std::any::Any + Send>) -> PyErr {
    let detail = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string());
    let msg = format!(
        "internal error in {what}: {detail} (a bug in GripRace: please report it with the call \
         that caused it)"
    );
    Python::attach(|py| match classes(py) {
        Some(c) => PyErr::from_type(c[6].bind(py).clone(), (msg,)),
        None => PyRuntimeError::new_err(msg),
    })
}

/// A `griprace.InvalidInputError` (a `ValueError`) with `msg`.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    raise(ErrorKind::Invalid, msg.into())
}

/// A Python progress callback `progress(t)` called from Rust code running without the GIL:
/// each call re-acquires it; the first exception stops further calls, ends the long call at
/// its next check (the worker's stop token, [`griprace_env_core::cancel::stop_current`]) and is
/// kept for [`Progress::finish`] to raise once the Rust side is done (before the call's own
/// result, which is then an interruption).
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
                    griprace_env_core::cancel::stop_current();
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
