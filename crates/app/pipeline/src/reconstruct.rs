//! The main job: a recording folder in, trajectory, ear model, earplug and a
//! report out. It composes library calls and holds no algorithm.

use crate::config::Config;
use crate::error::PipelineError;
use crate::evaluate::{EvalReport, evaluate_outputs};
use crate::output_dir::StagingDir;
use crate::progress::{Progress, StageTimer};
use crate::report::{self, ReportData, ViewerMesh};
use f2e_geom::{Se3, TriangleMesh, Vec3};
use std::path::{Path, PathBuf};

/// Radius around the point the cameras look at that holds the ear, metres.
pub const EAR_CROP_RADIUS_M: f64 = 0.035;

/// Below this volume a plug gets a warning (1000 mm³; real ones are 1.5–5 cm³).
const MIN_PLAUSIBLE_PLUG_VOLUME_M3: f64 = 1e-6;

/// The TSDF fuses a ball this much larger than the ear region, m, so that the
/// ear model's crop never meets the edge of the fused surface.
pub const TSDF_REGION_MARGIN_M: f64 = 0.01;

/// What a reconstruction produced; written as `summary.json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ReconstructSummary {
    /// The recording folder.
    pub recording: String,
    /// Frames read.
    pub frames: usize,
    /// Per-stage wall times (stage, seconds).
    pub stage_seconds: Vec<(String, f64)>,
    /// Total wall time, seconds.
    pub total_seconds: f64,
    /// The trajectory stage's report (edges, solver, calibration).
    pub trajectory: serde_json::Value,
    /// Fused surface size.
    pub surface_vertices: usize,
    /// Fused surface size.
    pub surface_triangles: usize,
    /// The ear model's statistics and checks.
    pub ear: serde_json::Value,
    /// The earplug's measurements and checks (null without a plug).
    pub earplug: serde_json::Value,
    /// Why no earplug was written, when it could not be built. Everything
    /// before it (trajectory, ear model, report) is written all the same, so
    /// a failed plug loses none of the scan; callers treat the run as failed.
    pub earplug_error: Option<String>,
    /// The mould's report, when built.
    pub mould: Option<serde_json::Value>,
    /// Metrics against `groundtruth/`, when present.
    pub eval: Option<EvalReport>,
    /// Non-fatal problems.
    pub warnings: Vec<String>,
    /// Files written, relative to the output folder.
    pub outputs: Vec<String>,
}

