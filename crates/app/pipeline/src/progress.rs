//! How long-running stages report progress to a front end (a terminal
//! progress bar, log lines, a web page) without the library printing.

/// Receives stage and step events. Implementations must be cheap and thread-safe.
pub trait Progress: Sync {
    /// A stage starts with `total_steps` steps (0 if unknown).
    fn stage(&self, name: &str, total_steps: u64);
    /// `n` steps of the current stage are done.
    fn advance(&self, n: u64);
    /// The current stage is done, after `seconds`.
    fn finish_stage(&self, name: &str, seconds: f64);
}

/// Discards every event.
pub struct NoProgress;

impl Progress for NoProgress {
    fn stage(&self, _name: &str, _total_steps: u64) {}
    fn advance(&self, _n: u64) {}
    fn finish_stage(&self, _name: &str, _seconds: f64) {}
}

/// Times stages and forwards events.
pub(crate) struct StageTimer<'a> {
    progress: &'a dyn Progress,
    /// (stage, seconds) in order.
    pub seconds: Vec<(String, f64)>,
}

impl<'a> StageTimer<'a> {
    pub(crate) fn new(progress: &'a dyn Progress) -> Self {
        Self {
            progress,
            seconds: Vec::new(),
        }
    }

    /// Runs `f` as stage `name`.
    pub(crate) fn run<T>(
        &mut self,
        name: &str,
        total: u64,
        f: impl FnOnce(&dyn Progress) -> T,
    ) -> T {
        self.progress.stage(name, total);
        let start = std::time::Instant::now();
        let out = f(self.progress);
        let secs = start.elapsed().as_secs_f64();
        self.progress.finish_stage(name, secs);
        self.seconds.push((name.to_string(), secs));
        out
    }
}
