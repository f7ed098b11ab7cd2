//! `fit2ear earplug`: an ear model (PLY, metres, normals skin to air) to a
//! printable earplug (`earplug.stl`, `earplug.3mf`, millimetres) and a JSON
//! report (volume, bounding size, canal length, minimum wall thickness, mesh
//! checks, anatomy, effective config).

use crate::stdout::outln;
use std::path::{Path, PathBuf};

use anyhow::Context;
use f2e_earplug::{EarHint, EarplugConfig, build_earplug, detect_anatomy, plug_surface};
use f2e_geom::Vec3;

/// Arguments of `fit2ear earplug`.
#[derive(clap::Args, Debug)]
pub struct EarplugArgs {
    /// The ear model (PLY mesh, metres).
    pub ear: PathBuf,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Fit allowance towards the skin, mm (negative for a loose fit).
    #[arg(long, allow_hyphen_values = true)]
    pub fit_mm: Option<f64>,
    /// Canal length past the entrance, mm.
    #[arg(long)]
    pub canal_mm: Option<f64>,
    /// Vent / sound-bore diameter, mm (0 for a solid plug).
    #[arg(long)]
    pub vent_mm: Option<f64>,
    /// Add a pull tab.
    #[arg(long, action = clap::ArgAction::Set)]
    pub pull_tab: Option<bool>,
    /// Signed-distance grid spacing, mm.
    #[arg(long)]
    pub voxel_mm: Option<f64>,
    /// A TOML file with an `EarplugConfig` (flags override it).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Rough ear centre "x,y,z" in metres (mesh frame), with --hint-outward.
    #[arg(long, requires = "hint_outward", allow_hyphen_values = true)]
    pub hint_center: Option<String>,
    /// Rough outward direction "x,y,z" (mesh frame), with --hint-center.
    #[arg(long, requires = "hint_center", allow_hyphen_values = true)]
    pub hint_outward: Option<String>,
}

fn parse_vec3(s: &str, what: &str) -> anyhow::Result<Vec3> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what}: expected \"x,y,z\", got {s:?}"))?;
    anyhow::ensure!(v.len() == 3, "{what}: expected 3 numbers, got {}", v.len());
    Ok(Vec3::new(v[0], v[1], v[2]))
}

/// The effective earplug config: file, then flags.
fn earplug_config(args: &EarplugArgs) -> anyhow::Result<EarplugConfig> {
    let mut config = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            toml::from_str(&text)
                .with_context(|| format!("parsing {} as an earplug config", path.display()))?
        }
        None => EarplugConfig::default(),
    };
    if let Some(v) = args.fit_mm {
        config.fit_allowance_m = v * 1e-3;
    }
    if let Some(v) = args.canal_mm {
        config.canal_length_m = v * 1e-3;
    }
    if let Some(v) = args.vent_mm {
        config.vent_diameter_m = (v > 0.0).then_some(v * 1e-3);
    }
    if let Some(v) = args.pull_tab {
        config.pull_tab = v;
    }
    if let Some(v) = args.voxel_mm {
        config.voxel_size_m = v * 1e-3;
    }
    config.validate()?;
    Ok(config)
}

/// Runs the subcommand.
pub fn run(args: EarplugArgs) -> anyhow::Result<()> {
    let config = earplug_config(&args)?;
    let hint = match (&args.hint_center, &args.hint_outward) {
        (Some(c), Some(o)) => Some(EarHint {
            ear_center: parse_vec3(c, "--hint-center")?,
            outward: parse_vec3(o, "--hint-outward")?,
        }),
        _ => None,
    };
    let ear = f2e_io::read_ply_mesh(&args.ear)
        .with_context(|| format!("reading the ear model {}", args.ear.display()))?;
    let ear = plug_surface(&ear, &config);
    let anatomy = detect_anatomy(&ear, hint.as_ref())
        .with_context(|| format!("finding the canal and concha in {}", args.ear.display()))?;
    let plug = build_earplug(&ear, &anatomy, &config).context("building the earplug")?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    write_outputs(&args.out, &plug, &config)?;
    outln!(
        "earplug: volume {:.1} mm³, size {:.1} x {:.1} x {:.1} mm, canal {:.2} mm, min wall {:.2} mm, {} triangles -> {}",
        plug.volume_m3 * 1e9,
        plug.bounding_size_m.x * 1e3,
        plug.bounding_size_m.y * 1e3,
        plug.bounding_size_m.z * 1e3,
        plug.canal_length_m * 1e3,
        plug.min_wall_thickness_m * 1e3,
        plug.mesh.triangles.len(),
        args.out.display()
    );
    Ok(())
}

fn write_outputs(
    out: &Path,
    plug: &f2e_earplug::EarplugResult,
    config: &EarplugConfig,
) -> anyhow::Result<()> {
    let stl = out.join("earplug.stl");
    f2e_io::write_stl(&stl, &plug.mesh).with_context(|| format!("writing {}", stl.display()))?;
    let tmf = out.join("earplug.3mf");
    f2e_io::write_3mf(&tmf, &[("earplug", &plug.mesh)])
        .with_context(|| format!("writing {}", tmf.display()))?;
    let report = serde_json::json!({
        "volume_mm3": plug.volume_m3 * 1e9,
        "bounding_size_mm": (plug.bounding_size_m * 1e3).as_slice(),
        "canal_length_mm": plug.canal_length_m * 1e3,
        "min_wall_thickness_mm": plug.min_wall_thickness_m * 1e3,
        "faceplate_edge_min_thickness_mm": plug.faceplate_edge_min_thickness_m * 1e3,
        "skin_fit_rms_mm": plug.skin_fit_rms_m * 1e3,
        "skin_fit_max_mm": plug.skin_fit_max_m * 1e3,
        "checks": plug.checks,
        "anatomy": plug.anatomy,
        // The mould forms the vent with core pins along this path (`fit2ear mould` reads it).
        "vent": plug.vent.map(|v| serde_json::json!({
            "path_mm": v.path.iter().map(|p| (p * 1e3).as_slice().to_vec()).collect::<Vec<_>>(),
            "diameter_mm": 2.0 * v.radius_m * 1e3,
        })),
        "config": config,
    });
    let path = out.join("earplug_report.json");
    let text = serde_json::to_string_pretty(&report)?;
    f2e_io::write_atomic(&path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
