//! The earplug solid, built in a signed-distance grid so it is watertight by
//! construction.
//!
//! The plug is the air next to the skin (the ear model's positive side),
//! grown into the skin by the fit allowance, cut by the faceplate plane and
//! limited to the concha bowl (a cylinder around the concha centre) and the
//! canal (a tapered cylinder along the canal axis, as deep as configured and as
//! the scan saw). A pull tab is added and a vent/sound bore subtracted:
//!
//! `plug = max(-(d_skin + fit), min(max(face, min(concha, canal)), tab))`,
//! past the canal entrance also no wider than the measured canal where no
//! skin is near (an unseen patch of canal wall, `PlugLayout::unseen_canal`),
//! its largest 6-connected component (sealed voids filled), then
//! `max(plug, -vent)`, marching cubes, a morphological opening (fins and
//! feather edges thinner than a ball go), and the mesh checks.
//!
//! The skin distance is exact within a band and its sign is checked: small
//! pockets of wrong sign (the closest feature's normal on a soup of surface
//! pieces) are outvoted by [`crate::sign_repair`], and points behind a hole
//! of the ear model count as tissue, so the plug never fills what may be skin.

use f2e_geom::mesh_checks::{MeshReport, check_mesh};
use f2e_geom::{TriangleMesh, Vec3};
use rayon::prelude::*;

use crate::anatomy::{EarAnatomy, orthonormal_pair};
use crate::bvh::{ClosestHit, TriangleBvh};
use crate::error::EarplugError;
use crate::mould_core::near_samples;
use crate::opening::opened_field;
use crate::orientation::orient_consistently;
use crate::primitives::{capped_cylinder, capsule, half_space, segment_distance};
use crate::sdf_grid::SdfGrid;
use crate::sign_repair::repair_signs;
use crate::timing::timed;
use crate::wall_thickness::{WallThickness, wall_thickness_split};

/// The skin triangles kept are those near the plug's bounds grown by this
/// many voxels (more than the grid's padding plus its rounding).
const GRID_PAD_VOXELS: f64 = 4.0;

/// Samples whose skin-free terms are this many voxels outside skip the skin query.
const SHORTCUT_VOXELS: f64 = 3.0;

/// The skin distance is exact within this many voxels (plus the allowance)
/// and clamped beyond, where only its sign matters.
const SKIN_BAND_VOXELS: f64 = 4.0;

/// Skin samples farther than this many voxels from the skin take part in the
/// sign repair (holes narrower than twice that do not join the two sides).
const SIGN_FAR_VOXELS: f64 = 1.0;

/// Points this many voxels from an open boundary of the skin, and closest to
/// it, count as tissue (nearer ones, e.g. at the seams of a surface soup, keep
/// the boundary vote and the sign repair).
const BEHIND_HOLE_VOXELS: f64 = 3.0;

/// The opened field yields to the raw one within this many voxels.
const OPENING_SLACK_VOXELS: f64 = 0.3;

/// Vertices closer than this to the faceplate plane belong to its rim band.
const FACEPLATE_RIM_BAND_M: f64 = 1e-3;

/// Earplug settings. All lengths in metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EarplugConfig {
    /// Offset of the skin-contact surface into the skin (positive: tighter seal; negative: loose fit).
    pub fit_allowance_m: f64,
    /// How far the plug enters the canal past the entrance (capped by what the scan saw).
    pub canal_length_m: f64,
    /// Length of the tapered tip at the deep end of the canal part.
    pub tip_taper_m: f64,
    /// Tip radius as a fraction of the canal radius (the taper ends there).
    pub tip_radius_ratio: f64,
    /// The canal part stops this far short of the deepest scanned canal point.
    pub canal_seen_margin_m: f64,
    /// The canal bounding cylinder is this much wider than the measured canal (the skin bounds the plug).
    pub canal_margin_m: f64,
    /// Faceplate shift along the outward direction from the detected concha rim level.
    pub faceplate_offset_m: f64,
    /// Diameter of a vent / sound bore from the tip to the faceplate; `None` for a solid plug.
    pub vent_diameter_m: Option<f64>,
    /// Add a pull tab on the faceplate.
    pub pull_tab: bool,
    /// Pull-tab length out of the faceplate.
    pub tab_length_m: f64,
    /// Pull-tab radius.
    pub tab_radius_m: f64,
    /// Signed-distance grid spacing (surface accuracy is a fraction of it).
    pub voxel_size_m: f64,
    /// Radius of the morphological opening applied last: fins, feather edges
    /// and necks thinner than twice this go (fragile in silicone, undercuts in
    /// the mould), convex edges are rounded to it; 0 keeps the raw solid. The
    /// opened plug lies inside the raw one, so it fits no tighter.
    pub opening_radius_m: f64,
    /// The plug is fitted to the ear's main pieces: pieces of the ear model
    /// with less than this fraction of the largest one's area are left out
    /// of the canal search and of the skin the plug fits (see
    /// [`plug_surface`]). Default 0.1.
    pub min_piece_area_fraction: f64,
}

