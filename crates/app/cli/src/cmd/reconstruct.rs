//! `fit2ear reconstruct <recording> --out DIR [--config FILE.toml] [--mould] [--soluble-insert]`.

use crate::stdout::outln;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Arguments of `fit2ear reconstruct`.
#[derive(clap::Args, Debug)]
pub struct ReconstructArgs {
    /// The recording folder.
    pub recording: PathBuf,
    /// Output folder (replaced atomically when the run succeeds).
    #[arg(long)]
    pub out: PathBuf,
    /// A TOML file overriding any subset of `fit2ear config --default`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Also build the two-part casting mould.
    #[arg(long)]
    pub mould: bool,
    /// Build the mould with a soluble insert for the material its undercuts
    /// trap (`mould_insert.stl`, see `fit2ear mould --soluble-insert`);
    /// implies `--mould`.
    #[arg(long)]
    pub soluble_insert: bool,
    /// Skip the evaluation against `groundtruth/` (sets `output.evaluate = false`).
    #[arg(long)]
    pub no_eval: bool,
}

/// Loads `--config` over the defaults.
pub fn load_config(path: Option<&Path>) -> anyhow::Result<f2e_pipeline::Config> {
    match path {
        None => Ok(f2e_pipeline::Config::default()),
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            f2e_pipeline::Config::from_toml_str(&text)
                .with_context(|| format!("in {}", p.display()))
        }
    }
}

/// Runs `fit2ear reconstruct`.
pub fn run(args: ReconstructArgs) -> anyhow::Result<()> {
    let mut config = load_config(args.config.as_deref())?;
    config.output.mould |= args.mould || args.soluble_insert;
    config.mould.soluble_insert |= args.soluble_insert;
    config.output.evaluate &= !args.no_eval;
    let progress = crate::progress::TerminalProgress::new("");
    let summary = f2e_pipeline::reconstruct(&args.recording, &args.out, &config, &progress)
        .with_context(|| format!("reconstructing {}", args.recording.display()))?;
    print_summary(&summary, &args.out);
    earplug_outcome(&summary, &args.out)
}

/// An error when the run wrote everything but the earplug (the exit status
/// then says the job is not done; the rest of the outputs stay).
pub fn earplug_outcome(s: &f2e_pipeline::ReconstructSummary, out: &Path) -> anyhow::Result<()> {
    match &s.earplug_error {
        None => Ok(()),
        Some(e) => anyhow::bail!(
            "no earplug: {e}; the trajectory, ear model and report are in {}",
            out.display()
        ),
    }
}

/// The short table printed after a reconstruction.
pub fn print_summary(s: &f2e_pipeline::ReconstructSummary, out: &Path) {
    outln!(
        "reconstructed {} frames in {:.2} s -> {}",
        s.frames,
        s.total_seconds,
        out.display()
    );
    for (stage, secs) in &s.stage_seconds {
        outln!("  {stage:<12} {secs:>7.2} s");
    }
    if let Some(v) = s.earplug.get("volume_mm3").and_then(|v| v.as_f64()) {
        outln!("earplug: {v:.0} mm³");
    }
    if let Some(e) = &s.eval {
        outln!("against ground truth:");
        for (k, v) in e.rows() {
            outln!("  {k:<28} {v}");
        }
    }
    for w in &s.warnings {
        outln!("warning: {w}");
    }
}
