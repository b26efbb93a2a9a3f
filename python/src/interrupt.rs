//! Ctrl-C during long Rust work. Python runs its signal handlers (and so raises
//! `KeyboardInterrupt`) only when the thread holding the GIL checks for them; a
//! run that released the GIL would otherwise finish before the interrupt shows.
//! So the work runs on a scoped thread while the calling thread waits without the
//! GIL, waking every [`POLL`] to let Python check its signals.

use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

/// How often the waiting thread lets Python check for signals: well under a
/// human's notice of a slow Ctrl-C.
pub const POLL: Duration = Duration::from_millis(50);

/// Runs `work` without the GIL. If Python raises during the wait (a
/// `KeyboardInterrupt` from Ctrl-C, normally), sets `stop`, waits for `work` to
/// see it and return, and gives that exception instead of the result; `work` must
/// therefore end soon once `stop` is set. A panic in `work` resumes here.
pub fn detach_until_interrupt<T: Send>(
    py: Python<'_>,
    stop: &AtomicBool,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    let done = (Mutex::new(false), Condvar::new());
    std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            let out = work();
            let (flag, cv) = &done;
            *flag.lock().unwrap_or_else(|e| e.into_inner()) = true;
            cv.notify_all();
            out
        });
        let mut interrupted = None;
        loop {
            let finished = py.detach(|| {
                let (flag, cv) = &done;
                let guard = flag.lock().unwrap_or_else(|e| e.into_inner());
                let (guard, _) =
                    cv.wait_timeout_while(guard, POLL, |f| !*f).unwrap_or_else(|e| e.into_inner());
                *guard
            });
            if finished {
                break;
            }
            if let Err(e) = py.check_signals() {
                stop.store(true, Ordering::Relaxed);
                interrupted = Some(e);
                break;
            }
        }
        // the worker ends soon after `stop` is set: wait for it without the GIL
        let out = py.detach(|| worker.join());
        let out = out.unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        match interrupted {
            Some(e) => Err(e),
            None => Ok(out),
        }
    })
}