impl Default for EarplugConfig {
    fn default() -> Self {
        Self {
            fit_allowance_m: 0.2e-3,
            canal_length_m: 8e-3,
            tip_taper_m: 2.5e-3,
            tip_radius_ratio: 0.7,
            canal_seen_margin_m: 0.5e-3,
            canal_margin_m: 2e-3,
            faceplate_offset_m: 0.0,
            vent_diameter_m: Some(1.0e-3),
            pull_tab: true,
            tab_length_m: 5e-3,
            tab_radius_m: 1.5e-3,
            voxel_size_m: 0.2e-3,
            opening_radius_m: 0.4e-3,
            min_piece_area_fraction: 0.1,
        }
    }
}

impl EarplugConfig {
    /// Checks every field is in its valid range.
    pub fn validate(&self) -> Result<(), EarplugError> {
        let bad = |what: &str, v: f64| {
            EarplugError::InvalidConfig(format!("{what} = {v} is out of range"))
        };
        if !(self.fit_allowance_m.is_finite() && self.fit_allowance_m.abs() < 2e-3) {
            return Err(bad("fit_allowance_m (|x| < 2 mm)", self.fit_allowance_m));
        }
        if !(self.canal_length_m.is_finite() && (0.0..=30e-3).contains(&self.canal_length_m)) {
            return Err(bad("canal_length_m (0..30 mm)", self.canal_length_m));
        }
        if !(self.tip_taper_m.is_finite() && self.tip_taper_m >= 0.0) {
            return Err(bad("tip_taper_m", self.tip_taper_m));
        }
        if !(self.tip_radius_ratio > 0.1 && self.tip_radius_ratio <= 1.0) {
            return Err(bad("tip_radius_ratio (0.1..1)", self.tip_radius_ratio));
        }
        if !(0.0..=1.0).contains(&self.min_piece_area_fraction) {
            return Err(bad(
                "min_piece_area_fraction (0..1)",
                self.min_piece_area_fraction,
            ));
        }
        if !(self.voxel_size_m > 0.02e-3 && self.voxel_size_m <= 1e-3) {
            return Err(bad("voxel_size_m (0.02..1 mm)", self.voxel_size_m));
        }
        if let Some(d) = self.vent_diameter_m
            && !(d > 0.0 && d <= 4e-3)
        {
            return Err(bad("vent_diameter_m (0..4 mm)", d));
        }
        for (what, v) in [
            ("canal_seen_margin_m", self.canal_seen_margin_m),
            ("canal_margin_m", self.canal_margin_m),
            ("tab_length_m", self.tab_length_m),
            ("tab_radius_m", self.tab_radius_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(what, v));
            }
        }
        if !(self.opening_radius_m.is_finite() && (0.0..3e-3).contains(&self.opening_radius_m)) {
            return Err(bad("opening_radius_m (0..3 mm)", self.opening_radius_m));
        }
        if !self.faceplate_offset_m.is_finite() {
            return Err(bad("faceplate_offset_m", self.faceplate_offset_m));
        }
        Ok(())
    }
}

