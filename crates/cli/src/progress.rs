//! The CLI's [`scenes::Monitor`]: notes on stderr, and a progress bar with
//! an ETA on stderr (drawn only on a terminal).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::Mutex;

/// Prints notes on stderr and draws one bar per run or ensemble.
pub struct Terminal {
    /// Draw the bar (`--quiet` hides it).
    show: bool,
    bar: Mutex<Option<ProgressBar>>,
}

impl Terminal {
    /// A monitor that draws its bar when `show`.
    pub fn new(show: bool) -> Self {
        Self {
            show,
            bar: Mutex::new(None),
        }
    }

    fn with_bar(&self, f: impl FnOnce(&ProgressBar)) {
        if let Some(b) = self.bar.lock().expect("progress bar lock").as_ref() {
            f(b);
        }
    }
}

impl scenes::Monitor for Terminal {
    fn note(&self, text: &str) {
        // Above the bar, if one is drawn.
        let guard = self.bar.lock().expect("progress bar lock");
        match guard.as_ref() {
            Some(b) => b.suspend(|| eprintln!("{text}")),
            None => eprintln!("{text}"),
        }
    }

    fn begin(&self, total: u64, done: u64, members: Option<usize>) {
        if !self.show {
            return;
        }
        let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        let template = if members.is_some() {
            "{elapsed_precise} [{wide_bar}] {pos}/{len} steps, {per_sec}, ETA {eta}, {msg}"
        } else {
            "{elapsed_precise} [{wide_bar}] {pos}/{len} steps, {per_sec}, ETA {eta}"
        };
        b.set_style(
            ProgressStyle::with_template(template)
                .expect("valid progress template")
                .progress_chars("=> "),
        );
        b.set_position(done);
        b.reset_eta();
        *self.bar.lock().expect("progress bar lock") = Some(b);
    }

    fn advance(&self, steps: u64) {
        self.with_bar(|b| b.inc(steps));
    }

    fn member_finished(&self, finished: usize, members: usize) {
        self.with_bar(|b| b.set_message(format!("{finished}/{members} members")));
    }

    fn end(&self) {
        if let Some(b) = self.bar.lock().expect("progress bar lock").take() {
            b.finish_and_clear();
        }
    }
}
