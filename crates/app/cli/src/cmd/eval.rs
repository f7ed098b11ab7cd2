//! `fit2ear eval <recording> <result-dir>`: every metric of a reconstruction
//! against the recording's `groundtruth/`.

use crate::stdout::outln;
use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `fit2ear eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// The (simulated) recording with `groundtruth/`.
    pub recording: PathBuf,
    /// A folder written by `fit2ear reconstruct`.
    pub result: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `fit2ear eval`.
pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    let gt = f2e_io::read_groundtruth(&args.recording)?
        .with_context(|| format!("{} has no groundtruth/ folder", args.recording.display()))?;
    let traj = f2e_io::read_tum(&args.result.join("trajectory.tum"))?;
    let stamped: Vec<(i64, f2e_geom::Se3)> = traj
        .iter()
        .map(|(t, p)| ((t * 1e9).round() as i64, *p))
        .collect();
    let ear = f2e_io::read_ply_mesh(&args.result.join("ear.ply"))?;
    let config = super::reconstruct::load_config(
        Some(&args.result.join("config.toml"))
            .filter(|p| p.exists())
            .map(|p| p.as_path()),
    )?;
    let options = f2e_io::ReadOptions {
        load_images: false,
        max_depth_m: config.read.max_depth_m,
        rectify: config.read.rectify,
    };
    let anatomy = plug_anatomy(&args.result, &ear, &config.earplug)?;
    let plug = match &anatomy {
        Some(_) => Some(f2e_io::read_stl(&args.result.join("earplug.stl"))?),
        None => None,
    };
    let camera = f2e_io::read_recording(&args.recording, &options)
        .ok()
        .and_then(|r| r.frames.first().map(|f| f.camera));
    let report = f2e_pipeline::evaluate::evaluate_outputs(
        &gt,
        camera.as_ref(),
        &stamped,
        &ear,
        anatomy.as_ref().zip(plug.as_ref()),
    );
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        for (k, v) in report.rows() {
            outln!("{k:<28} {v}");
        }
    }
    Ok(())
}

/// The anatomy the result's earplug was built on: from `summary.json` when it
/// records it, else detected again on the ear model as `reconstruct` first
/// tries it (results written before summaries carried it). `None` when the
/// result has no earplug.
fn plug_anatomy(
    result: &std::path::Path,
    ear: &f2e_geom::TriangleMesh,
    config: &f2e_earplug::EarplugConfig,
) -> anyhow::Result<Option<f2e_earplug::EarAnatomy>> {
    if !result.join("earplug.stl").exists() {
        return Ok(None);
    }
    let summary_path = result.join("summary.json");
    if summary_path.exists() {
        let text = std::fs::read_to_string(&summary_path)
            .with_context(|| format!("reading {}", summary_path.display()))?;
        let summary: serde_json::Value = serde_json::from_str(&text)
            .with_context(|| format!("parsing {}", summary_path.display()))?;
        if let Some(a) = summary.pointer("/earplug/anatomy").filter(|a| !a.is_null()) {
            return Ok(Some(serde_json::from_value(a.clone()).with_context(
                || format!("{}: earplug.anatomy", summary_path.display()),
            )?));
        }
    }
    let skin = f2e_earplug::plug_surface(ear, config);
    Ok(f2e_earplug::detect_anatomy(&skin, None).ok())
}