/// The earplug and what was measured on it.
#[derive(Clone, Debug)]
pub struct EarplugResult {
    /// The solid, metres, outward triangles, passed the checks.
    pub mesh: TriangleMesh,
    /// The mesh checks (all passed).
    pub checks: MeshReport,
    /// Enclosed volume, m³.
    pub volume_m3: f64,
    /// Axis-aligned bounding size, m.
    pub bounding_size_m: Vec3,
    /// Measured depth of the plug past the canal entrance along the canal
    /// axis, over its surface inside the canal's bound, m.
    pub canal_length_m: f64,
    /// Smallest wall thickness (inward ray from each vertex to the opposite
    /// wall) away from the faceplate rim, m.
    pub min_wall_thickness_m: f64,
    /// Smallest thickness within the faceplate-rim band, where the faceplate
    /// meets the skin at a grazing angle (a feather edge; small by nature), m.
    pub faceplate_edge_min_thickness_m: f64,
    /// Per vertex: whether it lies on the skin-contact surface.
    pub skin_contact: Vec<bool>,
    /// RMS of (signed distance to the input ear + fit allowance) over skin-contact vertices, m.
    pub skin_fit_rms_m: f64,
    /// Largest |signed distance to the input ear + fit allowance| over skin-contact vertices, m.
    pub skin_fit_max_m: f64,
    /// The anatomy it was built on.
    pub anatomy: EarAnatomy,
    /// Samples per axis of the grid.
    pub grid_dims: [usize; 3],
    /// The vent bore, if any: its centreline from beyond the tip through the
    /// canal entrance (where it bends) to beyond the faceplate, and radius.
    /// A casting mould forms it with two straight core pins
    /// ([`crate::mould_core::MouldCore::for_vent`]).
    pub vent: Option<VentBore>,
}

/// The centreline and radius of a vent bore.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VentBore {
    /// Beyond the canal tip, the bend at the canal entrance, beyond the faceplate, m.
    pub path: [Vec3; 3],
    /// Bore radius, m.
    pub radius_m: f64,
}

/// Skin nearer than this share of the exact skin band to a point of the
/// canal leaves the canal's wide bound in force there (see
/// `PlugLayout::unseen_canal`; beyond the band the skin distance is known
/// only as a side or as the band's width).
const UNSEEN_NEAR_BAND: f64 = 0.5;
/// Over this much more of the band the bound narrows to the measured canal.
const UNSEEN_RAMP_BAND: f64 = 0.4;

/// The geometric pieces of the plug, derived once from anatomy and config.
struct PlugLayout {
    fit_m: f64,
    /// Width of the band around the skin where its distance is exact, m.
    band_m: f64,
    face_point: Vec3,
    outward: Vec3,
    concha_bottom: Vec3,
    concha_top: Vec3,
    concha_radius_m: f64,
    entrance: Vec3,
    axis: Vec3,
    canal_back_m: f64,
    canal_length_m: f64,
    canal_bound_m: f64,
    tip_radius_m: f64,
    /// The taper starts at the canal lumen (canal radius plus allowance), not the wider bound.
    taper_start_radius_m: f64,
    taper_m: f64,
    tab: Option<(Vec3, Vec3, f64)>,
    vent: Option<([Vec3; 3], f64)>,
}

impl PlugLayout {
    fn new(anatomy: &EarAnatomy, config: &EarplugConfig) -> Self {
        let n = anatomy.outward;
        let face_point = anatomy.concha_center + n * config.faceplate_offset_m;
        let depth = (face_point - anatomy.canal_entrance).dot(&n).max(0.0);
        let concha_bottom = face_point - n * (depth + anatomy.canal_radius_m + 2e-3);
        let canal_length_m = config
            .canal_length_m
            .min((anatomy.canal_seen_depth_m - config.canal_seen_margin_m).max(0.0));
        let taper_m = config.tip_taper_m.min(canal_length_m);
        let away = {
            let v = anatomy.concha_center - anatomy.canal_entrance;
            let v = v - n * v.dot(&n);
            if v.norm() > 1e-4 {
                v.normalize()
            } else {
                orthonormal_pair(&n).0
            }
        };
        let tab = config.pull_tab.then(|| {
            let base = face_point + away * (0.5 * anatomy.concha_radius_m).min(3e-3) - n * 1e-3;
            (
                base,
                base + n * (config.tab_length_m + 1e-3),
                config.tab_radius_m,
            )
        });
        let vent = config.vent_diameter_m.map(|d| {
            let tip = anatomy.canal_entrance + anatomy.canal_axis * (canal_length_m + 1e-3);
            (
                [tip, anatomy.canal_entrance, face_point + n * 1.5e-3],
                0.5 * d,
            )
        });
        Self {
            fit_m: config.fit_allowance_m,
            band_m: skin_band_m(config),
            face_point,
            outward: n,
            concha_bottom,
            concha_top: face_point + n * 1e-3,
            concha_radius_m: anatomy.concha_radius_m,
            entrance: anatomy.canal_entrance,
            axis: anatomy.canal_axis,
            canal_back_m: depth + 1e-3,
            canal_length_m,
            canal_bound_m: anatomy.canal_radius_m + config.canal_margin_m,
            tip_radius_m: anatomy.canal_radius_m * config.tip_radius_ratio,
            taper_start_radius_m: anatomy.canal_radius_m + config.fit_allowance_m.max(0.0),
            taper_m,
            tab,
            vent,
        }
    }