/// Runs every stage on `recording_dir` and writes the outputs into `out_dir`
/// atomically (a half-written `out_dir` never exists). When no earplug can
/// be built the other outputs are still written and
/// [`ReconstructSummary::earplug_error`] says why.
pub fn reconstruct(
    recording_dir: &Path,
    out_dir: &Path,
    config: &Config,
    progress: &dyn Progress,
) -> Result<ReconstructSummary, PipelineError> {
    let start = std::time::Instant::now();
    let mut timer = StageTimer::new(progress);
    let options = f2e_io::ReadOptions {
        load_images: true,
        max_depth_m: config.read.max_depth_m,
        rectify: config.read.rectify,
    };
    let mut rec = timer.run("read", 0, |_| {
        f2e_io::read_recording(recording_dir, &options)
    })?;
    if rec.frames.len() < 2 {
        return Err(PipelineError::stage(
            "read",
            format!(
                "{} has {} usable frames; at least 2 are needed",
                recording_dir.display(),
                rec.frames.len()
            ),
        ));
    }
    let mut warnings = rec.warnings.clone();

    let traj = timer
        .run("trajectory", rec.frames.len() as u64, |_| {
            crate::trajectory::estimate_trajectory(&rec, &config.trajectory)
        })
        .map_err(|e| PipelineError::stage("trajectory", e))?;
    warnings.extend(traj.warnings.iter().cloned());
    let poses: Vec<Se3> = traj.world_from_camera.iter().map(|(_, p)| *p).collect();

    let region = f2e_surface::estimate_ear_region(&poses, EAR_CROP_RADIUS_M)
        .map_err(|e| PipelineError::stage("ear model", e))?;
    let fused = timer.run("tsdf", rec.frames.len() as u64, |p| {
        fuse(&rec, &poses, &region, config, p)
    })?;
    // Depth maps and colour images are done with: give their memory back
    // before the earplug stage (about 2 MB a frame at 640x480).
    for frame in &mut rec.frames {
        frame.depth.depth_m = Vec::new();
        frame.image = None;
    }
    let ear = timer
        .run("ear model", 0, |_| {
            f2e_surface::ear_model(&fused, &region, &config.ear)
        })
        .map_err(|e| PipelineError::stage("ear model", e))?;
    let hint = f2e_earplug::EarHint {
        ear_center: region.center_in_world,
        outward: region.outward_in_world,
    };
    let plug = timer.run("earplug", 0, |_| -> Result<_, PipelineError> {
        // The plug's inside/outside test reads the skin's sides far from it,
        // which an open ear surface can get wrong: the solid then loses its
        // concha and comes out a few mm³ while passing every mesh check
        // (2 mm³ on one simulated card scan with the card cut out, 3126 mm³
        // with it left in; 598 mm³ on another with it left in, 2873 mm³ with
        // it cut out). So the plug is built from the ear model first, with
        // the anatomy from the ear's own shape (the cameras' mean direction
        // is only a rough outward, about 8° off on the demo); then with the
        // cameras' hint; then, if the card was cut out, from the ear model
        // with the card left in (it lies behind the concha, outside the
        // plug). The first plausible plug is kept, else the largest.
        let with_card = || -> Result<Option<TriangleMesh>, PipelineError> {
            if ear.report.card.is_none() {
                return Ok(None);
            }
            let keep_card = f2e_surface::EarModelConfig {
                remove_card: false,
                ..config.ear.clone()
            };
            let m = f2e_surface::ear_model(&fused, &region, &keep_card)
                .map_err(|e| PipelineError::stage("ear model", e))?;
            Ok(Some(m.mesh))
        };
        let attempt = |ear_mesh: &TriangleMesh, hint: Option<&f2e_earplug::EarHint>| {
            let skin = f2e_earplug::plug_surface(ear_mesh, &config.earplug);
            let anatomy = f2e_earplug::detect_anatomy(&skin, hint)
                .map_err(|e| PipelineError::stage("earplug", e))?;
            f2e_earplug::build_earplug(&skin, &anatomy, &config.earplug)
                .map_err(|e| PipelineError::stage("earplug", e))
        };
        let plausible = |p: &f2e_earplug::EarplugResult| {
            p.volume_m3 >= MIN_PLAUSIBLE_PLUG_VOLUME_M3
                && p.canal_length_m >= 0.5 * config.earplug.canal_length_m
        };
        let mut best: Option<f2e_earplug::EarplugResult> = None;
        let mut last_err = None;
        let mut consider = |r: Result<f2e_earplug::EarplugResult, PipelineError>| match r {
            Ok(p) => {
                let done = plausible(&p);
                if best
                    .as_ref()
                    .is_none_or(|b| done || p.volume_m3 > b.volume_m3)
                {
                    best = Some(p);
                }
                done
            }
            Err(e) => {
                last_err = Some(e);
                false
            }
        };
        let done = consider(attempt(&ear.mesh, None)) || consider(attempt(&ear.mesh, Some(&hint)));
        if !done && let Some(m) = with_card()? {
            let _ = consider(attempt(&m, None)) || consider(attempt(&m, Some(&hint)));
        }
        match (best, last_err) {
            (Some(p), _) => Ok(p),
            (None, Some(e)) => Err(e),
            (None, None) => Err(PipelineError::stage("earplug", "no earplug could be built")),
        }
    });
    // A plug that cannot be built must not cost the trajectory and the ear
    // model: they are written below, with the error in the summary.
    let (plug, earplug_error) = match plug {
        Ok(p) => (Some(p), None),
        Err(e) => (None, Some(e.to_string())),
    };

    // A plug that barely enters the canal passes every solid check but will
    // not seal or stay in: say so rather than hand it over silently.
    // Ear plugs (concha and canal) are 1.5–5 cm³; far less means the solid
    // lost its concha part even though it passes every mesh check.
    if let Some(plug) = &plug
        && plug.volume_m3 < MIN_PLAUSIBLE_PLUG_VOLUME_M3
    {
        warnings.push(format!(
            "the earplug is only {:.0} mm³ (ear plugs are 1500-5000 mm³): the concha part is missing; do not print it",
            plug.volume_m3 * 1e9
        ));
    }
    if let Some(plug) = &plug
        && plug.canal_length_m < 0.5 * config.earplug.canal_length_m
    {
        warnings.push(format!(
            "the earplug enters the canal only {:.1} mm of the {:.1} mm asked for ({:.0} mm³): the canal entrance \
             was probably not found on the ear model; check the plug before printing",
            plug.canal_length_m * 1e3,
            config.earplug.canal_length_m * 1e3,
            plug.volume_m3 * 1e9
        ));
    }
    if let Some(plug) = &plug
        && plug.anatomy.concha_too_deep()
    {
        warnings.push(format!(
            "the concha rim stands {:.1} mm above the detected canal entrance (a concha is at most {:.0} mm deep): \
             the entrance was probably found deep in the canal and the plug reaches too far in; check it before printing",
            plug.anatomy.concha_depth_m * 1e3,
            f2e_earplug::anatomy::MAX_CONCHA_DEPTH_M * 1e3
        ));
    }
    let mould = if let Some(plug) = plug.as_ref().filter(|_| config.output.mould) {
        Some(
            timer
                .run("mould", 0, |_| {
                    // The vent bore is formed by core pins, not moulded as cavity
                    // (a bent bore is an undercut for either half).
                    let cores: Vec<f2e_earplug::MouldCore> = plug
                        .vent
                        .as_ref()
                        .map(|v| f2e_earplug::MouldCore::for_vent(v).to_vec())
                        .unwrap_or_default();
                    f2e_earplug::build_mould_with_cores(&plug.mesh, &cores, &config.mould)
                })
                .map_err(|e| PipelineError::stage("mould", e))?,
        )
    } else {
        None
    };

    // Write everything into a staging folder, then move it into place.
    let staging = StagingDir::new(out_dir)?;
    let dir = staging.path().to_path_buf();
    let mut outputs = Vec::new();
    timer.run("write", 0, |_| -> Result<(), PipelineError> {
        let stamped: Vec<(f64, Se3)> = traj
            .world_from_camera
            .iter()
            .map(|(t, p)| (*t as f64 * 1e-9, *p))
            .collect();
        f2e_io::write_tum(&dir.join("trajectory.tum"), &stamped)?;
        write_json(&dir.join("calibration.json"), &traj.calibration)?;
        f2e_io::write_ply_mesh(&dir.join("ear.ply"), &ear.mesh, true)?;
        f2e_io::write_stl(&dir.join("ear.stl"), &ear.mesh)?;
        outputs
            .extend(["trajectory.tum", "calibration.json", "ear.ply", "ear.stl"].map(String::from));
        if let Some(plug) = &plug {
            f2e_io::write_stl(&dir.join("earplug.stl"), &plug.mesh)?;
            f2e_io::write_3mf(&dir.join("earplug.3mf"), &[("earplug", &plug.mesh)])?;
            outputs.extend(["earplug.stl", "earplug.3mf"].map(String::from));
        }
        if let Some(m) = &mould {
            f2e_io::write_stl(&dir.join("mould_a.stl"), &m.half_a)?;
            f2e_io::write_stl(&dir.join("mould_b.stl"), &m.half_b)?;
            let mut objects = vec![("mould_a", &m.half_a_print), ("mould_b", &m.half_b_print)];
            if let Some(insert) = &m.insert {
                f2e_io::write_stl(&dir.join("mould_insert.stl"), &insert.mesh)?;
                objects.push(("mould_insert_soluble", &insert.print));
                outputs.push("mould_insert.stl".into());
            }
            f2e_io::write_3mf(&dir.join("mould.3mf"), &objects)?;
            outputs.extend(["mould_a.stl", "mould_b.stl", "mould.3mf"].map(String::from));
        }
        f2e_io::write_atomic(
            &dir.join("config.toml"),
            config.to_toml_string()?.as_bytes(),
        )?;
        outputs.push("config.toml".into());
        Ok(())
    })?;

    let groundtruth = if config.output.evaluate {
        f2e_io::read_groundtruth(recording_dir)?
    } else {
        None
    };
    let eval = groundtruth.map(|gt| {
        timer.run("eval", 0, |_| {
            evaluate_outputs(
                &gt,
                Some(&rec.frames[0].camera),
                &traj.world_from_camera,
                &ear.mesh,
                plug.as_ref().map(|p| (&p.anatomy, &p.mesh)),
            )
        })
    });

    let summary = ReconstructSummary {
        recording: recording_dir.display().to_string(),
        frames: rec.frames.len(),
        stage_seconds: timer.seconds.clone(),
        total_seconds: start.elapsed().as_secs_f64(),
        trajectory: serde_json::to_value(&traj.report).unwrap_or(serde_json::Value::Null),
        surface_vertices: fused.vertices.len(),
        surface_triangles: fused.triangles.len(),
        ear: serde_json::to_value(&ear.report).unwrap_or(serde_json::Value::Null),
        earplug: plug.as_ref().map_or(serde_json::Value::Null, earplug_json),
        earplug_error,
        mould: mould.as_ref().map(mould_json),
        eval,
        warnings,
        outputs: {
            let mut o = outputs;
            o.extend(["summary.json", "report.html"].map(String::from));
            o
        },
    };
    write_json(&dir.join("summary.json"), &summary)?;
    let residuals: Vec<(String, f64)> = traj
        .report
        .residuals
        .iter()
        .map(|(kind, _, rms)| (kind.clone(), *rms))
        .collect();
    let html = report_page(
        &summary,
        &traj.calibration,
        &traj.world_from_camera,
        &ear.mesh,
        plug.as_ref().map(|p| &p.mesh),
        recording_dir,
        &residuals,
    );
    f2e_io::write_atomic(&dir.join("report.html"), html.as_bytes())?;
    staging.commit()?;
    Ok(summary)
}

