//! Cooperative cancellation of long calls (a Ctrl-C from Python, say).
//!
//! Long loops call [`check`] at their iteration boundaries (every race-loop step, every solver
//! iteration, every g-g-g-v cell, every planner benchmark round); once [`request`] was called,
//! from any thread, every [`check`] returns [`Error::Interrupted`] and the loops unwind with
//! it, rayon workers included. The Python bindings run each long call on a worker thread while
//! the calling thread watches Python's signal handlers and calls [`request`] on a Ctrl-C.
//! A check is one relaxed atomic load.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::{Error, Result};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Asks every running [`check`] to fail (from any thread).
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Clears a request: called when a new top-level call starts.
pub fn clear() {
    REQUESTED.store(false, Ordering::SeqCst);
}

/// Whether an interrupt was requested.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// `Err(Error::Interrupted)` once an interrupt was requested; `what`: the work, for the
/// message.
pub fn check(what: &str) -> Result<()> {
    check_flag(&REQUESTED, what)
}

fn check_flag(flag: &AtomicBool, what: &str) -> Result<()> {
    if flag.load(Ordering::Relaxed) {
        Err(Error::Interrupted(what.to_string()))
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // A flag of the test's own: the global one is shared by every test thread.
    #[test]
    fn a_set_flag_fails_every_check_until_cleared() {
        let flag = AtomicBool::new(false);
        assert!(check_flag(&flag, "x").is_ok());
        flag.store(true, Ordering::SeqCst);
        let e = check_flag(&flag, "the scenario run").unwrap_err();
        assert_eq!(e.kind(), crate::error::ErrorKind::Interrupted);
        assert_eq!(e.to_string(), "interrupted: the scenario run");
        flag.store(false, Ordering::SeqCst);
        assert!(check_flag(&flag, "y").is_ok());
    }
}
