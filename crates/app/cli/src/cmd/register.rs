//! `fit2ear register`: registers two frames of a recording and prints
//! `target_from_source`, fitness, inlier RMSE, iterations and time; with
//! `groundtruth/` present also the rotation and translation error.

use crate::stdout::outln;
use anyhow::{Context, bail};
use f2e_geom::Se3;
use f2e_io::{Frame, ReadOptions, read_groundtruth, read_recording};
use f2e_register::{
    DepthToCloudConfig, IcpConfig, IcpResult, LocalMethod, PreparedCloud, RegistrationConfig,
    colored_icp, depth_to_cloud, gicp, icp_point_to_plane, prepare, register_pair,
};
use std::path::PathBuf;
use std::time::Instant;

/// The registration method.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// FPFH + RANSAC from scratch, then coarse-to-fine point-to-plane ICP.
    FpfhRansac,
    /// Point-to-plane ICP from the identity (or `--global-init`).
    Icp,
    /// Generalized ICP from the identity (or `--global-init`).
    Gicp,
    /// Coloured ICP from the identity (or `--global-init`).
    Colored,
}

/// Arguments of `fit2ear register`.
#[derive(clap::Args, Debug)]
pub struct RegisterArgs {
    /// The recording folder.
    pub recording: PathBuf,
    /// Frame number `n` (as in `depth_{n}.data`) of the source frame.
    #[arg(long)]
    pub source: u32,
    /// Frame number `n` of the target frame.
    #[arg(long)]
    pub target: u32,
    /// Registration method.
    #[arg(long, value_enum, default_value_t = Method::FpfhRansac)]
    pub method: Method,
    /// Start the ICP methods from FPFH + RANSAC instead of the identity.
    #[arg(long)]
    pub global_init: bool,
    /// Voxel size of the clouds, millimetres (default 1.5, or the config's);
    /// the periphery's voxel and the registration's lengths scale with it.
    #[arg(long)]
    pub voxel_mm: Option<f64>,
    /// RANSAC seed (default 0, or the config's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// A TOML file overriding any subset of `fit2ear config --default`: its
    /// `[trajectory.cloud]` and `[trajectory.register]` tables make the
    /// clouds and the registration exactly the pipeline's.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// What the command reports.
#[derive(serde::Serialize)]
struct Report {
    source: u32,
    target: u32,
    method: String,
    target_from_source: [[f64; 4]; 4],
    fitness: f64,
    inlier_rmse_m: f64,
    iterations: usize,
    converged: bool,
    num_points_source: usize,
    num_points_target: usize,
    time_s: f64,
    rotation_error_deg: Option<f64>,
    translation_error_mm: Option<f64>,
}

/// Runs the subcommand.
pub fn run(args: RegisterArgs) -> anyhow::Result<()> {
    if let Some(v) = args.voxel_mm
        && !(v > 0.0 && v.is_finite())
    {
        bail!("--voxel-mm {v} must be > 0");
    }
    let (depth_cfg, config) = configs(&args)?;
    let recording = read_recording(&args.recording, &ReadOptions::default())
        .with_context(|| format!("reading recording {}", args.recording.display()))?;
    let find = |n: u32| {
        recording
            .frames
            .iter()
            .position(|f| f.index == n)
            .with_context(|| format!("frame {n} not found in {}", args.recording.display()))
    };
    let (si, ti) = (find(args.source)?, find(args.target)?);
    let started = Instant::now();
    let source = frame_cloud(&recording.frames[si], &depth_cfg)?;
    let target = frame_cloud(&recording.frames[ti], &depth_cfg)?;
    let (ns, nt) = (source.len(), target.len());
    let (target_from_source, fitness, rmse_m, iterations, converged) = match args.method {
        Method::FpfhRansac => {
            let (s, t) = prepare_both(source, target, &config)?;
            let r = register_pair(&s, &t, None, &config)?;
            (
                r.target_from_source,
                r.fitness,
                r.rmse_m,
                r.iterations,
                r.converged,
            )
        }
        method => {
            let guess = if args.global_init {
                let (s, t) = prepare_both(source.clone(), target.clone(), &config)?;
                register_pair(&s, &t, None, &config)?
                    .global
                    .map_or(Se3::identity(), |g| g.target_from_source)
            } else {
                Se3::identity()
            };
            let icp = IcpConfig {
                max_iterations: 60,
                ..config.icp.clone()
            };
            let r: IcpResult = match method {
                Method::Gicp => gicp(&source, &target, &guess, &icp)?,
                Method::Colored => colored_icp(&source, &target, &guess, &icp)?,
                _ => icp_point_to_plane(&source, &target, &guess, &icp)?,
            };
            (
                r.target_from_source,
                r.fitness,
                r.rmse_m,
                r.iterations,
                r.converged,
            )
        }
    };
    let time_s = started.elapsed().as_secs_f64();
    let truth = groundtruth_target_from_source(&args, &recording.frames, si, ti)?;
    let errors = truth.map(|t| {
        let e = t.inverse() * target_from_source;
        (e.rotation_angle().to_degrees(), e.translation.norm() * 1e3)
    });
    let m = target_from_source.matrix();
    let report = Report {
        source: args.source,
        target: args.target,
        method: format!("{:?}", args.method),
        target_from_source: std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)])),
        fitness,
        inlier_rmse_m: rmse_m,
        iterations,
        converged,
        num_points_source: ns,
        num_points_target: nt,
        time_s,
        rotation_error_deg: errors.map(|e| e.0),
        translation_error_mm: errors.map(|e| e.1),
    };
    print_report(&report, args.json)
}