    /// The body and the tab: everything but the skin and the vent (cheap;
    /// bounds the plug).
    fn shape_terms(&self, p: &Vec3) -> (f64, f64) {
        let face = half_space(p, &self.face_point, &self.outward);
        let concha = capped_cylinder(
            p,
            &self.concha_bottom,
            &self.concha_top,
            self.concha_radius_m,
        );
        let t = (p - self.entrance).dot(&self.axis);
        let radial = ((p - self.entrance) - self.axis * t).norm();
        let taper_start = self.canal_length_m - self.taper_m;
        let bound = if t <= taper_start || self.taper_m <= 0.0 {
            self.canal_bound_m
        } else {
            let s = ((t - taper_start) / self.taper_m).clamp(0.0, 1.0);
            self.taper_start_radius_m + (self.tip_radius_m - self.taper_start_radius_m) * s
        };
        let canal = (radial - bound)
            .max(t - self.canal_length_m)
            .max(-(t + self.canal_back_m));
        // Past the entrance, inside the canal's bound, only the canal part
        // fills: the concha bowl, tilted against an oblique canal, would
        // otherwise fill the lumen deeper than the canal length asked for
        // (to 17 mm past the entrance on one reconstructed simulated ear).
        let lumen = (radial - self.canal_bound_m).max(-t);
        let concha = concha.max(-lumen);
        let tab = self
            .tab
            .map_or(f64::INFINITY, |(a, b, r)| capsule(p, &a, &b, r));
        (face.max(concha.min(canal)), tab)
    }

    /// Signed distance to the vent bore (negative inside; infinite with none).
    fn vent_distance(&self, p: &Vec3) -> f64 {
        self.vent.as_ref().map_or(f64::INFINITY, |(path, r)| {
            segment_distance(p, &path[0], &path[1]).min(segment_distance(p, &path[1], &path[2])) - r
        })
    }

    /// The plug field at `p`. The skin term bounds everything, the tab
    /// included, so nothing passes through the skin by more than the
    /// allowance. Where the cheap terms alone are already farther outside than
    /// [`SHORTCUT_VOXELS`] voxels the skin is not queried: no marching-cubes
    /// edge reaches such a sample (the terms are 1-Lipschitz, or nearly).
    /// The vent is not in it: it is bored afterwards ([`Self::bored`]), once
    /// the solid is one piece with its sealed pockets filled.
    fn value(&self, p: &Vec3, voxel_m: f64, skin_sd: f64) -> f64 {
        let (body, tab) = self.shape_terms(p);
        let shape = body.min(tab);
        if shape > SHORTCUT_VOXELS * voxel_m || skin_sd.is_nan() {
            shape
        } else {
            shape
                .max(-(skin_sd + self.fit_m))
                .max(self.unseen_canal(p, skin_sd))
        }
    }

    /// The canal's bound where no skin was seen nearby: past the entrance,
    /// the canal part fills out to the measured canal (radius plus
    /// allowance) and no wider where the nearest skin is farther than
    /// [`UNSEEN_NEAR_BAND`] + [`UNSEEN_RAMP_BAND`] of the skin band, and
    /// to the wide bound (which lets the skin shape an oval canal) where
    /// skin is within [`UNSEEN_NEAR_BAND`] of it, linearly between. Where a
    /// ring of canal wall went unseen the wide bound let the plug fill the
    /// hole out to it, 1.3 mm into the true canal wall on one reconstructed
    /// simulated ear. Continuous: the constraint fades in from the
    /// entrance plane and out at the wide bound.
    fn unseen_canal(&self, p: &Vec3, skin_sd: f64) -> f64 {
        let rel = p - self.entrance;
        let t = rel.dot(&self.axis);
        let radial = (rel - self.axis * t).norm();
        let near = UNSEEN_NEAR_BAND * self.band_m;
        let s = ((skin_sd - near) / (UNSEEN_RAMP_BAND * self.band_m)).clamp(0.0, 1.0);
        let tight = self.taper_start_radius_m.min(self.canal_bound_m);
        let bound = self.canal_bound_m - (self.canal_bound_m - tight) * s;
        // Only inside the canal's wide bound: beyond it, past the entrance
        // plane, lies the concha bowl an oblique canal's plane cuts through,
        // which the concha part fills as before.
        (radial - bound).min(t).min(self.canal_bound_m - radial)
    }

