//! Step timings, reported as `tracing` debug events (`RUST_LOG=f2e_earplug=debug`).

use std::time::Instant;

/// Runs `f` and logs how long it took under `step`.
pub(crate) fn timed<T>(step: &'static str, f: impl FnOnce() -> T) -> T {
    let t0 = Instant::now();
    let out = f();
    tracing::debug!(
        step,
        elapsed_ms = t0.elapsed().as_secs_f64() * 1e3,
        "timing"
    );
    out
}
