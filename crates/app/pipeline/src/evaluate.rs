//! Metrics of a reconstruction against a simulated recording's
//! `groundtruth/`: trajectory (ATE/RPE), ear surface (Chamfer, accuracy,
//! completeness) in the true frame.

use f2e_geom::{PinholeCamera, Se3, TriangleMesh, Vec3};

/// Radius of the ear region the surface metrics look at, metres.
pub const EAR_REGION_RADIUS_M: f64 = 0.025;
/// Distance thresholds for completeness and precision, metres.
pub const SURFACE_THRESHOLDS_M: [f64; 3] = [0.25e-3, 0.5e-3, 1.0e-3];

/// Everything measured against ground truth.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EvalReport {
    /// ATE/RPE of the camera trajectory.
    pub trajectory: Option<f2e_eval::TrajectoryMetrics>,
    /// Ear-model surface metrics in the true frame (25 mm around the ear),
    /// placed there by [`f2e_eval::scene_alignment`].
    pub surface: Option<f2e_surface::SurfaceMetrics>,
    /// Where the earplug was placed against the true canal (same placement).
    pub anatomy: Option<AnatomyMetrics>,
    /// Problems that prevented a metric.
    pub notes: Vec<String>,
    /// True camera positions mapped into the estimate's frame (for plots).
    #[serde(skip)]
    pub aligned_truth_positions: Vec<Vec3>,
}

/// The detected canal against the simulator's landmarks, in the true frame.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct AnatomyMetrics {
    /// Distance from the detected canal entrance to the true one, m.
    pub entrance_error_m: f64,
    /// Part of that distance along the true canal axis (positive: detected
    /// entrance deeper in the canal), m.
    pub entrance_depth_error_m: f64,
    /// Angle between the detected and the true canal axis, degrees.
    pub axis_error_deg: f64,
    /// Angle between the detected and the true outward direction, degrees.
    pub outward_error_deg: f64,
    /// How deep past the true entrance, along the true axis, the plug fills
    /// the true canal (its surface within [`TRUE_CANAL_BOUND_M`] of the true
    /// axis line), m; `None` without the plug's mesh.
    pub plug_depth_in_true_canal_m: Option<f64>,
}

/// Radius around the true canal axis inside which plug vertices count as in
/// the canal (adult canals are 7-9 mm across), m.
pub const TRUE_CANAL_BOUND_M: f64 = 5e-3;

/// Entrance error beyond which the plug is not in the canal: about the canal
/// radius (adult canals are 5-10 mm across, `domain-facts.md` §5), m.
pub const ANATOMY_ENTRANCE_TOLERANCE_M: f64 = 3e-3;
/// Axis error beyond which the plug's canal part leans into the canal wall, degrees.
pub const ANATOMY_AXIS_TOLERANCE_DEG: f64 = 20.0;

impl AnatomyMetrics {
    /// Whether the plug sits in the canal (entrance and axis within the tolerances).
    pub fn found(&self) -> bool {
        self.entrance_error_m <= ANATOMY_ENTRANCE_TOLERANCE_M
            && self.axis_error_deg <= ANATOMY_AXIS_TOLERANCE_DEG
    }
}

