//! Ctrl-C: SIGINT and SIGTERM set a stop flag that the runner checks between bus transactions
//! (and while it sleeps or waits for the operator), so a stop always goes through the safe stop.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A stop request, shared between whoever asks (a signal, a test, a GUI) and the runner.
#[derive(Debug, Clone, Default)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    /// A flag not set.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the run to stop.
    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was asked (by [`StopFlag::request`] or, after [`StopFlag::on_signals`], by
    /// SIGINT or SIGTERM).
    #[must_use]
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::SeqCst) || SIGNALLED.load(Ordering::SeqCst)
    }

    /// The flag set by SIGINT and SIGTERM from now on (the handlers only store to an atomic,
    /// which is async-signal-safe). A second signal after the first ends the process at once
    /// (exit status 130), for a runner stuck where it cannot check the flag.
    ///
    /// # Errors
    /// The OS error when a handler cannot be installed.
    pub fn on_signals() -> std::io::Result<Self> {
        for sig in [libc::SIGINT, libc::SIGTERM] {
            // SAFETY: `handler` only touches atomics and calls `_exit`, both async-signal-safe;
            // the sigaction struct is zero-initialised, then its handler set.
            let rc = unsafe {
                let mut action: libc::sigaction = std::mem::zeroed();
                action.sa_sigaction = handler as extern "C" fn(libc::c_int) as libc::sighandler_t;
                // Interrupted system calls (a serial read) restart instead of failing with EINTR.
                action.sa_flags = libc::SA_RESTART;
                libc::sigemptyset(&raw mut action.sa_mask);
                libc::sigaction(sig, &raw const action, std::ptr::null_mut())
            };
            if rc != 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
        Ok(Self::new())
    }
}

static SIGNALLED: AtomicBool = AtomicBool::new(false);

extern "C" fn handler(_sig: libc::c_int) {
    if SIGNALLED.swap(true, Ordering::SeqCst) {
        // SAFETY: `_exit` is async-signal-safe.
        unsafe { libc::_exit(130) };
    }
}
