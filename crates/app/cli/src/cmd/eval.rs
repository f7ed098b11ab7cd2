//! `fit2ear eval <recording> <result-dir>`: every metric of a reconstruction
//! against the recording's `groundtruth/`.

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
    let plug_path = args.result.join("earplug.stl");
    let plug = if plug_path.exists() {
        Some(f2e_io::read_stl(&plug_path)?)
    } else {
        None
    };
    let config = super::reconstruct::load_config(
        Some(&args.result.join("config.toml"))
            .filter(|p| p.exists())
            .map(|p| p.as_path()),
    )?;
    let options = f2e_io::ReadOptions {
        load_images: false,
        ..Default::default()
    };
    let camera = f2e_io::read_recording(&args.recording, &options)
        .ok()
        .and_then(|r| r.frames.first().map(|f| f.camera));
    let report = f2e_pipeline::evaluate::evaluate_outputs(
        &gt,
        camera.as_ref(),
        &stamped,
        &ear,
        plug.as_ref(),
        &config.earplug,
    );
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        for (k, v) in report.rows() {
            println!("{k:<28} {v}");
        }
    }
    Ok(())
}