/// Compares `anatomy` (in the estimate's frame) with `truth.json`'s canal
/// landmarks, and measures how deep the `plug` (same frame) reaches into
/// the true canal; `None` when the landmarks are missing.
pub fn anatomy_metrics(
    truth: &serde_json::Value,
    gt_from_est: &Se3,
    anatomy: &f2e_earplug::EarAnatomy,
    plug: Option<&TriangleMesh>,
) -> Option<AnatomyMetrics> {
    let entrance = truth.get("canal_entrance_in_world").and_then(vec3_of)?;
    let axis = truth
        .get("canal_axis_in_world")
        .and_then(vec3_of)?
        .try_normalize(1e-12)?;
    let outward = truth
        .get("ear_outward_in_world")
        .and_then(vec3_of)?
        .try_normalize(1e-12)?;
    let angle = |a: &Vec3, b: &Vec3| a.dot(b).clamp(-1.0, 1.0).acos().to_degrees();
    let offset = gt_from_est.transform_point(&anatomy.canal_entrance) - entrance;
    Some(AnatomyMetrics {
        entrance_error_m: offset.norm(),
        entrance_depth_error_m: offset.dot(&axis),
        axis_error_deg: angle(&gt_from_est.transform_vector(&anatomy.canal_axis), &axis),
        outward_error_deg: angle(&gt_from_est.transform_vector(&anatomy.outward), &outward),
        plug_depth_in_true_canal_m: plug.map(|m| {
            m.vertices
                .iter()
                .filter_map(|v| {
                    let rel = gt_from_est.transform_point(v) - entrance;
                    let t = rel.dot(&axis);
                    ((rel - axis * t).norm() <= TRUE_CANAL_BOUND_M).then_some(t)
                })
                .fold(0.0f64, f64::max)
        }),
    })
}

impl EvalReport {
    /// Rows for a table: (metric, value with unit).
    pub fn rows(&self) -> Vec<(String, String)> {
        let mut rows = Vec::new();
        if let Some(t) = &self.trajectory {
            rows.push((
                "trajectory ATE (RMSE)".into(),
                format!("{:.3} mm", t.ate_m.rmse * 1e3),
            ));
            rows.push((
                "trajectory ATE (max)".into(),
                format!("{:.3} mm", t.ate_m.max * 1e3),
            ));
            rows.push((
                "RPE translation (RMSE)".into(),
                format!("{:.3} mm", t.rpe_translation_m.rmse * 1e3),
            ));
            rows.push((
                "RPE rotation (RMSE)".into(),
                format!("{:.3} deg", t.rpe_rotation_deg.rmse),
            ));
        }
        if let Some(s) = &self.surface {
            rows.push(("ear Chamfer".into(), format!("{:.3} mm", s.chamfer_m * 1e3)));
            rows.push((
                "ear accuracy (mean)".into(),
                format!("{:.3} mm", s.accuracy_mean_m * 1e3),
            ));
            rows.push((
                "ear completeness (mean)".into(),
                format!("{:.3} mm", s.completeness_mean_m * 1e3),
            ));
            rows.push((
                "ear 95th percentile".into(),
                format!("{:.3} mm", s.p95_m * 1e3),
            ));
            for t in &s.thresholds {
                rows.push((
                    format!("ear completeness @ {:.2} mm", t.threshold_m * 1e3),
                    format!("{:.1} %", t.completeness * 100.0),
                ));
            }
        }
        if let Some(a) = &self.anatomy {
            rows.push((
                "canal entrance error".into(),
                format!(
                    "{:.2} mm ({:+.2} mm along the canal){}",
                    a.entrance_error_m * 1e3,
                    a.entrance_depth_error_m * 1e3,
                    if a.found() { "" } else { " NOT IN THE CANAL" }
                ),
            ));
            rows.push((
                "canal axis error".into(),
                format!("{:.1} deg", a.axis_error_deg),
            ));
            if let Some(d) = a.plug_depth_in_true_canal_m {
                rows.push((
                    "plug depth in the true canal".into(),
                    format!("{:.2} mm", d * 1e3),
                ));
            }
        }
        for n in &self.notes {
            rows.push(("note".into(), n.clone()));
        }
        rows
    }
}

/// `reference` with the occluders' triangles appended after its own.
fn with_occluders(reference: &TriangleMesh, occluders: Option<&TriangleMesh>) -> TriangleMesh {
    let Some(o) = occluders else {
        return reference.clone();
    };
    let base = reference.vertices.len() as u32;
    let mut vertices = reference.vertices.clone();
    vertices.extend(o.vertices.iter().copied());
    let mut triangles = reference.triangles.clone();
    triangles.extend(o.triangles.iter().map(|t| t.map(|v| v + base)));
    TriangleMesh::new(vertices, triangles)
}