    /// The plug field `value` at `p` with the vent bored through it.
    fn bored(&self, p: &Vec3, value: f64) -> f64 {
        value.max(-self.vent_distance(p))
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        let mut pts = vec![
            (self.concha_bottom, self.concha_radius_m),
            (self.concha_top, self.concha_radius_m),
            (
                self.entrance - self.axis * self.canal_back_m,
                self.canal_bound_m,
            ),
            (
                self.entrance + self.axis * self.canal_length_m,
                self.canal_bound_m,
            ),
        ];
        if let Some((a, b, r)) = self.tab {
            pts.push((a, r));
            pts.push((b, r));
        }
        let lo = pts.iter().fold(Vec3::repeat(f64::INFINITY), |l, (p, r)| {
            l.inf(&(p - Vec3::repeat(*r)))
        });
        let hi = pts
            .iter()
            .fold(Vec3::repeat(f64::NEG_INFINITY), |h, (p, r)| {
                h.sup(&(p + Vec3::repeat(*r)))
            });
        (lo, hi)
    }
}

/// The part of an ear model the plug is fitted to: its main pieces
/// (`config.min_piece_area_fraction`). The ear model keeps every real piece
/// of skin, among them a stretch of deep canal cut off from the concha by a
/// ring the cameras never saw (about 2 % of the largest piece, 7–17 mm past
/// the entrance on a benchmark scan). That stretch is beyond the plug's
/// canal part, and the canal search would start from it as the deepest
/// point near the ear centre: it is left out.
pub fn plug_surface(ear: &TriangleMesh, config: &EarplugConfig) -> TriangleMesh {
    let fraction = config.min_piece_area_fraction;
    f2e_surface::large_components(ear, |area, _, largest| area >= fraction * largest).0
}

/// The band around the skin where its distance is sampled exactly, m.
fn skin_band_m(config: &EarplugConfig) -> f64 {
    SKIN_BAND_VOXELS * config.voxel_size_m + config.fit_allowance_m.abs()
}

/// Builds the earplug for `ear` (metres, normals skin to air) at `anatomy`.
pub fn build_earplug(
    ear: &TriangleMesh,
    anatomy: &EarAnatomy,
    config: &EarplugConfig,
) -> Result<EarplugResult, EarplugError> {
    timed("earplug", || build(ear, anatomy, config))
}