fn fuse(
    rec: &f2e_io::Recording,
    poses: &[Se3],
    region: &f2e_surface::EarRegion,
    config: &Config,
    progress: &dyn Progress,
) -> Result<TriangleMesh, PipelineError> {
    let mut volume =
        f2e_surface::TsdfVolume::new(&config.tsdf).map_err(|e| PipelineError::stage("tsdf", e))?;
    // Only the ear region is fused: the ear model keeps nothing else, and the
    // face and head would cost most of the time and memory.
    volume
        .restrict_to_ball(
            region.center_in_world,
            region.radius_m + TSDF_REGION_MARGIN_M,
        )
        .map_err(|e| PipelineError::stage("tsdf", e))?;
    for (frame, pose) in rec.frames.iter().zip(poses) {
        let rgb = frame.rgb_view();
        volume
            .integrate(
                &frame.depth.depth_m,
                frame.depth.width,
                frame.depth.height,
                &frame.camera,
                pose,
                rgb,
            )
            .map_err(|e| PipelineError::stage("tsdf", format!("frame {}: {e}", frame.index)))?;
        progress.advance(1);
    }
    let mesh = volume.extract_mesh();
    if mesh.triangles.is_empty() {
        return Err(PipelineError::stage(
            "tsdf",
            "the fused volume holds no surface (no valid depth near the poses?)",
        ));
    }
    Ok(mesh)
}

