//! `fit2ear mould`: an earplug STL to a two-part casting mould
//! (`mould_a.stl`, `mould_b.stl` in the plug's frame, `mould.3mf` with both
//! halves laid flat for printing, millimetres) and a JSON report.

use crate::stdout::outln;
use std::path::{Path, PathBuf};

use anyhow::Context;
use f2e_earplug::{MouldConfig, MouldCore, VentBore, build_mould_with_cores};
use f2e_geom::Vec3;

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
    /// The plug's `earplug_report.json` (default: the one beside the STL, if
    /// any): its vent is formed by two core pins instead of being moulded as
    /// an undercut.
    #[arg(long)]
    pub plug_report: Option<PathBuf>,
    /// Mould the vent as part of the cavity (no core pins).
    #[arg(long)]
    pub no_cores: bool,
    /// Take the mould material that undercuts trap out of both halves as a
    /// third part, `mould_insert.stl`, to print in PVA or BVOH with half A
    /// (two-material printer) and dissolve out of the cast: the halves then
    /// release with no undercut.
    #[arg(long)]
    pub soluble_insert: bool,
}

/// The core pins of the vent recorded in an earplug report, if it has one.
fn vent_cores(report: &Path) -> anyhow::Result<Vec<MouldCore>> {
    let text =
        std::fs::read_to_string(report).with_context(|| format!("reading {}", report.display()))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("parsing {} as an earplug report", report.display()))?;
    let vent = &json["vent"];
    if vent.is_null() {
        return Ok(Vec::new());
    }
    let bad = || {
        anyhow::anyhow!(
            "{}: vent needs path_mm (3 points) and diameter_mm",
            report.display()
        )
    };
    let points: Vec<Vec3> = vent["path_mm"]
        .as_array()
        .ok_or_else(bad)?
        .iter()
        .map(|p| {
            let c: Vec<f64> = p
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|x| x.as_f64())
                .collect();
            (c.len() == 3).then(|| Vec3::new(c[0], c[1], c[2]) * 1e-3)
        })
        .collect::<Option<_>>()
        .ok_or_else(bad)?;
    let diameter_mm = vent["diameter_mm"].as_f64().ok_or_else(bad)?;
    let path: [Vec3; 3] = points.try_into().map_err(|_| bad())?;
    Ok(MouldCore::for_vent(&VentBore {
        path,
        radius_m: 0.5 * diameter_mm * 1e-3,
    })
    .to_vec())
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
    config.soluble_insert |= args.soluble_insert;
    config.validate()?;
    let plug = f2e_io::read_stl(&args.plug)
        .with_context(|| format!("reading the earplug {}", args.plug.display()))?;
    let report_path = args.plug_report.clone().or_else(|| {
        let sibling = args.plug.with_file_name("earplug_report.json");
        sibling.exists().then_some(sibling)
    });
    let cores = match (&report_path, args.no_cores) {
        (Some(r), false) => vent_cores(r)?,
        _ => Vec::new(),
    };
    let m = build_mould_with_cores(&plug, &cores, &config).context("building the mould")?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    for (name, mesh) in [("mould_a.stl", &m.half_a), ("mould_b.stl", &m.half_b)] {
        let path = args.out.join(name);
        f2e_io::write_stl(&path, mesh).with_context(|| format!("writing {}", path.display()))?;
    }
    let mut objects = vec![("mould_a", &m.half_a_print), ("mould_b", &m.half_b_print)];
    if let Some(insert) = &m.insert {
        let path = args.out.join("mould_insert.stl");
        f2e_io::write_stl(&path, &insert.mesh)
            .with_context(|| format!("writing {}", path.display()))?;
        objects.push(("mould_insert_soluble", &insert.print));
    }
    let tmf = args.out.join("mould.3mf");
    f2e_io::write_3mf(&tmf, &objects).with_context(|| format!("writing {}", tmf.display()))?;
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
        "core_pins_mm": m.cores.iter().map(|c| serde_json::json!({
            "inner": (c.inner * 1e3).as_slice(),
            "outer": (c.outer * 1e3).as_slice(),
            "diameter": 2.0 * c.radius_m * 1e3,
        })).collect::<Vec<_>>(),
        "checks_a": m.checks_a,
        "checks_b": m.checks_b,
        "halves_undercut_area_mm2": m.halves_undercut_area_m2 * 1e6,
        "halves_max_undercut_depth_mm": m.halves_max_undercut_depth_m * 1e3,
        "insert": m.insert.as_ref().map(f2e_pipeline::reconstruct::insert_json),
        "config": config,
    });
    let path = args.out.join("mould_report.json");
    f2e_io::write_atomic(&path, serde_json::to_string_pretty(&report)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    if let Some(i) = &m.insert {
        outln!(
            "soluble insert: {:.1} mm³ in {} piece(s), {} printed with B (left to the silicone: {:.2} mm³ of crumbs, {:.2} mm³ held by no half); the halves' undercut with it {:.2} mm² (deepest {:.2} mm)",
            i.volume_m3 * 1e9,
            i.pieces,
            i.pieces_with_b,
            i.crumbs_m3 * 1e9,
            i.enclosed_m3 * 1e9,
            m.halves_undercut_area_m2 * 1e6,
            m.halves_max_undercut_depth_m * 1e3,
        );
    }
    outln!(
        "mould: undercut {:.2} mm² (deepest {:.2} mm), cavity {:.1} mm³ vs plug {:.1} mm³ ({:.2} %), key gap {:.2} mm, {} vents, {} core pins -> {}",
        m.undercut_area_m2 * 1e6,
        m.max_undercut_depth_m * 1e3,
        m.cavity_volume_m3 * 1e9,
        m.plug_volume_m3 * 1e9,
        m.cavity_volume_error * 100.0,
        m.key_clearance_measured_m * 1e3,
        m.vent_positions.len(),
        m.cores.len(),
        args.out.display()
    );
    Ok(())
}
