//! `fit2ear eval-surface`: Chamfer distance, accuracy and completeness of a
//! mesh against a reference surface inside a ball around the ear.

use crate::stdout::outln;
use anyhow::{Context, bail};
use f2e_geom::{Se3, TriangleMesh, Vec3};
use f2e_surface::{
    SurfaceMetrics, SurfaceMetricsConfig, VisibilityConfig, surface_metrics_with, visible_triangles,
};
use std::path::{Path, PathBuf};

/// Arguments of `fit2ear eval-surface`.
#[derive(clap::Args, Debug)]
pub struct EvalSurfaceArgs {
    /// The mesh to evaluate (PLY, STL in mm, OBJ; metres inside).
    pub mesh: PathBuf,
    /// The reference surface, e.g. `groundtruth/surface.ply`.
    pub reference: PathBuf,
    /// Radius of the evaluation ball, millimetres.
    #[arg(long, default_value_t = 25.0)]
    pub radius_mm: f64,
    /// Centre of the ball `x,y,z` in metres; default: `ear_center_in_world`
    /// of the `truth.json` beside the reference.
    #[arg(long, value_delimiter = ',', num_args = 3, allow_hyphen_values = true)]
    pub center: Option<Vec<f64>>,
    /// Measure completeness only on the reference the cameras of this
    /// recording could see (its frames' intrinsics at the poses of
    /// `groundtruth/trajectory.tum`, or of `--trajectory`).
    #[arg(long)]
    pub recording: Option<PathBuf>,
    /// Camera poses for the visibility mask (TUM); default: the recording's ground truth.
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Also write the metrics as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

fn read_mesh(path: &Path) -> anyhow::Result<TriangleMesh> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let mesh = match ext.as_str() {
        "ply" => f2e_io::read_ply_mesh(path)?,
        "stl" => f2e_io::read_stl(path)?,
        "obj" => f2e_io::read_obj(path)?,
        _ => bail!(
            "{}: unknown mesh format (use .ply, .stl or .obj)",
            path.display()
        ),
    };
    if mesh.triangles.is_empty() {
        bail!("{}: the mesh has no triangles", path.display());
    }
    Ok(mesh)
}

fn center_from_truth(reference: &Path) -> anyhow::Result<Vec3> {
    let truth = reference
        .parent()
        .unwrap_or(Path::new("."))
        .join("truth.json");
    let text = std::fs::read_to_string(&truth)
        .with_context(|| format!("no --center given and {} cannot be read", truth.display()))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", truth.display()))?;
    let c: Vec<f64> = value
        .get("ear_center_in_world")
        .and_then(|v| serde_json::from_value(v.clone()).ok())
        .with_context(|| format!("{} has no ear_center_in_world [x, y, z]", truth.display()))?;
    match c.as_slice() {
        [x, y, z] => Ok(Vec3::new(*x, *y, *z)),
        _ => bail!(
            "{}: ear_center_in_world must have 3 numbers",
            truth.display()
        ),
    }
}

fn visibility_mask(
    args: &EvalSurfaceArgs,
    recording: &Path,
    reference: &TriangleMesh,
    center: Vec3,
    radius_m: f64,
) -> anyhow::Result<Vec<bool>> {
    let options = f2e_io::ReadOptions {
        load_images: false,
        ..f2e_io::ReadOptions::default()
    };
    let rec = f2e_io::read_recording(recording, &options)
        .with_context(|| format!("reading {}", recording.display()))?;
    let traj_path = args
        .trajectory
        .clone()
        .unwrap_or_else(|| recording.join("groundtruth").join("trajectory.tum"));
    let mut poses =
        f2e_io::read_tum(&traj_path).with_context(|| format!("reading {}", traj_path.display()))?;
    poses.sort_by(|a, b| a.0.total_cmp(&b.0));
    let views: Vec<(f2e_geom::PinholeCamera, Se3)> = rec
        .frames
        .iter()
        .filter_map(|f| {
            let t = f.timestamp_ns as f64 * 1e-9;
            let i = poses.partition_point(|(pt, _)| *pt < t);
            [i.checked_sub(1), Some(i)]
                .into_iter()
                .flatten()
                .filter_map(|k| poses.get(k))
                .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
                .filter(|(pt, _)| (pt - t).abs() < 0.01)
                .map(|(_, p)| (f.camera, *p))
        })
        .collect();
    if views.is_empty() {
        bail!(
            "no frame of {} has a pose in {}",
            recording.display(),
            traj_path.display()
        );
    }
    Ok(visible_triangles(
        reference,
        &views,
        Some((center, radius_m)),
        &VisibilityConfig::default(),
    ))
}

fn print_metrics(m: &SurfaceMetrics, center: &Vec3, radius_mm: f64, masked: bool) {
    let mm = |v: f64| v * 1e3;
    outln!(
        "ball: centre ({:.4}, {:.4}, {:.4}) m, radius {radius_mm:.1} mm; {} mesh samples, {} reference samples{}",
        center.x,
        center.y,
        center.z,
        m.reconstruction_samples,
        m.reference_samples,
        if masked { " (visible part)" } else { "" }
    );
    outln!("chamfer       {:.4} mm", mm(m.chamfer_m));
    outln!(
        "accuracy      mean {:.4} mm  p95 {:.4} mm",
        mm(m.accuracy_mean_m),
        mm(m.accuracy_p95_m)
    );
    outln!(
        "completeness  mean {:.4} mm  p95 {:.4} mm",
        mm(m.completeness_mean_m),
        mm(m.completeness_p95_m)
    );
    outln!("p95 (both)    {:.4} mm", mm(m.p95_m));
    outln!("threshold   precision  completeness  F-score");
    for t in &m.thresholds {
        outln!(
            "{:6.2} mm   {:9.4}  {:12.4}  {:7.4}",
            mm(t.threshold_m),
            t.precision,
            t.completeness,
            t.f_score
        );
    }
}

/// Runs the subcommand.
pub fn run(args: EvalSurfaceArgs) -> anyhow::Result<()> {
    if !(args.radius_mm.is_finite() && args.radius_mm > 0.0) {
        bail!("--radius-mm must be positive, got {}", args.radius_mm);
    }
    let mesh = read_mesh(&args.mesh)?;
    let reference = read_mesh(&args.reference)?;
    let center = match &args.center {
        Some(c) if c.len() == 3 => Vec3::new(c[0], c[1], c[2]),
        Some(c) => bail!("--center needs 3 numbers, got {}", c.len()),
        None => center_from_truth(&args.reference)?,
    };
    let radius_m = args.radius_mm * 1e-3;
    let mask = match &args.recording {
        Some(rec) => Some(visibility_mask(&args, rec, &reference, center, radius_m)?),
        None => None,
    };
    let config = SurfaceMetricsConfig::default();
    let metrics = surface_metrics_with(
        &mesh,
        &reference,
        mask.as_deref(),
        &center,
        radius_m,
        &config,
    );
    if metrics.reconstruction_samples == 0 || metrics.reference_samples == 0 {
        bail!(
            "nothing to compare inside the {:.1} mm ball: {} mesh and {} reference samples (wrong --center?)",
            args.radius_mm,
            metrics.reconstruction_samples,
            metrics.reference_samples
        );
    }
    print_metrics(&metrics, &center, args.radius_mm, mask.is_some());
    if let Some(path) = &args.json {
        let value = serde_json::json!({ "center_in_world": [center.x, center.y, center.z], "radius_m": radius_m, "visible_only": mask.is_some(), "metrics": metrics });
        f2e_io::write_atomic(path, serde_json::to_string_pretty(&value)?.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