fn vec3_of(v: &serde_json::Value) -> Option<Vec3> {
    let a = v.as_array()?;
    Some(Vec3::new(
        a.first()?.as_f64()?,
        a.get(1)?.as_f64()?,
        a.get(2)?.as_f64()?,
    ))
}

/// Compares the outputs of a reconstruction with the ground truth. With the
/// recording's `camera`, completeness counts only the part of the true
/// surface some true camera pose could see (never-seen canal and the back of
/// the pinna excluded).
pub fn evaluate_outputs(
    gt: &f2e_io::GroundTruth,
    camera: Option<&PinholeCamera>,
    world_from_camera: &[(i64, Se3)],
    ear: &TriangleMesh,
    plug: Option<(&f2e_earplug::EarAnatomy, &TriangleMesh)>,
) -> EvalReport {
    let mut notes = Vec::new();
    let est: Vec<(f64, Se3)> = world_from_camera
        .iter()
        .map(|(t, p)| (*t as f64 * 1e-9, *p))
        .collect();
    let trajectory = f2e_eval::evaluate_trajectory(&est, &gt.world_from_camera);
    if trajectory.is_none() {
        notes.push("trajectory: too few poses matched the ground truth by timestamp".into());
    }
    let mut aligned_truth_positions = Vec::new();
    let mut surface = None;
    let mut anatomy_eval = None;
    if let Some(t) = &trajectory {
        // The ear model and the plug are placed in the true frame by what
        // the cameras see around the ear, not by their positions (the ATE's
        // alignment): a common tilt of the estimated cameras would misplace
        // a perfectly shaped ear by the tilt times the viewing distance.
        let ear_center = gt.truth.get("ear_center_in_world").and_then(vec3_of);
        let gt_from_est_scene = ear_center
            .and_then(|c| {
                f2e_eval::scene_alignment(&est, &gt.world_from_camera, &c, EAR_REGION_RADIUS_M)
            })
            .unwrap_or(t.gt_from_est);
        if let Some((a, mesh)) = plug {
            anatomy_eval = anatomy_metrics(&gt.truth, &gt_from_est_scene, a, Some(mesh));
            if anatomy_eval.is_none() {
                notes.push("anatomy: truth.json has no canal landmarks".into());
            }
        }
        let est_from_gt = t.gt_from_est.inverse();
        aligned_truth_positions = gt
            .world_from_camera
            .iter()
            .map(|(_, p)| est_from_gt * p.translation)
            .collect();
        match (&gt.surface, ear_center) {
            (Some(reference), Some(center)) => {
                let ear_in_truth = ear.transformed(&gt_from_est_scene);
                let mask = camera.map(|cam| {
                    let views: Vec<(PinholeCamera, Se3)> = gt
                        .world_from_camera
                        .iter()
                        .map(|(_, p)| (*cam, *p))
                        .collect();
                    // The card (if any) hides skin from the cameras: it takes
                    // part in the visibility test but is not to be reconstructed.
                    let scene = with_occluders(reference, gt.occluders.as_ref());
                    let mut seen = f2e_surface::metrics::visible_triangles(
                        &scene,
                        &views,
                        Some((center, EAR_REGION_RADIUS_M)),
                        &Default::default(),
                    );
                    seen.truncate(reference.triangles.len());
                    seen
                });
                let config = f2e_surface::metrics::SurfaceMetricsConfig {
                    thresholds_m: SURFACE_THRESHOLDS_M.to_vec(),
                    ..Default::default()
                };
                surface = Some(f2e_surface::metrics::surface_metrics_with(
                    &ear_in_truth,
                    reference,
                    mask.as_deref(),
                    &center,
                    EAR_REGION_RADIUS_M,
                    &config,
                ));
            }
            _ => notes.push(
                "surface: groundtruth/surface.ply or truth.json ear_center_in_world missing".into(),
            ),
        }
    }
    EvalReport {
        trajectory,
        surface,
        anatomy: anatomy_eval,
        notes,
        aligned_truth_positions,
    }
}
