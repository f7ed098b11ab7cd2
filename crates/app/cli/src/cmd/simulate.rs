//! `fit2ear simulate` and `fit2ear simulate-dataset`: simulated recordings
//! with ground truth, one folder or the paper's 96-recording layout.

use crate::stdout::outln;
use anyhow::Context;
use f2e_geom::Vec3;
use f2e_io::{Capture, Side};
use f2e_sim::{Scene, SimConfig};
use std::path::{Path, PathBuf};

/// How the phone moves.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum CaptureArg {
    /// Held by the Niryo Ned (writes joints.txt).
    Robot,
    /// Free hand.
    Hand,
}

/// Which ear.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SideArg {
    /// Left ear.
    #[value(name = "L", alias = "l")]
    L,
    /// Right ear.
    #[value(name = "R", alias = "r")]
    R,
}

/// Units of an external mesh.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnitsArg {
    /// Millimetres.
    Mm,
    /// Metres.
    M,
}

/// Arguments of `fit2ear simulate`.
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// The recording folder to write (created; must not exist or be empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Robot arm or free hand.
    #[arg(long, value_enum, default_value = "robot")]
    pub capture: CaptureArg,
    /// Put the printed feature card around the ear.
    #[arg(long)]
    pub card: bool,
    /// Which ear.
    #[arg(long, value_enum, default_value = "R")]
    pub side: SideArg,
    /// Subject pseudonym (no '_'); the head shape follows from it.
    #[arg(long, default_value = "sim01")]
    pub subject: String,
    /// Seed of the noise and the path.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of frames (10 Hz).
    #[arg(long)]
    pub frames: Option<u32>,
    /// Depth width (TrueDepth sizes: 640x480, 640x360, 320x240, 320x180, 160x120).
    #[arg(long)]
    pub width: Option<u32>,
    /// Depth height.
    #[arg(long)]
    pub height: Option<u32>,
    /// A simulator config (TOML, any subset of SimConfig); flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write invalid depth as 0 instead of NaN.
    #[arg(long)]
    pub invalid_zero: bool,
    /// An external head mesh (.ply, .stl, .obj) instead of the parametric head.
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// Units of --mesh.
    #[arg(long, value_enum, default_value = "mm")]
    pub units: UnitsArg,
    /// With --mesh: the ear's centre "x,y,z" in the mesh's units.
    #[arg(long, value_delimiter = ',', num_args = 3, allow_hyphen_values = true)]
    pub ear_center: Option<Vec<f64>>,
    /// With --mesh: the ear's outward direction "x,y,z".
    #[arg(long, value_delimiter = ',', num_args = 3, allow_hyphen_values = true)]
    pub ear_outward: Option<Vec<f64>>,
}

fn load_config(path: Option<&Path>) -> anyhow::Result<SimConfig> {
    match path {
        None => Ok(SimConfig::default()),
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            toml::from_str(&text)
                .with_context(|| format!("{}: not a valid simulator config", p.display()))
        }
    }
}

