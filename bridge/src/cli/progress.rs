//! Progress of a long command-line job (`experiment paper`, `experiment basin`, `experiment
//! realistic`): a bar with the trials done and an ETA on stderr when stderr is a terminal,
//! and nothing at all otherwise, so piped output and `--json` stay exactly as they were.
//!
//! Usage: `let p = Progress::trials(total, "paper");` then `p.inc(1)` from any thread (it is
//! cheap, `Clone` and `Sync`), and `p.finish()` before printing results.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// A trial counter shown as a bar on a terminal's stderr.
#[derive(Clone, Debug)]
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar over `total` trials, labelled `what`, drawn only when stderr is a terminal.
    pub fn trials(total: u64, what: &str) -> Progress {
        Progress::new(total, what, std::io::stderr().is_terminal())
    }

    /// A bar that draws on stderr when `visible`, and is hidden (draws nothing) otherwise.
    pub fn new(total: u64, what: &str, visible: bool) -> Progress {
        if !visible {
            return Progress {
                bar: ProgressBar::hidden(),
            };
        }
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{msg} [{bar:32}] {pos}/{len} trials, {per_sec}, {elapsed} elapsed, ETA {eta}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        bar.set_message(what.to_string());
        Progress { bar }
    }

    /// Counts `n` more trials done.
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
    }

    /// Trials counted so far.
    #[cfg(test)]
    pub fn done(&self) -> u64 {
        self.bar.position()
    }

    /// Whether it draws anything.
    #[cfg(test)]
    pub fn is_visible(&self) -> bool {
        !self.bar.is_hidden()
    }

    /// Removes the bar from the terminal (before results are printed).
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hidden_bar_still_counts_and_draws_nothing() {
        let p = Progress::new(10, "paper", false);
        assert!(!p.is_visible());
        let q = p.clone();
        std::thread::scope(|s| {
            s.spawn(|| q.inc(3));
            s.spawn(|| p.inc(4));
        });
        assert_eq!(p.done(), 7);
        p.finish();
    }
}
