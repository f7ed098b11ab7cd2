//! `fit2ear mould`: an earplug STL to a two-part casting mould
//! (`mould_a.stl`, `mould_b.stl` in the plug's frame, `mould.3mf` with both
//! halves laid flat for printing, millimetres) and a JSON report.

use std::path::PathBuf;

use anyhow::Context;
use f2e_earplug::{MouldConfig, build_mould};

/// Arguments of `fit2ear mould`.
#[derive(clap::Args, Debug)]
pub struct MouldArgs {
    /// The earplug (binary or ASCII STL, millimetres).
    pub plug: PathBuf,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Wall around the cavity, mm.
    #[arg(long)]
    pub wall_mm: Option<f64>,
    /// Pour sprue diameter, mm.
    #[arg(long)]
    pub sprue_mm: Option<f64>,
    /// Air vent diameter, mm.
    #[arg(long)]
    pub vent_mm: Option<f64>,
    /// Pin/socket print clearance, mm.
    #[arg(long)]
    pub clearance_mm: Option<f64>,
    /// Signed-distance grid spacing, mm.
    #[arg(long)]
    pub voxel_mm: Option<f64>,
    /// A TOML file with a `MouldConfig` (flags override it).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: MouldArgs) -> anyhow::Result<()> {
    let mut config = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            toml::from_str(&text)
                .with_context(|| format!("parsing {} as a mould config", path.display()))?
        }
        None => MouldConfig::default(),
    };
    for (flag, field) in [
        (args.wall_mm, &mut config.wall_m),
        (args.sprue_mm, &mut config.sprue_diameter_m),
        (args.vent_mm, &mut config.vent_diameter_m),
        (args.clearance_mm, &mut config.key_clearance_m),
        (args.voxel_mm, &mut config.voxel_size_m),
    ] {
        if let Some(v) = flag {
            *field = v * 1e-3;
        }
    }
    config.validate()?;
    let plug = f2e_io::read_stl(&args.plug)
        .with_context(|| format!("reading the earplug {}", args.plug.display()))?;
    let m = build_mould(&plug, &config).context("building the mould")?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    for (name, mesh) in [("mould_a.stl", &m.half_a), ("mould_b.stl", &m.half_b)] {
        let path = args.out.join(name);
        f2e_io::write_stl(&path, mesh).with_context(|| format!("writing {}", path.display()))?;
    }
    let tmf = args.out.join("mould.3mf");
    f2e_io::write_3mf(
        &tmf,
        &[("mould_a", &m.half_a_print), ("mould_b", &m.half_b_print)],
    )
    .with_context(|| format!("writing {}", tmf.display()))?;
    let report = serde_json::json!({
        "draw_direction": m.draw_direction.as_slice(),
        "undercut_area_mm2": m.undercut_area_m2 * 1e6,
        "max_undercut_depth_mm": m.max_undercut_depth_m * 1e3,
        "cavity_volume_mm3": m.cavity_volume_m3 * 1e9,
        "plug_volume_mm3": m.plug_volume_m3 * 1e9,
        "cavity_volume_error": m.cavity_volume_error,
        "key_clearance_measured_mm": m.key_clearance_measured_m * 1e3,
        "key_positions_mm": m.key_positions.iter().map(|k| (k * 1e3).as_slice().to_vec()).collect::<Vec<_>>(),
        "sprue_position_mm": (m.sprue_position * 1e3).as_slice(),
        "vent_positions_mm": m.vent_positions.iter().map(|k| (k * 1e3).as_slice().to_vec()).collect::<Vec<_>>(),
        "checks_a": m.checks_a,
        "checks_b": m.checks_b,
        "config": config,
    });
    let path = args.out.join("mould_report.json");
    f2e_io::write_atomic(&path, serde_json::to_string_pretty(&report)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    println!(
        "mould: undercut {:.2} mm² (deepest {:.2} mm), cavity {:.1} mm³ vs plug {:.1} mm³ ({:.2} %), key gap {:.2} mm, {} vents -> {}",
        m.undercut_area_m2 * 1e6,
        m.max_undercut_depth_m * 1e3,
        m.cavity_volume_m3 * 1e9,
        m.plug_volume_m3 * 1e9,
        m.cavity_volume_error * 100.0,
        m.key_clearance_measured_m * 1e3,
        m.vent_positions.len(),
        args.out.display()
    );
    Ok(())
}
