//! `fit2ear mesh`: fuse a recording's depth frames at given camera poses
//! into a mesh (TSDF + marching cubes), then cut out, clean and smooth the
//! ear. Writes `mesh.ply` (the whole fused surface, metres, colours),
//! `ear.ply` (metres), `ear.stl` (millimetres, for printing) and
//! `mesh_report.json` (settings, ear region and what each step did).

use crate::stdout::outln;
use anyhow::{Context, bail};
use f2e_geom::Se3;
use f2e_surface::{EarModelConfig, TsdfConfig, TsdfVolume, ear_model, estimate_ear_region};
use std::path::PathBuf;

/// Frames farther than this from every trajectory pose, with no poses on
/// both sides to interpolate between, are skipped.
const POSE_MATCH_TOLERANCE_S: f64 = 0.002;
/// Interpolating across a larger gap of the trajectory is refused.
const MAX_INTERPOLATION_GAP_S: f64 = 0.5;

/// Arguments of `fit2ear mesh`.
#[derive(clap::Args, Debug)]
pub struct MeshArgs {
    /// The recording folder.
    pub recording: PathBuf,
    /// Camera poses (TUM, camera-to-world, t in seconds on the frames' clock).
    #[arg(long)]
    pub trajectory: PathBuf,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// TSDF voxel size, millimetres (overrides the config file).
    #[arg(long)]
    pub voxel_mm: Option<f64>,
    /// Radius of the ear ball around where the cameras aim, millimetres
    /// (the crop `fit2ear reconstruct` uses).
    #[arg(long, default_value_t = f2e_pipeline::reconstruct::EAR_CROP_RADIUS_M * 1e3)]
    pub radius_mm: f64,
    /// A TOML file with `[read]`, `[tsdf]` and `[ear_model]` tables overriding the defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Use every n-th frame only.
    #[arg(long, default_value_t = 1)]
    pub stride: usize,
}

/// The settings of this subcommand, as a config file gives them.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
struct MeshConfig {
    read: f2e_pipeline::config::ReadConfig,
    tsdf: TsdfConfig,
    ear_model: EarModelConfig,
}

/// The pose at time `t_s`: the nearest sample if close, else interpolated
/// between the two samples around it. `poses` is sorted by time.
fn pose_at(poses: &[(f64, Se3)], t_s: f64) -> Option<Se3> {
    let i = poses.partition_point(|(t, _)| *t < t_s);
    let before = i.checked_sub(1).map(|k| &poses[k]);
    let after = poses.get(i);
    for (t, p) in [before, after].into_iter().flatten() {
        if (t - t_s).abs() <= POSE_MATCH_TOLERANCE_S {
            return Some(*p);
        }
    }
    let ((t0, p0), (t1, p1)) = (before?, after?);
    (t1 - t0 <= MAX_INTERPOLATION_GAP_S).then(|| Se3::interpolate(p0, p1, (t_s - t0) / (t1 - t0)))
}

/// Runs the subcommand.
pub fn run(args: MeshArgs) -> anyhow::Result<()> {
    let mut config = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            toml::from_str::<MeshConfig>(&text)
                .with_context(|| format!("parsing {}", path.display()))?
        }
        None => MeshConfig::default(),
    };
    if let Some(v) = args.voxel_mm {
        config.tsdf.voxel_size_m = v * 1e-3;
    }
    if !(args.radius_mm.is_finite() && args.radius_mm > 0.0) {
        bail!("--radius-mm must be positive, got {}", args.radius_mm);
    }
    if args.stride == 0 {
        bail!("--stride must be at least 1");
    }
    let options = f2e_io::ReadOptions {
        load_images: config.tsdf.integrate_color,
        max_depth_m: config.read.max_depth_m,
        rectify: config.read.rectify,
    };
    let recording = f2e_io::read_recording(&args.recording, &options)
        .with_context(|| format!("reading recording {}", args.recording.display()))?;
    for w in &recording.warnings {
        tracing::warn!("{}: {w}", args.recording.display());
    }
    let mut poses = f2e_io::read_tum(&args.trajectory)
        .with_context(|| format!("reading trajectory {}", args.trajectory.display()))?;
    poses.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut volume = TsdfVolume::new(&config.tsdf).context("TSDF settings")?;
    let mut used_poses = Vec::new();
    let mut skipped = 0usize;
    for frame in recording.frames.iter().step_by(args.stride) {
        let t_s = frame.timestamp_ns as f64 * 1e-9;
        let Some(world_from_camera) = pose_at(&poses, t_s) else {
            skipped += 1;
            tracing::warn!(
                "frame {} at {t_s:.3} s has no pose in {}; skipped",
                frame.index,
                args.trajectory.display()
            );
            continue;
        };
        let rgb = frame.rgb_view();
        volume
            .integrate(
                &frame.depth.depth_m,
                frame.depth.width,
                frame.depth.height,
                &frame.camera,
                &world_from_camera,
                rgb,
            )
            .with_context(|| {
                format!(
                    "integrating frame {} of {}",
                    frame.index,
                    args.recording.display()
                )
            })?;
        used_poses.push(world_from_camera);
    }
    if used_poses.is_empty() {
        bail!(
            "no frame of {} has a pose in {} (timestamps must match within {POSE_MATCH_TOLERANCE_S} s)",
            args.recording.display(),
            args.trajectory.display()
        );
    }
    let mesh = volume.extract_mesh();
    let region = estimate_ear_region(&used_poses, args.radius_mm * 1e-3)
        .context("locating the ear from the cameras")?;
    let ear = ear_model(&mesh, &region, &config.ear_model).context("building the ear model")?;

    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mesh_path = args.out.join("mesh.ply");
    f2e_io::write_ply_mesh(&mesh_path, &mesh, true)
        .with_context(|| format!("writing {}", mesh_path.display()))?;
    let ear_ply = args.out.join("ear.ply");
    f2e_io::write_ply_mesh(&ear_ply, &ear.mesh, true)
        .with_context(|| format!("writing {}", ear_ply.display()))?;
    let ear_stl = args.out.join("ear.stl");
    f2e_io::write_stl(&ear_stl, &ear.mesh)
        .with_context(|| format!("writing {}", ear_stl.display()))?;
    let report = serde_json::json!({
        "recording": args.recording,
        "trajectory": args.trajectory,
        "frames_integrated": volume.frames_integrated(),
        "frames_skipped": skipped,
        "config": config,
        "truncation_m": volume.derived().truncation_m,
        "tsdf_blocks": volume.block_count(),
        "tsdf_memory_bytes": volume.memory_bytes(),
        "mesh_vertices": mesh.vertices.len(),
        "mesh_triangles": mesh.triangles.len(),
        "ear_region": region,
        "ear_model": ear.report,
    });
    let report_path = args.out.join("mesh_report.json");
    f2e_io::write_atomic(
        &report_path,
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )
    .with_context(|| format!("writing {}", report_path.display()))?;
    outln!(
        "fused {} frames ({} skipped) into {} triangles; ear model {} triangles, {:.0} mm², {} holes filled -> {}",
        volume.frames_integrated(),
        skipped,
        mesh.triangles.len(),
        ear.mesh.triangles.len(),
        ear.report.area_m2 * 1e6,
        ear.report.holes_filled,
        args.out.display()
    );
    Ok(())
}