fn mould_json(m: &f2e_earplug::MouldResult) -> serde_json::Value {
    serde_json::json!({
        "draw_direction": [m.draw_direction.x, m.draw_direction.y, m.draw_direction.z],
        "undercut_area_mm2": m.undercut_area_m2 * 1e6,
        "max_undercut_depth_mm": m.max_undercut_depth_m * 1e3,
        "cavity_volume_mm3": m.cavity_volume_m3 * 1e9,
        "plug_volume_mm3": m.plug_volume_m3 * 1e9,
        "cavity_volume_error": m.cavity_volume_error,
        "key_clearance_mm": m.key_clearance_measured_m * 1e3,
        "checks_a": serde_json::to_value(&m.checks_a).unwrap_or(serde_json::Value::Null),
        "checks_b": serde_json::to_value(&m.checks_b).unwrap_or(serde_json::Value::Null),
        "halves_undercut_area_mm2": m.halves_undercut_area_m2 * 1e6,
        "halves_max_undercut_depth_mm": m.halves_max_undercut_depth_m * 1e3,
        "insert": m.insert.as_ref().map(insert_json),
    })
}

/// The soluble insert's figures, as `summary.json` and `mould_report.json`
/// give them.
pub fn insert_json(i: &f2e_earplug::SolubleInsert) -> serde_json::Value {
    serde_json::json!({
        "volume_mm3": i.volume_m3 * 1e9,
        "pieces": i.pieces,
        "pieces_printed_with_b": i.pieces_with_b,
        "crumbs_left_to_the_silicone_mm3": i.crumbs_m3 * 1e9,
        "enclosed_left_to_the_silicone_mm3": i.enclosed_m3 * 1e9,
        "checks": serde_json::to_value(&i.checks).unwrap_or(serde_json::Value::Null),
    })
}