fn external_scene(args: &SimulateArgs, cfg: &SimConfig) -> anyhow::Result<Option<Scene>> {
    let Some(path) = &args.mesh else {
        return Ok(None);
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let mut mesh = match ext.as_str() {
        "ply" => f2e_io::read_ply_mesh(path)?,
        "stl" => f2e_io::read_stl(path)?,
        "obj" => f2e_io::read_obj(path)?,
        _ => anyhow::bail!(
            "{}: unknown mesh type (use .ply, .stl or .obj)",
            path.display()
        ),
    };
    if mesh.triangles.is_empty() {
        anyhow::bail!("{}: the mesh has no triangles", path.display());
    }
    let scale = match args.units {
        UnitsArg::Mm => 1e-3,
        UnitsArg::M => 1.0,
    };
    for v in &mut mesh.vertices {
        *v *= scale;
    }
    mesh.validate()
        .with_context(|| format!("{}", path.display()))?;
    let (Some(c), Some(o)) = (&args.ear_center, &args.ear_outward) else {
        anyhow::bail!("--mesh needs --ear-center x,y,z and --ear-outward x,y,z");
    };
    let center = Vec3::new(c[0], c[1], c[2]) * scale;
    let outward = Vec3::new(o[0], o[1], o[2]);
    if outward.norm().is_nan() || outward.norm() <= 0.0 {
        anyhow::bail!("--ear-outward must be a non-zero direction");
    }
    Ok(Some(Scene::from_mesh(
        mesh,
        cfg.side,
        center,
        outward,
        f2e_sim::subject::skin_tone(cfg),
    )))
}

fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    let style = indicatif::ProgressStyle::with_template(&format!(
        "{what} {{bar:40}} {{pos}}/{{len}} [{{elapsed_precise}} < {{eta_precise}}]"
    ))
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

/// Runs `fit2ear simulate`.
pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    let mut cfg = load_config(args.config.as_deref())?;
    cfg.seed = args.seed;
    cfg.subject = args.subject.clone();
    cfg.capture = match args.capture {
        CaptureArg::Robot => Capture::Robot,
        CaptureArg::Hand => Capture::Hand,
    };
    cfg.side = match args.side {
        SideArg::L => Side::Left,
        SideArg::R => Side::Right,
    };
    cfg.feature_card |= args.card;
    cfg.invalid_as_zero |= args.invalid_zero;
    if let Some(n) = args.frames {
        cfg.frames = n;
    }
    match (args.width, args.height) {
        (Some(w), Some(h)) => {
            cfg.camera.width = w;
            cfg.camera.height = h;
        }
        (None, None) => {}
        _ => anyhow::bail!("give both --width and --height"),
    }
    let scene = external_scene(&args, &cfg)?;
    if scene.is_some() && cfg.feature_card {
        anyhow::bail!("--card is not available with --mesh");
    }
    let bar = progress_bar(cfg.frames as u64, "simulating");
    let summary = f2e_sim::simulate_with_scene(&cfg, scene, &args.out, &mut |done, _| {
        bar.set_position(done as u64)
    })
    .with_context(|| format!("simulating into {}", args.out.display()))?;
    bar.finish_and_clear();
    outln!(
        "{}: {} frames, {} IMU samples, {} joint samples, {:.1} % valid depth; {:.1} s ({:.2} frames/s rendering)",
        summary.out_dir.display(),
        summary.frames,
        summary.imu_samples,
        summary.joint_samples,
        100.0 * summary.valid_depth_fraction,
        summary.total_s,
        summary.frames as f64 / summary.render_s.max(1e-9)
    );
    Ok(())
}

/// Arguments of `fit2ear simulate-dataset`.
#[derive(clap::Args, Debug)]
pub struct SimulateDatasetArgs {
    /// The dataset folder (recordings are written inside it).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of subjects (x 2 ears x robot/hand x card/no card).
    #[arg(long, default_value_t = 12)]
    pub subjects: u32,
    /// Frames per recording.
    #[arg(long, default_value_t = 100)]
    pub frames: u32,
    /// Depth width.
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    /// Depth height.
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Base seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A simulator config (TOML) for every recording.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Runs `fit2ear simulate-dataset`.
pub fn run_dataset(args: SimulateDatasetArgs) -> anyhow::Result<()> {
    let base = load_config(args.config.as_deref())?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut jobs = Vec::new();
    for s in 0..args.subjects {
        for side in [Side::Left, Side::Right] {
            for capture in [Capture::Robot, Capture::Hand] {
                for card in [false, true] {
                    let mut cfg = base.clone();
                    cfg.subject = format!("S{:02}", s + 1);
                    cfg.side = side;
                    cfg.capture = capture;
                    cfg.feature_card = card;
                    cfg.frames = args.frames;
                    cfg.camera.width = args.width;
                    cfg.camera.height = args.height;
                    cfg.seed = args.seed.wrapping_mul(1000).wrapping_add(jobs.len() as u64);
                    jobs.push(cfg);
                }
            }
        }
    }
    let total_frames = jobs.iter().map(|c| c.frames as u64).sum();
    let bar = progress_bar(total_frames, "simulating dataset");
    let start = std::time::Instant::now();
    let mut done_frames = 0u64;
    let mut render_s = 0.0;
    for cfg in &jobs {
        let dir = args.out.join(cfg.folder_name());
        bar.set_message(cfg.folder_name());
        let summary = f2e_sim::simulate_with_scene(cfg, None, &dir, &mut |done, _| {
            bar.set_position(done_frames + done as u64)
        })
        .with_context(|| format!("simulating {}", dir.display()))?;
        done_frames += summary.frames as u64;
        render_s += summary.render_s;
    }
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    outln!(
        "{}: {} recordings, {} frames in {:.1} s ({:.2} frames/s overall, {:.2} frames/s rendering)",
        args.out.display(),
        jobs.len(),
        done_frames,
        wall,
        done_frames as f64 / wall.max(1e-9),
        done_frames as f64 / render_s.max(1e-9)
    );
    Ok(())
}
