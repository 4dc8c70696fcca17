//! Progress of a long command on standard error: on a terminal one updating line
//! with a bar, the rate and an ETA (indicatif); in a log (stderr not a terminal)
//! plain lines, one per tenth of the work or per stage, so a job-array log reads
//! the same as before.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};

/// A unit of work counted towards a total.
pub struct Progress {
    label: String,
    total: u64,
    bar: Option<ProgressBar>,
    /// The last tenth printed in plain mode
    decile: AtomicU64,
    /// Units counted by [`Progress::inc`]
    done: AtomicU64,
}

impl Progress {
    /// `total` units under `label` (0: not known); a bar when stderr is a terminal,
    /// plain lines otherwise (`ATIIM_PROGRESS=plain` asks for plain lines on a
    /// terminal too).
    pub fn new(label: impl Into<String>, total: u64) -> Progress {
        let label = label.into();
        let bar_wanted = std::io::stderr().is_terminal()
            && std::env::var("ATIIM_PROGRESS").as_deref() != Ok("plain");
        let bar = bar_wanted.then(|| {
            // total 0: not known in advance (a count and the time so far, no ETA)
            let known = total > 0;
            let b =
                ProgressBar::with_draw_target(known.then_some(total), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template(if known {
                    "{prefix} [{bar:24}] {pos}/{len} ETA {eta} {msg}"
                } else {
                    "{prefix} {pos} done ({elapsed}) {msg}"
                })
                .expect("a valid template")
                .progress_chars("=> "),
            );
            b.set_prefix(label.clone());
            b
        });
        Progress {
            label,
            total,
            bar,
            decile: AtomicU64::new(0),
            done: AtomicU64::new(0),
        }
    }

    /// `done` of the total are finished.
    pub fn set(&self, done: u64) {
        match &self.bar {
            Some(b) => b.set_position(done),
            None if self.total > 0 => {
                let d = done * 10 / self.total;
                if d > self.decile.fetch_max(d, Ordering::Relaxed) {
                    eprintln!("{}: {done}/{}", self.label, self.total);
                }
            }
            None => {}
        }
    }

    /// One more unit finished.
    pub fn inc(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        self.set(done);
    }

    /// A stage of the work (a line of its own in a log).
    pub fn stage(&self, msg: &str) {
        match &self.bar {
            Some(b) => b.set_message(msg.to_string()),
            None => eprintln!("{}: {msg}", self.label),
        }
    }

    /// Clears the bar (its last state stays in a log).
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
