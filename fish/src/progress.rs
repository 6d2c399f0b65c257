//! Progress of the long parallel runs (`paper`, `sweep`) on stderr.
//!
//! On a terminal: an `indicatif` bar. Off a terminal (CI logs, `nohup`, a pipe) indicatif
//! draws nothing, so a sweep of several minutes would print nothing until it ends; there the
//! same progress is written as a plain line at every tenth of the work instead.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Progress of `len` units of work, shared by the rayon workers (`&self` methods only).
pub struct Progress {
    bar: ProgressBar,
    /// `Some` off a terminal: the plain-line reporter.
    lines: Option<Lines>,
}

struct Lines {
    what: &'static str,
    unit: &'static str,
    len: u64,
    done: AtomicU64,
    started: Instant,
}

impl Progress {
    /// Progress of `len` `unit`s of `what` (e.g. `"sweep"`, `"cases"`); `show = false`
    /// reports nothing.
    pub fn new(show: bool, what: &'static str, unit: &'static str, len: usize) -> Self {
        let len = len as u64;
        let terminal = std::io::stderr().is_terminal();
        let bar = if show && terminal {
            ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr())
        } else {
            ProgressBar::hidden()
        };
        let template = format!(
            "{{spinner}} {what} [{{bar:30}}] {{pos}}/{{len}} {unit}, {{elapsed}} ({{eta}} left) {{msg}}"
        );
        if let Ok(style) = ProgressStyle::with_template(&template) {
            bar.set_style(style.progress_chars("=> "));
        }
        let lines = (show && !terminal).then(|| Lines {
            what,
            unit,
            len,
            done: AtomicU64::new(0),
            started: Instant::now(),
        });
        Self { bar, lines }
    }

    /// One unit done; `msg` is shown beside the bar (terminal only).
    pub fn inc(&self, msg: Option<String>) {
        self.bar.inc(1);
        if let Some(m) = msg {
            self.bar.set_message(m);
        }
        if let Some(l) = &self.lines {
            let done = l.done.fetch_add(1, Ordering::Relaxed) + 1;
            if crosses_tenth(done, l.len) {
                eprintln!(
                    "{}: {done}/{} {} done, {:.0} s",
                    l.what,
                    l.len,
                    l.unit,
                    l.started.elapsed().as_secs_f64()
                );
            }
        }
    }

    /// The work is done: removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Whether `done` of `len` is the first count at or past a new tenth of `len` (and so the
/// plain reporter prints at most 10 lines, the last at `len`).
fn crosses_tenth(done: u64, len: u64) -> bool {
    len > 0 && done <= len && (done * 10 / len) > ((done - 1) * 10 / len)
}

#[cfg(test)]
mod tests {
    use super::crosses_tenth;

    #[test]
    fn plain_progress_prints_each_tenth_once_and_the_end() {
        for len in [1u64, 3, 10, 37, 500] {
            let printed: Vec<u64> = (1..=len).filter(|&d| crosses_tenth(d, len)).collect();
            assert_eq!(printed.last(), Some(&len), "len {len}: {printed:?}");
            assert!(printed.len() <= 10, "len {len}: {printed:?}");
            assert_eq!(printed.len() as u64, len.min(10), "len {len}: {printed:?}");
        }
        assert!(!crosses_tenth(0, 0));
    }
}