/// The cloud and registration settings: the config file's (or the
/// defaults), at `--voxel-mm` with the lengths scaled to it, `--seed`, and
/// the local method of `--method`.
fn configs(args: &RegisterArgs) -> anyhow::Result<(DepthToCloudConfig, RegistrationConfig)> {
    let (mut cloud, mut config) = match &args.config {
        Some(path) => {
            let c = super::reconstruct::load_config(Some(path))?.trajectory;
            (c.cloud, c.register)
        }
        None => (DepthToCloudConfig::default(), RegistrationConfig::default()),
    };
    let voxel_m = args.voxel_mm.map_or(cloud.voxel_size_m, |v| v * 1e-3);
    // The lengths are tuned for the cloud's voxel; scale them with the new one.
    let s = voxel_m / cloud.voxel_size_m;
    cloud.voxel_size_m = voxel_m;
    cloud.periphery_voxel_size_m *= s;
    config.fpfh.radius_m *= s;
    config.normal.radius_m *= s;
    config.ransac.max_correspondence_distance_m *= s;
    if let Some(d) = &mut config.ransac.checkers.distance_m {
        *d *= s;
    }
    for l in &mut config.levels {
        l.voxel_size_m *= s;
        l.max_correspondence_distance_m *= s;
    }
    config.icp.max_correspondence_distance_m *= s;
    config.max_rmse_m *= s;
    if let Some(seed) = args.seed {
        config.ransac.seed = seed;
    }
    config.method = match args.method {
        Method::Gicp => LocalMethod::Gicp,
        Method::Colored => LocalMethod::Colored,
        _ => LocalMethod::PointToPlane,
    };
    Ok((cloud, config))
}

fn frame_cloud(frame: &Frame, config: &DepthToCloudConfig) -> anyhow::Result<f2e_geom::PointCloud> {
    let rgb = frame
        .image
        .as_ref()
        .map(|i| (i.rgb.as_slice(), i.width, i.height));
    depth_to_cloud(
        &frame.depth.depth_m,
        frame.depth.width,
        frame.depth.height,
        &frame.camera,
        rgb,
        config,
    )
    .with_context(|| format!("frame {}: depth to cloud", frame.index))
}

fn prepare_both(
    source: f2e_geom::PointCloud,
    target: f2e_geom::PointCloud,
    config: &RegistrationConfig,
) -> anyhow::Result<(PreparedCloud, PreparedCloud)> {
    Ok((
        prepare(source, config).context("preparing the source cloud")?,
        prepare(target, config).context("preparing the target cloud")?,
    ))
}

/// The true `target_from_source` from `groundtruth/trajectory.tum`, matched
/// to frames by position when the counts agree, else by nearest time.
fn groundtruth_target_from_source(
    args: &RegisterArgs,
    frames: &[Frame],
    si: usize,
    ti: usize,
) -> anyhow::Result<Option<Se3>> {
    let Some(gt) = read_groundtruth(&args.recording).context("reading groundtruth/")? else {
        return Ok(None);
    };
    let poses = &gt.world_from_camera;
    if poses.is_empty() {
        return Ok(None);
    }
    let pick = |k: usize| -> Se3 {
        if poses.len() == frames.len() {
            return poses[k].1;
        }
        let t = frames[k].timestamp_ns as f64 * 1e-9;
        poses
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .map_or(Se3::identity(), |p| p.1)
    };
    Ok(Some(pick(ti).inverse() * pick(si)))
}

fn print_report(r: &Report, json: bool) -> anyhow::Result<()> {
    if json {
        outln!("{}", serde_json::to_string_pretty(r)?);
        return Ok(());
    }
    outln!(
        "register frame {} -> frame {} ({})",
        r.source,
        r.target,
        r.method
    );
    outln!("target_from_source (metres):");
    for row in &r.target_from_source {
        outln!(
            "  {:>12.8} {:>12.8} {:>12.8} {:>12.8}",
            row[0],
            row[1],
            row[2],
            row[3]
        );
    }
    outln!(
        "points:      {} source, {} target",
        r.num_points_source,
        r.num_points_target
    );
    outln!("fitness:     {:.4}", r.fitness);
    outln!("inlier RMSE: {:.4} mm", r.inlier_rmse_m * 1e3);
    outln!("iterations:  {}", r.iterations);
    outln!("converged:   {}", r.converged);
    outln!("time:        {:.3} s", r.time_s);
    if let (Some(deg), Some(mm)) = (r.rotation_error_deg, r.translation_error_mm) {
        outln!("error:       {deg:.4} deg, {mm:.4} mm (against groundtruth/)");
    }
    Ok(())
}
