//! `fit2ear eval-trajectory EST.tum GT.tum`: ATE (RMSE after SE(3) Umeyama
//! alignment, no scale) and RPE (delta 1 frame), as `evo_ape -a` and `evo_rpe`.

use crate::stdout::outln;
use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `fit2ear eval-trajectory`.
#[derive(clap::Args, Debug)]
pub struct EvalTrajectoryArgs {
    /// The estimated trajectory (TUM: `t tx ty tz qx qy qz qw`).
    pub estimate: PathBuf,
    /// The reference trajectory (TUM).
    pub reference: PathBuf,
    /// Largest timestamp difference for matching poses, seconds (evo's default).
    #[arg(long, default_value_t = 0.01)]
    pub max_diff_s: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `fit2ear eval-trajectory`.
pub fn run(args: EvalTrajectoryArgs) -> anyhow::Result<()> {
    let est = f2e_io::read_tum(&args.estimate)
        .with_context(|| format!("reading {}", args.estimate.display()))?;
    let gt = f2e_io::read_tum(&args.reference)
        .with_context(|| format!("reading {}", args.reference.display()))?;
    let matched = f2e_eval::associate(&est, &gt, args.max_diff_s).len();
    anyhow::ensure!(
        matched >= 3,
        "only {matched} poses of {} match a reference stamp within {} s",
        est.len(),
        args.max_diff_s
    );
    let metrics = f2e_eval::evaluate_trajectory_with(&est, &gt, args.max_diff_s)
        .context("the trajectory is degenerate (collinear positions): alignment is undetermined")?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&metrics)?);
        return Ok(());
    }
    outln!(
        "matched poses   {} of {} (reference {})",
        metrics.matched,
        est.len(),
        gt.len()
    );
    outln!(
        "{:<22} {:>10} {:>10} {:>10} {:>10}",
        "metric",
        "rmse",
        "mean",
        "median",
        "max"
    );
    for (name, s, scale) in [
        ("ATE (mm)", &metrics.ate_m, 1e3),
        ("RPE translation (mm)", &metrics.rpe_translation_m, 1e3),
        ("RPE rotation (deg)", &metrics.rpe_rotation_deg, 1.0),
    ] {
        outln!(
            "{name:<22} {:>10.4} {:>10.4} {:>10.4} {:>10.4}",
            s.rmse * scale,
            s.mean * scale,
            s.median * scale,
            s.max * scale
        );
    }
    Ok(())
}
