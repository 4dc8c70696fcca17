//! A request to stop a calibration between iterations: the Python module sets it
//! when the user presses Ctrl-C in a notebook (the CLI leaves SIGINT to the
//! operating system, which ends the process).
//!
//! Every bounded-LM run checks it after each iteration and ends as
//! [`LmStatus::Interrupted`](super::lm::LmStatus::Interrupted); [`fit_experiment`]
//! then returns [`CalibrationError::Interrupted`](super::CalibrationError::Interrupted)
//! instead of a result (an interrupted fit is not reported as one).
//!
//! The flag is process-wide, so a Ctrl-C stops every calibration the process runs,
//! in whichever thread (a notebook's fit in a background thread included: Python
//! delivers the signal to its main thread only, and the module's SIGINT handler
//! sets the flag there). Calibrations [`begin`] and end: the first to begin when
//! none is running clears a request left from before, so a stop never outlives the
//! calibrations it was meant for.
//!
//! [`fit_experiment`]: super::fit::fit_experiment

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

/// The request and the count of running calibrations (one per process: [`STOPS`]).
struct Stops {
    requested: AtomicBool,
    running: Mutex<usize>,
}

impl Stops {
    const fn new() -> Stops {
        Stops {
            requested: AtomicBool::new(false),
            running: Mutex::new(0),
        }
    }

    fn count(&self) -> std::sync::MutexGuard<'_, usize> {
        self.running.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn begin(&'static self) -> Running {
        let mut n = self.count();
        if *n == 0 {
            self.requested.store(false, Ordering::SeqCst);
        }
        *n += 1;
        Running(self)
    }
}

static STOPS: Stops = Stops::new();

/// A running calibration ([`begin`]); its drop ends it.
#[must_use]
pub struct Running(&'static Stops);

impl Drop for Running {
    fn drop(&mut self) {
        let mut n = self.0.count();
        *n = n.saturating_sub(1);
    }
}

/// A calibration starts: when none is running, a request left from an earlier
/// Ctrl-C is withdrawn first.
pub fn begin() -> Running {
    STOPS.begin()
}

/// Ask every running calibration to stop after its current iteration.
pub fn request() {
    STOPS.requested.store(true, Ordering::SeqCst);
}

/// Whether a stop was asked for.
pub fn requested() -> bool {
    STOPS.requested.load(Ordering::SeqCst)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A request stops what runs and stays until every running calibration has
    /// ended; the next calibration to begin then starts unstopped. (On a stops
    /// record of its own: the process's would stop fits other tests run.)
    #[test]
    fn a_request_lasts_until_the_running_calibrations_end() {
        static OWN: Stops = Stops::new();
        let a = OWN.begin();
        let b = OWN.begin();
        OWN.requested.store(true, Ordering::SeqCst);
        drop(a);
        let c = OWN.begin(); // b still running: the request still holds
        assert!(OWN.requested.load(Ordering::SeqCst));
        drop(b);
        drop(c);
        assert_eq!(*OWN.count(), 0);
        let d = OWN.begin();
        assert!(
            !OWN.requested.load(Ordering::SeqCst),
            "a calibration begun with none running clears it"
        );
        drop(d);
    }
}