/// [`build_earplug`], untimed.
fn build(
    ear: &TriangleMesh,
    anatomy: &EarAnatomy,
    config: &EarplugConfig,
) -> Result<EarplugResult, EarplugError> {
    config.validate()?;
    ear.validate()
        .map_err(|e| EarplugError::InvalidMesh(e.to_string()))?;
    if ear.triangles.is_empty() {
        return Err(EarplugError::InvalidMesh(
            "the ear mesh has no triangles".into(),
        ));
    }
    let (ear, flipped) = timed("orient", || orient_consistently(ear));
    if flipped > 0 {
        tracing::warn!(
            flipped,
            "ear model had inconsistently wound triangles; repaired"
        );
    }
    let layout = PlugLayout::new(anatomy, config);
    let (lo, hi) = layout.bounds();
    let voxel = config.voxel_size_m;
    let skin_mesh = timed("skin crop", || skin_near_box(&ear, &lo, &hi, voxel));
    let bvh = timed("skin bvh", || {
        TriangleBvh::new(skin_mesh.as_ref().unwrap_or(&ear))
    });
    let band_m = skin_band_m(config);
    let skin_sd = |p: &Vec3| {
        bvh.signed_distance(p, f64::INFINITY)
            .unwrap_or(f64::INFINITY)
    };
    // The skin distance, only where the plug's other terms leave it a say
    // (NaN elsewhere), clamped to the band; then its signs repaired: on a
    // soup of surface pieces the closest feature's normal can point the wrong
    // way over small pockets, which let the plug through the skin near the
    // canal entrance.
    // In the band the distance, beyond it only the side (as -∞ or +∞; the
    // sign repair treats both as unknown, and the side is the answer for
    // the samples it leaves unresolved). Queries along a row are bounded by
    // the previous sample's closest point.
    let exact = |p: &Vec3, known: &mut Option<Vec3>| {
        let Some(hit) = bvh.closest_point_near(p, f64::INFINITY, known.as_ref()) else {
            return f64::INFINITY;
        };
        *known = Some(hit.point);
        let d = conservative_skin_distance_of(&bvh, p, &hit, voxel);
        if hit.distance_sq <= band_m * band_m {
            d
        } else {
            f64::INFINITY.copysign(d)
        }
    };
    let layout_grid = SdfGrid::sample(&lo, &hi, voxel, 2, |_| 0.0)?;
    let near = timed("skin mask", || {
        near_samples(&layout_grid, bvh.triangles(), band_m)
    });
    let dims = layout_grid.dims;
    // Samples near the skin, and beyond it those on the lattice of every
    // second sample, are measured; the others beyond the band take the side
    // their coarse cell's corners agree on, or are measured when they do not.
    let coarse = timed("skin sample", || {
        layout_grid.map_rows(
            || None::<Vec3>,
            |i, p, _, known| {
                let (body, tab) = layout.shape_terms(p);
                if body.min(tab) > SHORTCUT_VOXELS * voxel {
                    return f64::NAN;
                }
                if !near[i] && !on_coarse_lattice(i, dims) {
                    return PENDING as f64;
                }
                exact(p, known)
            },
        )
    });
    let mut skin = timed("skin far sides", || {
        coarse.map_rows(
            || None::<Vec3>,
            |i, p, v, known| {
                if !is_pending(v) {
                    return v as f64;
                }
                match coarse_side(&coarse.values, i, dims) {
                    Some(side) => f64::INFINITY.copysign(side),
                    None => exact(p, known),
                }
            },
        )
    });
    tracing::debug!(
        skipped = skin.values.iter().filter(|v| v.is_nan()).count(),
        in_band = skin.values.iter().filter(|v| v.is_finite()).count(),
        beyond_band = skin.values.iter().filter(|v| v.is_infinite()).count(),
        "skin samples"
    );
    let repair = timed("skin sign repair", || {
        repair_signs(&mut skin.values, skin.dims, SIGN_FAR_VOXELS * voxel, band_m)
    });
    let [nx, ny, _] = skin.dims;
    for &i in &repair.unresolved {
        skin.values[i] = (band_m as f32).copysign(skin.values[i]);
    }
    tracing::debug!(
        flipped = repair.flipped,
        unresolved = repair.unresolved.len(),
        "skin distance signs repaired"
    );
    let mut grid = skin.clone();
    timed("plug field", || {
        grid.values.par_iter_mut().enumerate().for_each(|(i, v)| {
            let p = skin.position(i % nx, (i / nx) % ny, i / (nx * ny));
            *v = layout.value(&p, voxel, *v as f64) as f32;
        })
    });
    // The plug is the largest piece (the skin term can cut off slivers).
    let kept = timed("keep component", || grid.keep_largest_component());
    if kept == 0 {
        return Err(EarplugError::EmptySolid(
            "no sample lies inside the plug".into(),
        ));
    }
    // Sealed pockets (the surface soup can leave single "skin" samples in the
    // air) would be voids in the plug.
    let filled = timed("fill cavities", || grid.fill_cavities());
    tracing::debug!(dims = ?grid.dims, kept, filled, "earplug grid");
    // Only now the vent: bored first, it would open the sealed pockets to
    // the air, and they would stay voids round the bore (measured on 4 of
    // 24 simulated ears: 363-1126 mm³ of plug lost, the canal part with it
    // after the opening, where elsewhere the bore takes its own 15 mm³).
    if layout.vent.is_some() {
        timed("vent", || {
            grid.values.par_iter_mut().enumerate().for_each(|(i, v)| {
                let p = skin.position(i % nx, (i / nx) % ny, i / (nx * ny));
                *v = layout.bored(&p, *v as f64) as f32;
            })
        });
    }
    if config.opening_radius_m > 0.0 {
        // Intersected with the raw field: where the opening changes nothing
        // the raw surface stays (no second resampling of the skin contact).
        let opened = timed("opening", || opened_field(&grid, config.opening_radius_m))?;
        // The opened field's own resampling drift (a fraction of a voxel)
        // must not pull the contact surface in.
        let slack = (OPENING_SLACK_VOXELS * voxel) as f32;
        for (v, o) in grid.values.iter_mut().zip(&opened.values) {
            *v = v.max(*o - slack);
        }
    }
    let mut mesh = timed("final extract", || grid.extract())?;
    mesh.compute_vertex_normals();
    // The checks and the measurements do not depend on each other: side by side.
    let (checks, (skin_contact, fit_errors, (rim, walls))) = rayon::join(
        || timed("checks", || check_mesh(&mesh)),
        || measure(&mesh, &layout, &skin_sd, config),
    );
    if !checks.is_solid() {
        return Err(EarplugError::ChecksFailed {
            what: "earplug".into(),
            failures: checks.failures(),
        });
    }
    let skin_fit_rms_m = if fit_errors.is_empty() {
        0.0
    } else {
        (fit_errors.iter().map(|e| e * e).sum::<f64>() / fit_errors.len() as f64).sqrt()
    };
    let skin_fit_max_m = fit_errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    let (blo, bhi) = mesh.bounds().unwrap_or((Vec3::zeros(), Vec3::zeros()));
    let canal_length_m = canal_depth(&mesh, &layout, config.voxel_size_m);
    let min_wall_thickness_m = walls.min_m;
    let faceplate_edge_min_thickness_m = rim.min_m;
    Ok(EarplugResult {
        volume_m3: checks.volume_m3,
        bounding_size_m: bhi - blo,
        canal_length_m,
        min_wall_thickness_m,
        faceplate_edge_min_thickness_m,
        skin_contact,
        skin_fit_rms_m,
        skin_fit_max_m,
        anatomy: *anatomy,
        grid_dims: grid.dims,
        vent: layout
            .vent
            .map(|(path, radius_m)| VentBore { path, radius_m }),
        checks,
        mesh,
    })
}

