//! Simulated ears and an independent measure of a plug against the true skin,
//! shared by `tests/earplug_sim.rs` and `examples/earplug_dataset.rs`.
//!
//! The simulator's surface is a soup of trimmed pieces (head skin, helix and
//! canal tubes) with seams, where a mesh-based inside/outside test is
//! unreliable. The side here comes from the closed-form ear instead (below
//! the skin height field and outside the canal lumen, or inside the helix
//! tube, mirroring how `f2e_sim::head_mesh` trims the pieces); the distance
//! is the exact unsigned distance to the true mesh.
#![allow(dead_code, clippy::unwrap_used)]

use f2e_earplug::{EarHint, EarplugResult, TriangleBvh};
use f2e_geom::{TriangleMesh, Vec3};
use f2e_io::Side;
use f2e_sim::config::SimConfig;
use f2e_sim::ear_shape::EarGeometry;
use f2e_sim::scene::Scene;
use rayon::prelude::*;

/// Crop radius around the ear centre (test-side; the product gets the ear model).
pub const CROP_M: f64 = 0.045;

/// One simulated ear: the true surface (cropped), the closed-form geometry, landmarks.
pub struct SimEar {
    /// Label like `S02 L`.
    pub label: String,
    /// The true surface around the ear, world frame, metres.
    pub mesh: TriangleMesh,
    /// The scene it came from.
    pub scene: Scene,
    /// The closed-form ear.
    pub geom: EarGeometry,
    /// A deliberately rough hint: 4 mm off, outward tilted by ~8 degrees.
    pub hint: EarHint,
    canal: Vec<(Vec3, f64)>,
    helix: Vec<(Vec3, f64)>,
}

/// The ear of `subject` (1-based, labelled `SNN` as `fit2ear simulate-dataset`
/// names its subjects, so these are the dataset's ears) on `side`; card and
/// capture do not change it.
pub fn sim_ear(subject: usize, side: Side, card: bool) -> SimEar {
    let cfg = SimConfig {
        subject: format!("S{subject:02}"),
        side,
        feature_card: card,
        ..SimConfig::default()
    };
    let scene = f2e_sim::subject::build_scene(&cfg);
    let geom = EarGeometry::new(&f2e_sim::subject::ear_shape(&cfg));
    let lm = scene.landmarks;
    let keep = |p: &Vec3| (p - lm.ear_center).norm() < CROP_M;
    let mut mesh = scene.mesh.clone();
    mesh.normals = None;
    mesh.triangles
        .retain(|t| t.iter().all(|&i| keep(&mesh.vertices[i as usize])));
    let hint = EarHint {
        ear_center: lm.ear_center + lm.ear_forward * 0.004,
        outward: (lm.ear_outward + lm.ear_up * 0.14).normalize(),
    };
    let canal = geom
        .canal_centerline(600)
        .iter()
        .map(|(c, r, _)| (*c, *r))
        .collect();
    let helix = geom.helix_centerline(800);
    SimEar {
        label: format!(
            "S{subject:02} {}",
            if side == Side::Left { "L" } else { "R" }
        ),
        mesh,
        scene,
        geom,
        hint,
        canal,
        helix,
    }
}

/// Distance to a polyline with radii, minus the radius (negative inside the tube).
fn clearance(q: &Vec3, line: &[(Vec3, f64)]) -> f64 {
    let mut best = f64::INFINITY;
    for w in line.windows(2) {
        let ((a, ra), (b, rb)) = (w[0], w[1]);
        let ab = b - a;
        let s = ((q - a).dot(&ab) / ab.norm_squared().max(1e-30)).clamp(0.0, 1.0);
        best = best.min((a + ab * s - q).norm() - (ra + (rb - ra) * s));
    }
    best
}

impl SimEar {
    /// Whether the world point `p` is inside the tissue (closed form).
    pub fn in_tissue(&self, p: &Vec3) -> bool {
        let q = self.scene.world_to_ear(p);
        let below = q.z < self.geom.skin_z(q.x, q.y);
        // The lumen mirrors the simulator's two cuts: the skin goes inside
        // the canal's clearance (the tube and the ball at its open start)
        // up to 1.5 mm above the entrance, and the tube stays wherever it
        // runs below the skin. Where the concha wall rises steeply over the
        // tube, the skin above that height stays as a lid of no thickness
        // with the tube's air under it (on S08 and S09): lumen too.
        let (c0, c1) = (self.canal[0].0, self.canal[1].0);
        let in_tube = (q - c0).dot(&(c1 - c0)) > 0.0;
        let lumen = clearance(&q, &self.canal) < 0.0
            && (q.z < self.geom.canal_entrance.z + 0.0015 || in_tube);
        (below && !lumen) || (q.z > 0.0 && clearance(&q, &self.helix) < 0.0)
    }
}

/// A plug measured against the true skin.
#[derive(Clone, Copy, Debug, Default)]
pub struct TruthFit {
    /// The same with the closed-form side only, m.
    pub contact_closed_form_max_m: f64,
    /// Largest |true signed distance + allowance| over skin-contact vertices
    /// (either reading of the true side, see [`measure_fit`]), m.
    pub contact_max_m: f64,
    /// 99th percentile of the same, m.
    pub contact_p99_m: f64,
    /// Skin-contact vertices measured.
    pub contact_count: usize,
    /// Where the worst skin-contact vertex is.
    pub contact_at: Vec3,
    /// Deepest penetration of the true skin beyond the allowance, any vertex, m (negative: none).
    pub penetration_m: f64,
    /// Where the deepest penetration is.
    pub penetration_at: Vec3,
}

