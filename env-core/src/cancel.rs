//! Cooperative cancellation of long calls (a Ctrl-C from Python, say).
//!
//! Long loops call [`check`] at their iteration boundaries (every race-loop step, every solver
//! iteration, every g-g-g-v cell, every planner benchmark round); once [`request`] was called,
//! from any thread, every [`check`] returns [`Error::Interrupted`] and the loops unwind with
//! it, rayon workers included. The Python bindings run each long call on a worker thread while
//! the calling thread watches Python's signal handlers and calls [`request`] on a Ctrl-C.
//! A check is one relaxed atomic load.
//!
//! A thread may also carry a stop token of its own ([`with_token`]): its checks fail once the
//! token is set, whatever the shared flag says. The bindings give one to a call they stop
//! waiting for (a solver set-up that no check interrupts), so that it still stops at its next
//! check after a later call has cleared the shared flag.

use std::cell::RefCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::{Error, Result};

static REQUESTED: AtomicBool = AtomicBool::new(false);

thread_local! {
    static TOKEN: RefCell<Option<Arc<AtomicBool>>> = const { RefCell::new(None) };
}

/// Runs `f` with `token` as this thread's own stop token (see the module docs); the previous
/// token, if any, is restored afterwards.
pub fn with_token<T>(token: Arc<AtomicBool>, f: impl FnOnce() -> T) -> T {
    struct Restore(Option<Arc<AtomicBool>>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let old = self.0.take();
            TOKEN.with(|t| *t.borrow_mut() = old);
        }
    }
    let _restore = Restore(TOKEN.with(|t| t.borrow_mut().replace(token)));
    f()
}

/// Sets this thread's stop token, if it has one (a callback of the call failed: the call ends
/// at its next check); whether it had one.
pub fn stop_current() -> bool {
    TOKEN.with(|t| {
        t.borrow()
            .as_ref()
            .map(|k| k.store(true, Ordering::SeqCst))
            .is_some()
    })
}

fn token_set() -> bool {
    TOKEN.with(|t| {
        t.borrow()
            .as_ref()
            .is_some_and(|k| k.load(Ordering::Relaxed))
    })
}

/// Asks every running [`check`] to fail (from any thread).
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Clears a request: called when a new top-level call starts.
pub fn clear() {
    REQUESTED.store(false, Ordering::SeqCst);
}

/// Whether an interrupt was requested (the shared flag, or this thread's token).
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed) || token_set()
}

/// `Err(Error::Interrupted)` once an interrupt was requested (the shared flag, or this
/// thread's token); `what`: the work, for the message.
pub fn check(what: &str) -> Result<()> {
    check_flag(&REQUESTED, what)?;
    if token_set() {
        return Err(Error::Interrupted(what.to_string()));
    }
    Ok(())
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

    /// A thread's token stops its checks alone, and only while it is in place.
    #[test]
    fn a_token_stops_its_thread_only() {
        let token = Arc::new(AtomicBool::new(false));
        with_token(token.clone(), || {
            assert!(!token_set());
            token.store(true, Ordering::SeqCst);
            let e = check("the solve").unwrap_err();
            assert_eq!(e.to_string(), "interrupted: the solve");
            // Another thread does not see it.
            assert!(!std::thread::scope(|s| s.spawn(token_set).join().unwrap()));
        });
        assert!(!token_set());
        assert!(!stop_current(), "no token outside with_token");
        let own = Arc::new(AtomicBool::new(false));
        with_token(own.clone(), || {
            assert!(stop_current() && check("x").is_err())
        });
        assert!(own.load(Ordering::SeqCst));
    }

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