/// How deep past the entrance the plug fills the canal: the largest depth
/// along the axis of the vertices inside the canal's bound (plus a voxel).
/// Vertices of the concha bowl farther out project deep along an oblique
/// axis without being in the canal.
fn canal_depth(mesh: &TriangleMesh, layout: &PlugLayout, voxel_m: f64) -> f64 {
    mesh.vertices
        .iter()
        .filter_map(|v| {
            let rel = v - layout.entrance;
            let t = rel.dot(&layout.axis);
            ((rel - layout.axis * t).norm() <= layout.canal_bound_m + voxel_m).then_some(t)
        })
        .fold(0.0f64, f64::max)
}

/// What is measured on the finished plug (with vertex normals): the skin
/// contact per vertex, the contact vertices' fit errors (signed distance
/// to the skin plus the allowance), and the wall thickness at the
/// faceplate rim and elsewhere.
fn measure(
    mesh: &TriangleMesh,
    layout: &PlugLayout,
    skin_sd: &(impl Fn(&Vec3) -> f64 + Sync),
    config: &EarplugConfig,
) -> (Vec<bool>, Vec<f64>, (WallThickness, WallThickness)) {
    let skin_contact = timed("skin contact", || {
        classify_skin_contact(mesh, layout, skin_sd, config.voxel_size_m)
    });
    let fit_errors: Vec<f64> = timed("fit errors", || {
        mesh.vertices
            .par_iter()
            .zip(&skin_contact)
            .filter(|(_, c)| **c)
            .map(|(v, _)| skin_sd(v) + config.fit_allowance_m)
            .collect()
    });
    // The faceplate meets the skin at a grazing angle along its rim: a feather
    // edge, measured separately from the walls.
    let near_rim: Vec<bool> = mesh
        .vertices
        .par_iter()
        .map(|v| {
            let h = (v - layout.face_point).dot(&layout.outward);
            let tab = layout.shape_terms(v).1;
            h.abs() < FACEPLATE_RIM_BAND_M && tab > config.voxel_size_m
        })
        .collect();
    let min_hit = 0.5 * config.voxel_size_m;
    let walls = timed("walls", || wall_thickness_split(mesh, min_hit, &near_rim));
    (skin_contact, fit_errors, walls)
}

