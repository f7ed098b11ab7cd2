//! `fit2ear trajectory <recording> --out DIR [--sources vision,imu,robot] [--config FILE.toml]`:
//! the trajectory stage alone. Writes `trajectory.tum` (`world_from_camera`,
//! one line per frame, stamped with the frame's own time in seconds),
//! `calibration.json` (extrinsics, offsets, biases) and `trajectory_report.json`.

use crate::stdout::outln;
use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `fit2ear trajectory`.
#[derive(clap::Args, Debug)]
pub struct TrajectoryArgs {
    /// The recording folder.
    pub recording: PathBuf,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Comma-separated sources: `vision` (always on), `imu`, `robot`.
    /// Default: every source the recording has.
    #[arg(long, value_delimiter = ',')]
    pub sources: Option<Vec<String>>,
    /// A TOML file overriding any subset of `fit2ear config --default`
    /// (only its `[trajectory]` table is used).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Parsed `--sources`.
fn parse_sources(list: &[String]) -> anyhow::Result<f2e_pipeline::trajectory::Sources> {
    let mut s = f2e_pipeline::trajectory::Sources {
        imu: false,
        robot: false,
    };
    for name in list {
        match name.trim() {
            "vision" => {}
            "imu" => s.imu = true,
            "robot" => s.robot = true,
            other => {
                anyhow::bail!("unknown source `{other}` in --sources (expected vision, imu, robot)")
            }
        }
    }
    Ok(s)
}

/// Runs `fit2ear trajectory`.
pub fn run(args: TrajectoryArgs) -> anyhow::Result<()> {
    let config = super::reconstruct::load_config(args.config.as_deref())?;
    let mut traj_config = config.trajectory.clone();
    if let Some(list) = &args.sources {
        traj_config = traj_config.with_sources(parse_sources(list)?);
    }
    let options = f2e_io::ReadOptions {
        load_images: false,
        max_depth_m: config.read.max_depth_m,
        rectify: config.read.rectify,
    };
    let rec = f2e_io::read_recording(&args.recording, &options)
        .with_context(|| format!("reading recording {}", args.recording.display()))?;
    anyhow::ensure!(
        rec.frames.len() >= 2,
        "{} has {} usable frames; at least 2 are needed",
        args.recording.display(),
        rec.frames.len()
    );
    let result = f2e_pipeline::trajectory::estimate_trajectory(&rec, &traj_config)
        .with_context(|| format!("estimating the trajectory of {}", args.recording.display()))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let stamped: Vec<(f64, f2e_geom::Se3)> = result
        .world_from_camera
        .iter()
        .map(|(t, p)| (*t as f64 * 1e-9, *p))
        .collect();
    let tum = args.out.join("trajectory.tum");
    f2e_io::write_tum(&tum, &stamped).with_context(|| format!("writing {}", tum.display()))?;
    let calib = args.out.join("calibration.json");
    f2e_io::write_atomic(
        &calib,
        serde_json::to_string_pretty(&result.calibration)?.as_bytes(),
    )
    .with_context(|| format!("writing {}", calib.display()))?;
    let report = serde_json::json!({
        "recording": args.recording.display().to_string(),
        "report": result.report,
        "warnings": result.warnings,
    });
    let report_path = args.out.join("trajectory_report.json");
    f2e_io::write_atomic(
        &report_path,
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )
    .with_context(|| format!("writing {}", report_path.display()))?;
    let r = &result.report;
    outln!(
        "{} frames, sources: vision{}{}; edges: {} consecutive, {} group, {} loop, {} failed, {} rejected; {} IMU, {} robot",
        r.frames,
        if r.used_imu { "+imu" } else { "" },
        if r.used_robot { "+robot" } else { "" },
        r.edges.consecutive,
        r.edges.group,
        r.edges.loop_closure,
        r.edges.failed_registrations,
        r.edges.rejected_outliers,
        r.edges.imu,
        r.edges.robot
    );
    outln!(
        "solver: {} iterations, cost {:.4e} -> {:.4e}, converged {}",
        r.solver_iterations,
        r.solver_initial_cost,
        r.solver_final_cost,
        r.solver_converged
    );
    let s = &r.fusion_stage_seconds;
    outln!(
        "time: clouds {:.2} s, fusion {:.2} s (registration {:.2} s consecutive + {:.2} s groups, calibration {:.2} s, IMU offset profile {:.2} s, pose graph {:.2} s)",
        r.cloud_seconds,
        r.fusion_seconds,
        s.consecutive_registration,
        s.group_registration,
        s.calibration,
        s.imu_offset_profile,
        s.pose_graph
    );
    for (label, value) in f2e_pipeline::trajectory::calibration_rows(&result.calibration) {
        outln!("calibration: {label}: {value}");
    }
    for w in &result.warnings {
        outln!("warning: {w}");
    }
    outln!(
        "wrote {}, {}, {}",
        tum.display(),
        calib.display(),
        report_path.display()
    );
    Ok(())
}