fn earplug_json(plug: &f2e_earplug::EarplugResult) -> serde_json::Value {
    serde_json::json!({
        "volume_mm3": plug.volume_m3 * 1e9,
        "bounding_size_mm": [plug.bounding_size_m.x * 1e3, plug.bounding_size_m.y * 1e3, plug.bounding_size_m.z * 1e3],
        "canal_length_mm": plug.canal_length_m * 1e3,
        "min_wall_thickness_mm": plug.min_wall_thickness_m * 1e3,
        "checks": serde_json::to_value(&plug.checks).unwrap_or(serde_json::Value::Null),
        "triangles": plug.mesh.triangles.len(),
        "anatomy": serde_json::to_value(plug.anatomy).unwrap_or(serde_json::Value::Null),
    })
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), PipelineError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| PipelineError::stage("write", e))?;
    f2e_io::write_atomic(path, text.as_bytes())?;
    Ok(())
}

fn report_page(
    summary: &ReconstructSummary,
    calibration: &f2e_fusion::Calibration,
    trajectory: &[(i64, Se3)],
    ear: &TriangleMesh,
    plug: Option<&TriangleMesh>,
    recording_dir: &Path,
    residuals: &[(String, f64)],
) -> String {
    let name = recording_dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut facts = vec![
        ("recording".to_string(), summary.recording.clone()),
        ("frames".to_string(), summary.frames.to_string()),
        (
            "total time".to_string(),
            format!("{:.2} s", summary.total_seconds),
        ),
        (
            "fused surface".to_string(),
            format!("{} triangles", summary.surface_triangles),
        ),
    ];
    for (k, v) in [
        ("earplug volume", "volume_mm3"),
        ("earplug canal length", "canal_length_mm"),
        ("earplug min wall", "min_wall_thickness_mm"),
    ] {
        if let Some(x) = summary.earplug.get(v).and_then(|x| x.as_f64()) {
            facts.push((
                k.to_string(),
                format!("{x:.2} {}", if v == "volume_mm3" { "mm³" } else { "mm" }),
            ));
        }
    }
    if let Some(e) = &summary.earplug_error {
        facts.push(("earplug".to_string(), format!("not built: {e}")));
    }
    let mut metrics = Vec::new();
    let mut truth_positions = None;
    if let Some(e) = &summary.eval {
        metrics = e.rows();
        truth_positions = Some(e.aligned_truth_positions.clone());
    }
    let data = ReportData {
        title: format!("fit2ear reconstruction: {name}"),
        facts,
        metrics,
        calibration: crate::trajectory::calibration_rows(calibration),
        stage_seconds: summary.stage_seconds.clone(),
        trajectory: trajectory
            .iter()
            .map(|(_, p)| p.translation)
            .collect::<Vec<Vec3>>(),
        trajectory_truth: truth_positions,
        residuals: residuals.to_vec(),
        residual_samples: Vec::new(),
        meshes: std::iter::once(ViewerMesh {
            name: "ear model",
            color: [0.85, 0.66, 0.56],
            alpha: 1.0,
            mesh: ear,
        })
        .chain(plug.map(|mesh| ViewerMesh {
            name: "earplug",
            color: [0.2, 0.7, 0.35],
            alpha: 0.85,
            mesh,
        }))
        .collect(),
        warnings: summary.warnings.clone(),
        summary_json: serde_json::to_string_pretty(summary).unwrap_or_default(),
    };
    report::render_html(&data)
}

/// Where `reconstruct` writes for a recording inside `out_root` (batch mode).
pub fn result_dir_for(out_root: &Path, recording_dir: &Path) -> PathBuf {
    out_root.join(recording_dir.file_name().unwrap_or_default())
}
