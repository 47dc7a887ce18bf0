//! Ctrl-C during long native work: the work runs on a worker thread with the interpreter
//! released, while the calling thread waits in slices of [`POLL`] and runs Python's signal
//! handlers between them (`PyErr_CheckSignals`, which only does anything on the main thread, as
//! Python's own handlers). A handler's exception — `KeyboardInterrupt` for SIGINT — sets the
//! work's cancel flag (a forest fit polls it at every node, so it stops within milliseconds),
//! waits for the work to stop and is raised as it was raised: no partial result.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

use pyo3::prelude::*;

/// How often signals are checked while native work runs: at most this much of the 1 s a stop
/// may take is spent before the handler runs.
const POLL: Duration = Duration::from_millis(20);

/// The cancel flag handed to interruptible work; a forest observer that says stop once set.
#[derive(Debug, Default)]
pub(crate) struct Cancel(AtomicBool);

impl Cancel {
    /// Whether the caller asked the work to stop.
    pub(crate) fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

impl forest::Observe for Cancel {
    fn interrupted(&self) -> bool {
        self.requested()
    }
}

/// Runs `work` with the interpreter released, stopping it (through the [`Cancel`] it is given)
/// when a signal handler raises, and raising that exception once `work` has returned.
///
/// # Errors
/// The exception a signal handler raised while `work` ran (`KeyboardInterrupt`).
pub(crate) fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&Cancel) -> T + Send,
) -> PyResult<T> {
    let cancel = Cancel::default();
    let finished = (Mutex::new(false), Condvar::new());
    let mut raised = None;
    let out = std::thread::scope(|s| {
        let (cancel, finished) = (&cancel, &finished);
        let worker = s.spawn(move || {
            // Told finished even if `work` panics, so the wait below ends.
            struct Done<'a>(&'a (Mutex<bool>, Condvar));
            impl Drop for Done<'_> {
                fn drop(&mut self) {
                    let (m, c) = self.0;
                    *m.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = true;
                    c.notify_all();
                }
            }
            let _done = Done(finished);
            work(cancel)
        });
        loop {
            let done = py.detach(|| {
                let (m, c) = finished;
                let guard = m.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                let (guard, _) = c
                    .wait_timeout_while(guard, POLL, |done| !*done)
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
                *guard
            });
            if done {
                break;
            }
            if raised.is_none() {
                if let Err(e) = py.check_signals() {
                    raised = Some(e);
                    cancel.0.store(true, Ordering::Relaxed);
                }
            }
        }
        worker.join()
    });
    let out = match out {
        Ok(v) => v,
        Err(panic) => std::panic::resume_unwind(panic),
    };
    match raised {
        Some(e) => Err(e),
        None => Ok(out),
    }
}

/// Whether `e` must end what is running and reach the caller rather than become a typed
/// outcome: an exception that is not an `Exception` (`KeyboardInterrupt`, `SystemExit`,
/// `GeneratorExit`), as Python's own `except Exception` lets them through.
pub(crate) fn is_fatal(py: Python<'_>, e: &PyErr) -> bool {
    !e.is_instance_of::<pyo3::exceptions::PyException>(py)
}