/// Measures `plug` (built with `fit_m`) against the true surface `truth` with
/// the side test `in_tissue`: true signed distance = ± unsigned distance to
/// `truth`, negative in the tissue.
pub fn measure_fit(
    plug: &EarplugResult,
    fit_m: f64,
    truth: &TriangleBvh,
    in_tissue: &(impl Fn(&Vec3) -> bool + Sync),
) -> TruthFit {
    let sd: Vec<f64> = plug
        .mesh
        .vertices
        .par_iter()
        .map(|v| {
            let d = truth
                .closest_point(v, f64::INFINITY)
                .map_or(f64::INFINITY, |h| h.distance_sq.sqrt());
            if in_tissue(v) { -d } else { d }
        })
        .collect();
    // The contact fit accepts either reading of the true side: the closed
    // form, or the true mesh's own pseudonormal. They differ where the
    // simulator's canal tube is pinched by a twist between rings (its frame
    // helper switches axis, `f2e_sim::head_mesh::tube`): the mesh is the
    // ground truth there, up to ~0.4 mm inside the closed-form canal.
    let contact_errors: Vec<f64> = plug
        .mesh
        .vertices
        .par_iter()
        .zip(&sd)
        .map(|(v, d)| {
            let closed_form = (d + fit_m).abs();
            let mesh = truth
                .signed_distance(v, f64::INFINITY)
                .map_or(f64::INFINITY, |m| (m + fit_m).abs());
            closed_form.min(mesh)
        })
        .collect();
    let closed_form_max = sd
        .iter()
        .zip(&plug.skin_contact)
        .filter(|(_, c)| **c)
        .map(|(d, _)| (d + fit_m).abs())
        .fold(0.0f64, f64::max);
    let mut contact: Vec<f64> = contact_errors
        .iter()
        .zip(&plug.skin_contact)
        .filter(|(_, c)| **c)
        .map(|(e, _)| *e)
        .collect();
    let contact_at = contact_errors
        .iter()
        .zip(&plug.skin_contact)
        .zip(&plug.mesh.vertices)
        .filter(|((_, c), _)| **c)
        .map(|((e, _), v)| (*e, *v))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map_or(Vec3::zeros(), |x| x.1);
    contact.sort_by(f64::total_cmp);
    let (worst, at) = sd
        .iter()
        .zip(&plug.mesh.vertices)
        .map(|(d, v)| (-d - fit_m, *v))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap_or((f64::NEG_INFINITY, Vec3::zeros()));
    TruthFit {
        contact_max_m: contact.last().copied().unwrap_or(0.0),
        contact_p99_m: contact
            .get(contact.len() * 99 / 100)
            .copied()
            .unwrap_or(0.0),
        contact_closed_form_max_m: closed_form_max,
        contact_count: contact.len(),
        contact_at,
        penetration_m: worst,
        penetration_at: at,
    }
}

/// The rigid transform best mapping the estimated camera positions onto the
/// true ones at matching timestamps (Kabsch / Umeyama without scale).
pub fn gt_from_est(est: &std::path::Path, gt: &std::path::Path) -> f2e_geom::Se3 {
    let est = f2e_io::read_tum(est).unwrap();
    let gt = f2e_io::read_tum(gt).unwrap();
    let pairs: Vec<(Vec3, Vec3)> = est
        .iter()
        .filter_map(|(t, e)| {
            gt.iter()
                .find(|(s, _)| (s - t).abs() < 1e-4)
                .map(|(_, g)| (e.translation, g.translation))
        })
        .collect();
    assert!(pairs.len() >= 3, "too few matching timestamps");
    let n = pairs.len() as f64;
    let ce = pairs.iter().map(|p| p.0).sum::<Vec3>() / n;
    let cg = pairs.iter().map(|p| p.1).sum::<Vec3>() / n;
    let mut h = nalgebra::Matrix3::zeros();
    for (e, g) in &pairs {
        h += (g - cg) * (e - ce).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let d = (u * vt).determinant().signum();
    let r = u * nalgebra::Matrix3::from_diagonal(&Vec3::new(1.0, 1.0, d)) * vt;
    let rotation = f2e_geom::So3::from_matrix(&r).unwrap();
    f2e_geom::Se3 {
        rotation,
        translation: cg - r * ce,
    }
}

/// `--subjects 1,5,9`: 1-based subject numbers.
pub fn parse_subjects(arg: &str) -> Vec<usize> {
    arg.split(',').map(|s| s.trim().parse().unwrap()).collect()
}

/// `--sides L,R` (or `LR`): the ears, in order.
pub fn parse_sides(arg: &str) -> Vec<Side> {
    arg.chars()
        .filter_map(|c| match c {
            'L' | 'l' => Some(Side::Left),
            'R' | 'r' => Some(Side::Right),
            _ => None,
        })
        .collect()
}