/// Signed distance to the skin from its closest point `hit`, counting a point as tissue
/// when its closest skin point is on an open boundary more than
/// [`BEHIND_HOLE_VOXELS`] away: behind a hole (a canal end or a fold the scan did not see) the side
/// is unknown, and the plug must not fill what may be tissue. Small pockets
/// this gets wrong in the air are put right by the sign repair.
fn conservative_skin_distance_of(
    bvh: &TriangleBvh,
    p: &Vec3,
    hit: &ClosestHit,
    voxel_m: f64,
) -> f64 {
    let d = hit.distance_sq.sqrt();
    if bvh.on_boundary(hit) && d > BEHIND_HOLE_VOXELS * voxel_m {
        return -d;
    }
    bvh.signed_distance_of(p, hit)
}

/// The triangles of `ear` that can matter to a point in the box `[lo, hi]`
/// (grown by the grid's padding), or `None` when that is all of them or the
/// box holds no skin. When some triangle meets the box, every point in it is
/// within the box's diagonal of the skin, so its closest point, the features
/// and pseudonormals around it and the sign vote lie on triangles within the
/// diagonal of the box: the queries answer as on the whole mesh.
fn skin_near_box(ear: &TriangleMesh, lo: &Vec3, hi: &Vec3, voxel_m: f64) -> Option<TriangleMesh> {
    let pad = Vec3::repeat(GRID_PAD_VOXELS * voxel_m);
    let (lo, hi) = (lo - pad, hi + pad);
    let reach = (hi - lo).norm();
    let box_gap = |a: &Vec3, b: &Vec3| (lo - b).sup(&(a - hi)).sup(&Vec3::zeros()).norm();
    let mut meets = false;
    let triangles: Vec<[u32; 3]> = (0..ear.triangles.len())
        .filter(|&t| {
            let [a, b, c] = ear.triangle_vertices(t);
            let gap = box_gap(&a.inf(&b).inf(&c), &a.sup(&b).sup(&c));
            meets |= gap <= 0.0;
            gap <= reach
        })
        .map(|t| ear.triangles[t])
        .collect();
    (meets && triangles.len() < ear.triangles.len())
        .then(|| TriangleMesh::new(ear.vertices.clone(), triangles))
}

/// Marks a skin sample whose side is taken from its coarse cell.
const PENDING: f32 = f32::MAX;

/// Whether a skin sample is [`PENDING`].
fn is_pending(v: f32) -> bool {
    v.to_bits() == PENDING.to_bits()
}

/// Whether sample `i` has even coordinates (the coarse lattice).
fn on_coarse_lattice(i: usize, dims: [usize; 3]) -> bool {
    let [nx, ny, _] = dims;
    let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
    x.is_multiple_of(2) && y.is_multiple_of(2) && z.is_multiple_of(2)
}

/// The side (±1) all coarse-lattice corners of sample `i`'s cell share, if
/// they are all measured and agree.
fn coarse_side(values: &[f32], i: usize, dims: [usize; 3]) -> Option<f64> {
    let [nx, ny, nz] = dims;
    let c = [i % nx, (i / nx) % ny, i / (nx * ny)];
    let n = [nx, ny, nz];
    let mut range = [(0usize, 0usize); 3];
    for k in 0..3 {
        range[k] = if c[k].is_multiple_of(2) {
            (c[k], c[k])
        } else if c[k] + 1 < n[k] {
            (c[k] - 1, c[k] + 1)
        } else {
            return None;
        };
    }
    let mut side: Option<bool> = None;
    for z in [range[2].0, range[2].1] {
        for y in [range[1].0, range[1].1] {
            for x in [range[0].0, range[0].1] {
                let v = values[x + nx * (y + ny * z)];
                if v.is_nan() || is_pending(v) {
                    return None;
                }
                let negative = v < 0.0;
                if side.is_some_and(|s| s != negative) {
                    return None;
                }
                side = Some(negative);
            }
        }
    }
    side.map(|negative| if negative { -1.0 } else { 1.0 })
}

/// A vertex is skin contact when the skin term is the active one there: its
/// skin distance is at the allowance and every other term is clearly inside.
fn classify_skin_contact(
    mesh: &TriangleMesh,
    layout: &PlugLayout,
    skin_sd: &(impl Fn(&Vec3) -> f64 + Sync),
    voxel_m: f64,
) -> Vec<bool> {
    mesh.vertices
        .par_iter()
        .map(|v| {
            let (body, tab) = layout.shape_terms(v);
            let vent = layout.vent_distance(v);
            let skin = -(skin_sd(v) + layout.fit_m);
            skin.abs() < 0.5 * voxel_m && body < -voxel_m && tab > voxel_m && vent > voxel_m
        })
        .collect()
}
