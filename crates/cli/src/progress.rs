//! The progress bar of `wallfollow sweep` (indicatif): the binary's implementation of
//! the campaign library's [`Progress`] callbacks.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;
use wallfollow_campaign::{Progress, Record, Status};

/// A progress bar on stderr (done/total, rate and ETA), hidden when stderr is not a
/// terminal; warnings and the first failures are printed on stderr either way.
#[derive(Debug)]
pub struct Bar {
    bar: indicatif::ProgressBar,
    failures: AtomicUsize,
}

/// Failed runs printed one by one; later ones are only counted.
const SHOWN_FAILURES: usize = 10;

impl Bar {
    /// A bar on stderr.
    pub fn new() -> Bar {
        let bar = indicatif::ProgressBar::with_draw_target(None, indicatif::ProgressDrawTarget::stderr());
        let style = indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{wide_bar}] {pos}/{len} runs  {rate}  ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .with_key("rate", |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = write!(w, "{:.1} runs/s", state.per_sec());
        })
        .progress_chars("=> ");
        bar.set_style(style);
        Bar { bar, failures: AtomicUsize::new(0) }
    }
}

impl Default for Bar {
    fn default() -> Self {
        Bar::new()
    }
}

impl Progress for Bar {
    fn start(&self, runs: usize, done: usize) {
        self.bar.set_length(runs as u64);
        self.bar.set_position(done as u64);
        self.bar.reset_eta();
        self.bar.enable_steady_tick(Duration::from_millis(250));
    }

    fn finished(&self, record: &Record) {
        if record.status == Status::Failed {
            let n = self.failures.fetch_add(1, Ordering::Relaxed);
            let error = record.error.as_deref().unwrap_or("");
            if n < SHOWN_FAILURES {
                self.bar.suspend(|| eprintln!("run {} (seed {}) failed: {error}", record.run, record.seed));
            } else if n == SHOWN_FAILURES {
                self.bar.suspend(|| eprintln!("more runs failed: see the status column of results.csv"));
            }
        }
        self.bar.inc(1);
    }

    fn warn(&self, message: &str) {
        self.bar.suspend(|| eprintln!("warning: {message}"));
    }

    fn end(&self) {
        self.bar.finish_and_clear();
    }
}
