//! Progress of a long command on standard error: on a terminal one updating line
//! with a bar, the rate and an ETA (indicatif); in a log (stderr not a terminal)
//! plain lines, one per tenth of the work (with the time so far and, at the rate so
//! far, the time left: a posterior of several minutes says when it will end) or per
//! stage.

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
    started: std::time::Instant,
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
            started: std::time::Instant::now(),
        }
    }

    /// `done` of the total are finished.
    pub fn set(&self, done: u64) {
        match &self.bar {
            Some(b) => b.set_position(done),
            None if self.total > 0 => {
                let d = done * 10 / self.total;
                if d > self.decile.fetch_max(d, Ordering::Relaxed) {
                    let so_far = self.started.elapsed().as_secs_f64();
                    eprintln!(
                        "{}: {done}/{} after {}{}",
                        self.label,
                        self.total,
                        duration(so_far),
                        time_left(so_far, done, self.total)
                            .map_or(String::new(), |t| format!(", about {} left", duration(t)))
                    );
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

/// The time left at a steady rate: `so_far` seconds for `done` of `total` units
/// (None before any unit or after the last).
pub(crate) fn time_left(so_far: f64, done: u64, total: u64) -> Option<f64> {
    (done > 0 && done < total).then(|| so_far * (total - done) as f64 / done as f64)
}

/// Seconds as a log line says them: "42 s", "3 min 5 s", "1 h 2 min".
pub(crate) fn duration(secs: f64) -> String {
    let s = secs.round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, (s % 3600) / 60),
    }
}

#[cfg(test)]
mod tests {
    /// A steady rate: 30 s for 3 of 10 units leaves 70 s; nothing to say before
    /// the first unit or after the last.
    #[test]
    fn the_time_left_is_the_rate_so_far_over_what_remains() {
        assert_eq!(super::time_left(30.0, 3, 10), Some(70.0));
        assert_eq!(super::time_left(30.0, 0, 10), None);
        assert_eq!(super::time_left(30.0, 10, 10), None);
        assert_eq!(super::duration(42.4), "42 s");
        assert_eq!(super::duration(185.0), "3 min 5 s");
        assert_eq!(super::duration(3720.0), "1 h 2 min");
    }
}
