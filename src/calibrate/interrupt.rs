//! A request to stop a calibration between iterations: the Python module sets it
//! when the user presses Ctrl-C in a notebook (the CLI leaves SIGINT to the
//! operating system, which ends the process).
//!
//! Every bounded-LM run checks it after each iteration and ends as
//! [`LmStatus::Interrupted`](super::lm::LmStatus::Interrupted); [`fit_experiment`]
//! then returns [`CalibrationError::Interrupted`](super::CalibrationError::Interrupted)
//! instead of a result (an interrupted fit is not reported as one). The flag is
//! process-wide: one calibration runs at a time per process that sets it.
//!
//! [`fit_experiment`]: super::fit::fit_experiment

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Ask every running calibration to stop after its current iteration.
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Withdraw the request (before a new calibration starts).
pub fn clear() {
    REQUESTED.store(false, Ordering::SeqCst);
}

/// Whether a stop was asked for.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}
