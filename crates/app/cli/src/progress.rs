//! Progress for the terminal: an indicatif bar per stage on a TTY, plain log
//! lines otherwise (CI, pipes, log files).

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;

/// Implements `f2e_pipeline::Progress` for the command line.
pub struct TerminalProgress {
    bar: Mutex<Option<ProgressBar>>,
    tty: bool,
    prefix: String,
}

impl TerminalProgress {
    /// Bars on a terminal, lines elsewhere; `prefix` names the job (batch mode).
    pub fn new(prefix: &str) -> Self {
        Self {
            bar: Mutex::new(None),
            tty: std::io::stderr().is_terminal(),
            prefix: prefix.to_string(),
        }
    }

    /// Never draws bars (used when several jobs run at once).
    pub fn lines(prefix: &str) -> Self {
        Self {
            bar: Mutex::new(None),
            tty: false,
            prefix: prefix.to_string(),
        }
    }
}

impl f2e_pipeline::Progress for TerminalProgress {
    fn stage(&self, name: &str, total_steps: u64) {
        if !self.tty {
            eprintln!("{}{name} ...", self.prefix);
            return;
        }
        let bar = if total_steps > 0 {
            ProgressBar::new(total_steps)
        } else {
            ProgressBar::new_spinner()
        };
        let style = if total_steps > 0 {
            ProgressStyle::with_template("{prefix:>12} [{bar:30}] {pos}/{len} {elapsed}")
        } else {
            ProgressStyle::with_template("{prefix:>12} {spinner} {elapsed}")
        };
        if let Ok(style) = style {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(name.to_string());
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
        if let Ok(mut slot) = self.bar.lock() {
            *slot = Some(bar);
        }
    }

    fn advance(&self, n: u64) {
        if let Ok(slot) = self.bar.lock()
            && let Some(bar) = slot.as_ref()
        {
            bar.inc(n);
        }
    }

    fn finish_stage(&self, name: &str, seconds: f64) {
        if let Ok(mut slot) = self.bar.lock()
            && let Some(bar) = slot.take()
        {
            bar.finish_and_clear();
        }
        eprintln!("{}{name:>12} done in {seconds:.2} s", self.prefix);
    }
}
