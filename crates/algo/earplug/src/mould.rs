//! The two-part casting mould around an earplug.
//!
//! 1. **Draw direction**: over a hemisphere of candidate directions, the plug
//!    is cut into columns along the direction; a column crossing the plug in
//!    more than one interval traps mould material (an undercut). The direction
//!    with the least undercut area wins.
//! 2. **Parting surface**: a height field over the columns, through the middle
//!    of each column's plug interval (so single-interval columns release both
//!    ways), extended outside the plug by diffusion to the block walls.
//! 3. **Halves** in one signed-distance grid (frame with the draw direction as
//!    z): `A = block ∩ below ∖ plug ∪ pins`, `B = block ∩ above ∖ plug ∖
//!    sockets`, both minus the sprue (from the plug's faceplate, the largest
//!    flat face) and the air vents (from the highest points of the cavity in
//!    the pouring orientation, faceplate up). A piece of one half cut off
//!    from its main body (mould material in a pocket of the plug, closed by
//!    the parting surface) goes to the other half, so each is one piece.
//! 4. **Soluble insert** (optional, [`MouldConfig::soluble_insert`]): the
//!    material that undercut columns trap (between the plug's first and
//!    last crossing) is taken out of both halves; the insert is what of the
//!    block neither bare half nor the plug holds, so the parts tile the
//!    block; pieces too small to print are left to the silicone.
//! 5. **Checks**: each half (and the insert) passes the mesh checks; the
//!    block minus the two bare halves and the insert (no keys, sprue, vents;
//!    the block extracted on the same grid) equals the plug volume; the
//!    pin-to-socket gap is measured on the meshes; the undercut left in the
//!    halves is measured on their own meshes.
//!
//! Undercut depth is the lateral (perpendicular to the draw) distance from an
//! undercut column to the nearest column that releases: on the plug's
//! columns for the two-part split ([`MouldResult::max_undercut_depth_m`]),
//! on the halves' for what the mould as built leaves
//! ([`MouldResult::halves_max_undercut_depth_m`]).

use f2e_geom::mesh_checks::{MeshReport, check_mesh};
use f2e_geom::{Se3, So3, TriangleMesh, Vec3};
use rayon::prelude::*;

use crate::anatomy::orthonormal_pair;
use crate::bvh::TriangleBvh;
use crate::error::EarplugError;
use crate::mould_core::{MouldCore, banded_distance_grid, fill_cores};
use crate::mould_insert::{InsertColumns, halves_undercut, split_pieces};
use crate::primitives::{aabb, capped_cylinder};
use crate::sdf_grid::SdfGrid;
use crate::timing::timed;

/// The plug's distance is exact within this many voxels of its surface.
const PLUG_BAND_VOXELS: f64 = 3.0;

/// Mould settings. All lengths in metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MouldConfig {
    /// Wall between the cavity and the outside of the block.
    pub wall_m: f64,
    /// Pour sprue diameter.
    pub sprue_diameter_m: f64,
    /// Air vent diameter.
    pub vent_diameter_m: f64,
    /// Most air vents.
    pub max_vents: usize,
    /// Alignment pin diameter.
    pub key_diameter_m: f64,
    /// Alignment pin height above the parting surface.
    pub key_height_m: f64,
    /// Radial and end clearance between pin and socket (print tolerance).
    pub key_clearance_m: f64,
    /// Signed-distance grid spacing.
    pub voxel_size_m: f64,
    /// Candidate draw directions searched (over a hemisphere).
    pub draw_candidates: usize,
    /// Column spacing of the undercut analysis.
    pub column_spacing_m: f64,
    /// Gap between the two halves when laid flat for printing.
    pub layout_gap_m: f64,
    /// Take the mould material that undercuts trap out of both halves as a
    /// third part, to print in a water-soluble material (PVA, BVOH) with
    /// half A on a two-material printer and dissolve out of the cast: the
    /// halves then release with no undercut. Default false (two parts).
    pub soluble_insert: bool,
    /// Pieces of the insert smaller than this are left to the silicone (too
    /// small to print; a 0.4 mm nozzle lays about 0.1 mm³ per millimetre), m³.
    pub insert_min_piece_m3: f64,
}

impl Default for MouldConfig {
    fn default() -> Self {
        Self {
            wall_m: 2.5e-3,
            sprue_diameter_m: 4e-3,
            vent_diameter_m: 1.5e-3,
            max_vents: 3,
            key_diameter_m: 3e-3,
            key_height_m: 2.5e-3,
            key_clearance_m: 0.2e-3,
            voxel_size_m: 0.25e-3,
            draw_candidates: 48,
            column_spacing_m: 0.3e-3,
            layout_gap_m: 5e-3,
            soluble_insert: false,
            insert_min_piece_m3: 0.5e-9,
        }
    }
}

impl MouldConfig {
    /// Checks every field is in its valid range.
    pub fn validate(&self) -> Result<(), EarplugError> {
        for (what, v) in [
            ("wall_m", self.wall_m),
            ("sprue_diameter_m", self.sprue_diameter_m),
            ("vent_diameter_m", self.vent_diameter_m),
            ("key_diameter_m", self.key_diameter_m),
            ("key_height_m", self.key_height_m),
            ("voxel_size_m", self.voxel_size_m),
            ("column_spacing_m", self.column_spacing_m),
        ] {
            if !(v.is_finite() && v > 0.0 && v < 0.05) {
                return Err(EarplugError::InvalidConfig(format!(
                    "{what} = {v} must be in (0, 50 mm)"
                )));
            }
        }
        if !(self.key_clearance_m.is_finite() && (0.0..2e-3).contains(&self.key_clearance_m)) {
            return Err(EarplugError::InvalidConfig(format!(
                "key_clearance_m = {} must be in [0, 2 mm)",
                self.key_clearance_m
            )));
        }
        if self.draw_candidates == 0 {
            return Err(EarplugError::InvalidConfig(
                "draw_candidates must be at least 1".into(),
            ));
        }
        if !(self.insert_min_piece_m3.is_finite() && self.insert_min_piece_m3 >= 0.0) {
            return Err(EarplugError::InvalidConfig(
                "insert_min_piece_m3 must be non-negative".into(),
            ));
        }
        if !(self.layout_gap_m.is_finite() && self.layout_gap_m >= 0.0) {
            return Err(EarplugError::InvalidConfig(
                "layout_gap_m must be non-negative".into(),
            ));
        }
        Ok(())
    }
}

/// The mould and what was measured on it.
#[derive(Clone, Debug)]
pub struct MouldResult {
    /// Half A (below the parting surface, carries the pins), plug frame, metres.
    pub half_a: TriangleMesh,
    /// Half B (above, carries the sockets), plug frame, metres.
    pub half_b: TriangleMesh,
    /// Half A laid flat for printing (outer face down).
    pub half_a_print: TriangleMesh,
    /// Half B laid flat for printing (turned over, outer face down), beside A.
    pub half_b_print: TriangleMesh,
    /// Mesh checks of half A.
    pub checks_a: MeshReport,
    /// Mesh checks of half B.
    pub checks_b: MeshReport,
    /// Unit draw direction (B is pulled along it, A against it), plug frame.
    pub draw_direction: Vec3,
    /// Projected area of the columns that remain undercut, m².
    pub undercut_area_m2: f64,
    /// Deepest remaining undercut (lateral distance to a releasing column), m.
    pub max_undercut_depth_m: f64,
    /// Block volume minus both bare halves (the space they leave), m³.
    pub cavity_volume_m3: f64,
    /// Volume of the plug, m³.
    pub plug_volume_m3: f64,
    /// |cavity − plug| / plug.
    pub cavity_volume_error: f64,
    /// Pin centres on the parting surface, plug frame.
    pub key_positions: Vec<Vec3>,
    /// Median gap measured between pin sides (A) and socket walls (B), m.
    pub key_clearance_measured_m: f64,
    /// Where the sprue meets the plug, plug frame.
    pub sprue_position: Vec3,
    /// Where each air vent leaves the cavity, plug frame.
    pub vent_positions: Vec<Vec3>,
    /// The core pins laid in the mould (their channels run out of the block).
    pub cores: Vec<MouldCore>,
    /// Undercut left in the two halves, measured on their meshes (columns
    /// along the draw in which a half has more than one interval): projected
    /// area, m². Without the insert it is the plug's undercut as the halves
    /// have it; with it, what the insert leaves.
    pub halves_undercut_area_m2: f64,
    /// Deepest undercut left in the halves, m (same measure).
    pub halves_max_undercut_depth_m: f64,
    /// The soluble insert (with [`MouldConfig::soluble_insert`] and an
    /// undercut to fill), plug frame, metres.
    pub insert: Option<SolubleInsert>,
}

/// The soluble third part of a mould (see [`MouldConfig::soluble_insert`]).
#[derive(Clone, Debug)]
pub struct SolubleInsert {
    /// The insert, plug frame, metres.
    pub mesh: TriangleMesh,
    /// The insert as laid out for printing: each piece with the half it
    /// touches (A where it touches both), fused to it on a two-material
    /// printer, which also holds it in place for the cast.
    pub print: TriangleMesh,
    /// Its volume, m³.
    pub volume_m3: f64,
    /// Its separate pieces.
    pub pieces: usize,
    /// Of them, printed with half B (they touch B only).
    pub pieces_with_b: usize,
    /// Volume of the pieces too small to print
    /// ([`MouldConfig::insert_min_piece_m3`]), left to the silicone, m³.
    pub crumbs_m3: f64,
    /// Volume of the pieces that touch neither half (closed in by the plug,
    /// nothing holds them in place), left to the silicone, m³.
    pub enclosed_m3: f64,
    /// Its mesh checks.
    pub checks: MeshReport,
}

/// The plug in the mould frame (draw direction = +z), with undercut data.
pub(crate) struct Columns {
    pub(crate) lo: [f64; 2],
    pub(crate) spacing_m: f64,
    pub(crate) dims: [usize; 2],
    /// Parting height per column (NaN outside the plug before filling).
    pub(crate) height: Vec<f64>,
    pub(crate) undercut: Vec<bool>,
}

/// Builds the two-part mould around `plug` (closed, outward, metres).
pub fn build_mould(plug: &TriangleMesh, config: &MouldConfig) -> Result<MouldResult, EarplugError> {
    build_mould_with_cores(plug, &[], config)
}

/// Builds the two-part mould around `plug` (closed, outward, metres) with
/// core pins forming its bores (e.g. [`MouldCore::for_vent`] of the plug's
/// vent): the cavity is the plug with the bores filled, and each half has
/// the pins' channels out of the block.
pub fn build_mould_with_cores(
    plug: &TriangleMesh,
    cores: &[MouldCore],
    config: &MouldConfig,
) -> Result<MouldResult, EarplugError> {
    config.validate()?;
    for c in cores {
        c.validate()?;
    }
    plug.validate()
        .map_err(|e| EarplugError::InvalidMesh(e.to_string()))?;
    let plug_checks = timed("mould: plug checks", || check_mesh(plug));
    if !plug_checks.is_solid() {
        return Err(EarplugError::InvalidMesh(format!(
            "the plug is not a solid: {}",
            plug_checks.failures()
        )));
    }
    // The cavity: the plug with its bores filled by the pins.
    let (filled, pins_in_cavity_m3) = if cores.is_empty() {
        (plug.clone(), 0.0)
    } else {
        timed("mould: fill cores", || {
            fill_cores(plug, cores, config.voxel_size_m)
        })?
    };
    let plug = &filled;
    let draw = timed("mould: draw direction", || {
        best_draw_direction(plug, config)
    });
    // Mould frame: z along the draw direction.
    let (e1, e2) = orthonormal_pair(&draw);
    let r = nalgebra::Matrix3::from_rows(&[e1.transpose(), e2.transpose(), draw.transpose()]);
    let mould_from_plug = Se3 {
        rotation: So3::from_matrix(&r).map_err(|e| EarplugError::InvalidConfig(e.to_string()))?,
        translation: Vec3::zeros(),
    };
    let local = plug.transformed(&mould_from_plug);
    let local_bvh = TriangleBvh::new(&local);
    let (plo, phi) = local
        .bounds()
        .ok_or_else(|| EarplugError::InvalidMesh("empty plug".into()))?;
    let mut cols = timed("mould: columns", || {
        columns(&local_bvh, &plo, &phi, config.column_spacing_m)
    });
    let (undercut_area_m2, max_undercut_depth_m) = undercut_stats(&cols);
    timed("mould: fill parting", || fill_parting(&mut cols));
    // Block: the wall around the plug plus room for the keys in x and y.
    let key_zone = config.key_diameter_m + 2.0 * config.key_clearance_m + 2e-3;
    let lo = plo
        - Vec3::new(
            config.wall_m + key_zone,
            config.wall_m + key_zone,
            config.wall_m,
        );
    let hi = phi
        + Vec3::new(
            config.wall_m + key_zone,
            config.wall_m + key_zone,
            config.wall_m,
        );
    let keys = key_positions(&lo, &hi, key_zone, &cols);
    let (sprue_in_plug, sprue_dir) = sprue_site(plug);
    let sprue = mould_from_plug.transform_point(&sprue_in_plug);
    let sprue_dir_local = mould_from_plug.transform_vector(&sprue_dir);
    let vents_in_plug = vent_sites(plug, &sprue_dir, &sprue_in_plug, config.max_vents);
    let vents: Vec<Vec3> = vents_in_plug
        .iter()
        .map(|p| mould_from_plug.transform_point(p))
        .collect();
    let reach = (hi - lo).norm();
    // The plug's distance, sampled once for all the fields: exact within a
    // band (all marching cubes needs), beyond it only the side, from the
    // sign repair (the plug is closed, so components are one-sided).
    let band_m = PLUG_BAND_VOXELS * config.voxel_size_m;
    let plug_sd = timed("mould: plug distance", || {
        banded_distance_grid(&local_bvh, &lo, &hi, config.voxel_size_m, band_m)
    })?;
    let insert_columns = config
        .soluble_insert
        .then(|| {
            timed("mould: insert columns", || {
                InsertColumns::new(
                    &local_bvh,
                    &plug_sd.origin,
                    plug_sd.dims,
                    plug_sd.voxel_size_m,
                    lo.z - 1e-3,
                    hi.z + 1e-3,
                )
            })
        })
        .filter(|c| !c.is_empty());
    let fields = Fields {
        cols: &cols,
        lo,
        hi,
        keys: &keys,
        config,
        sprue: (
            sprue - sprue_dir_local * 0.5e-3,
            sprue + sprue_dir_local * reach,
        ),
        vents: vents
            .iter()
            .map(|v| (v - sprue_dir_local * 0.3e-3, v + sprue_dir_local * reach))
            .collect(),
        cores: cores
            .iter()
            .map(|c| MouldCore {
                inner: mould_from_plug.transform_point(&c.inner),
                outer: mould_from_plug.transform_point(&c.outer),
                radius_m: c.radius_m,
            })
            .collect(),
        reach_m: reach,
        insert: insert_columns.as_ref(),
    };
    let sample =
        |half: Half, bare: bool| plug_sd.map(|p, plug| fields.value(p, half, bare, plug as f64));
    // The two halves of a pair are sampled side by side, their loose pieces
    // handed over, then extracted; the pairs (with keys, sprue and vents,
    // and bare, for the cavity) are independent.
    type Pair = (TriangleMesh, TriangleMesh, usize, [SdfGrid; 2]);
    let pair = |bare: bool| -> Result<Pair, EarplugError> {
        let (mut a, mut b) = rayon::join(|| sample(Half::A, bare), || sample(Half::B, bare));
        let moved = hand_over_islands(&mut a, &mut b);
        let (ma, mb) = rayon::join(|| a.extract(), || b.extract());
        Ok((ma?, mb?, moved, [a, b]))
    };
    let (halves, bare) = timed("mould: halves", || {
        rayon::join(|| pair(false), || pair(true))
    });
    let ((half_a_local, half_b_local, islands_moved, _), (bare_a, bare_b, _, bare_grids)) =
        (halves?, bare?);
    if islands_moved > 0 {
        tracing::debug!(
            samples = islands_moved,
            "mould: pieces cut off from one half given to the other"
        );
    }
    // The block extracted on the same grid has the same chamfered block edges.
    let block_mc = timed("mould: block", || {
        SdfGrid::sample(&lo, &hi, config.voxel_size_m, 2, |p| aabb(p, &lo, &hi))?.extract()
    })?;
    // The insert: its columns' spans outside the plug.
    // The insert: what of the block neither bare half nor the plug holds
    // (the fields' complement, so that the parts tile the block), in the
    // pieces printed with A and with B.
    let insert_parts = match &insert_columns {
        Some(cols) => {
            let [a, b] = &bare_grids;
            let parts = timed("mould: insert", || -> Result<_, EarplugError> {
                let grid = plug_sd.map_rows(
                    || (),
                    |i, p, plug, _| {
                        aabb(p, &lo, &hi)
                            .max(-(a.values[i] as f64))
                            .max(-(b.values[i] as f64))
                            .max(-(plug as f64))
                    },
                );
                let mut pieces = split_pieces(&grid, a, b, config.insert_min_piece_m3);
                let (with_a, with_b) =
                    rayon::join(|| pieces.with_a.extract(), || pieces.with_b.extract());
                Ok((with_a?, with_b?, pieces.crumbs_m3, pieces.enclosed_m3))
            })?;
            tracing::debug!(columns = cols.count(), "mould: soluble insert");
            Some(parts).filter(|(a, b, ..)| !a.triangles.is_empty() || !b.triangles.is_empty())
        }
        None => None,
    };
    let insert_volume_m3 = insert_parts.as_ref().map_or(0.0, |(a, b, ..)| {
        a.signed_volume_m3() + b.signed_volume_m3()
    });
    // What is cast: the space the bare halves and the insert leave, minus
    // the pins in it.
    let cavity_volume_m3 = block_mc.signed_volume_m3()
        - bare_a.signed_volume_m3()
        - bare_b.signed_volume_m3()
        - insert_volume_m3
        - pins_in_cavity_m3;
    let (halves_undercut_area_m2, halves_max_undercut_depth_m) =
        timed("mould: halves' undercut", || {
            halves_undercut(&bare_a, &bare_b, &lo, &hi, config.column_spacing_m)
        });
    let plug_volume_m3 = plug_checks.volume_m3;
    let (checks_a, checks_b) = timed("mould: checks", || {
        rayon::join(|| check_mesh(&half_a_local), || check_mesh(&half_b_local))
    });
    for (what, c) in [("mould half A", &checks_a), ("mould half B", &checks_b)] {
        if !c.is_solid() {
            return Err(EarplugError::ChecksFailed {
                what: what.into(),
                failures: c.failures(),
            });
        }
    }
    let key_clearance_measured_m = timed("mould: key clearance", || {
        measure_key_clearance(&half_a_local, &half_b_local, &keys, config)
    });
    let plug_from_mould = mould_from_plug.inverse();
    let (a_print_from_mould, b_print_from_mould) = print_layout(&lo, &hi, config.layout_gap_m);
    let half_a_print = half_a_local.transformed(&a_print_from_mould);
    let half_b_print = half_b_local.transformed(&b_print_from_mould);
    let insert = match insert_parts {
        Some((with_a, with_b, crumbs_m3, enclosed_m3)) => {
            let mut mesh = with_a.clone();
            append(&mut mesh, &with_b);
            let checks = check_mesh(&mesh);
            if !checks.is_solid() {
                return Err(EarplugError::ChecksFailed {
                    what: "mould insert".into(),
                    failures: checks.failures(),
                });
            }
            let mut print = with_a.transformed(&a_print_from_mould);
            append(&mut print, &with_b.transformed(&b_print_from_mould));
            Some(SolubleInsert {
                mesh: mesh.transformed(&plug_from_mould),
                print,
                volume_m3: insert_volume_m3,
                pieces: checks.components,
                pieces_with_b: check_mesh(&with_b).components,
                crumbs_m3,
                enclosed_m3,
                checks,
            })
        }
        None => None,
    };
    Ok(MouldResult {
        half_a: half_a_local.transformed(&plug_from_mould),
        half_b: half_b_local.transformed(&plug_from_mould),
        half_a_print,
        half_b_print,
        checks_a,
        checks_b,
        draw_direction: draw,
        undercut_area_m2,
        max_undercut_depth_m,
        cavity_volume_m3,
        plug_volume_m3,
        cavity_volume_error: (cavity_volume_m3 - plug_volume_m3).abs() / plug_volume_m3,
        key_positions: keys
            .iter()
            .map(|k| plug_from_mould.transform_point(k))
            .collect(),
        key_clearance_measured_m,
        sprue_position: sprue_in_plug,
        vent_positions: vents_in_plug,
        cores: cores.to_vec(),
        halves_undercut_area_m2,
        halves_max_undercut_depth_m,
        insert,
    })
}

/// Gives every piece of one half that is cut off from its main body to the
/// other half, then drops whatever is still loose. Such a piece is mould
/// material in a pocket of the plug closed by the parting surface (it
/// touches the other half across it): printed with its half it would be a
/// loose crumb, and the cast would grow a bump where it fell out. Returns
/// the samples handed over.
fn hand_over_islands(a: &mut SdfGrid, b: &mut SdfGrid) -> usize {
    let (from_a, from_b) = (a.minor_components(), b.minor_components());
    if from_a.is_empty() && from_b.is_empty() {
        return 0;
    }
    let outside = (0.5 * a.voxel_size_m) as f32;
    let give = |from: &mut SdfGrid, to: &mut SdfGrid, moved: &[usize]| {
        for &i in moved {
            to.values[i] = to.values[i].min(from.values[i]);
            from.values[i] = outside;
        }
    };
    give(a, b, &from_a);
    give(b, a, &from_b);
    a.keep_largest_component();
    b.keep_largest_component();
    from_a.len() + from_b.len()
}

#[derive(Clone, Copy, PartialEq)]
enum Half {
    A,
    B,
}

/// The pieces of the mould field, in the mould frame.
struct Fields<'a> {
    cols: &'a Columns,
    lo: Vec3,
    hi: Vec3,
    keys: &'a [Vec3],
    config: &'a MouldConfig,
    sprue: (Vec3, Vec3),
    vents: Vec<(Vec3, Vec3)>,
    /// Core pins, mould frame.
    cores: Vec<MouldCore>,
    /// Long enough to leave the block from anywhere inside it, m.
    reach_m: f64,
    /// The soluble insert's columns, taken out of both halves.
    insert: Option<&'a InsertColumns>,
}

impl Fields<'_> {
    fn value(&self, p: &Vec3, half: Half, bare: bool, plug: f64) -> f64 {
        let block = aabb(p, &self.lo, &self.hi);
        let below = p.z - self.cols.parting_height(p.x, p.y);
        let side = if half == Half::A { below } else { -below };
        let mut v = block.max(side);
        if v > 2e-3 {
            return v;
        }
        let c = self.config;
        if !bare {
            for k in self.keys {
                let r = 0.5 * c.key_diameter_m;
                if half == Half::A {
                    let pin = capped_cylinder(
                        p,
                        &(k - Vec3::z() * 1e-3),
                        &(k + Vec3::z() * c.key_height_m),
                        r,
                    );
                    v = v.min(pin);
                } else {
                    let top = k + Vec3::z() * (c.key_height_m + c.key_clearance_m);
                    let socket =
                        capped_cylinder(p, &(k - Vec3::z() * 1e-3), &top, r + c.key_clearance_m);
                    v = v.max(-socket);
                }
            }
            let sprue = capped_cylinder(p, &self.sprue.0, &self.sprue.1, 0.5 * c.sprue_diameter_m);
            v = v.max(-sprue);
            for (a, b) in &self.vents {
                v = v.max(-capped_cylinder(p, a, b, 0.5 * c.vent_diameter_m));
            }
            for core in &self.cores {
                v = v.max(-core.channel_distance(p, self.reach_m));
            }
        }
        if let Some(insert) = self.insert {
            v = v.max(-insert.signed(p));
        }
        v.max(-plug)
    }
}

impl Columns {
    /// Bilinear parting height at `(x, y)`.
    fn parting_height(&self, x: f64, y: f64) -> f64 {
        let fx = ((x - self.lo[0]) / self.spacing_m).clamp(0.0, (self.dims[0] - 1) as f64);
        let fy = ((y - self.lo[1]) / self.spacing_m).clamp(0.0, (self.dims[1] - 1) as f64);
        let (i, j) = (
            (fx.floor() as usize).min(self.dims[0] - 2),
            (fy.floor() as usize).min(self.dims[1] - 2),
        );
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let h = |a: usize, b: usize| self.height[a + self.dims[0] * b];
        (h(i, j) * (1.0 - tx) + h(i + 1, j) * tx) * (1.0 - ty)
            + (h(i, j + 1) * (1.0 - tx) + h(i + 1, j + 1) * tx) * ty
    }
}

/// Plug intervals along +z of the column at `(x, y)`, from below.
pub(crate) fn column_intervals(
    bvh: &TriangleBvh,
    x: f64,
    y: f64,
    z0: f64,
    z1: f64,
) -> Vec<(f64, f64)> {
    let mut crossings = Vec::new();
    let mut origin = Vec3::new(x, y, z0);
    let mut t_total = 0.0;
    while let Some((t, _)) = bvh.ray_hit(&origin, &Vec3::z(), 1e-9, z1 - z0 - t_total) {
        t_total += t;
        crossings.push(z0 + t_total);
        origin = Vec3::new(x, y, z0 + t_total);
        if crossings.len() > 64 {
            break;
        }
    }
    let mut intervals: Vec<(f64, f64)> = Vec::new();
    for c in crossings.chunks_exact(2) {
        match intervals.last_mut() {
            // Mould material in the gap is trapped only if it is thicker than
            // MIN_GAP_M across, not only along the column: a column grazing a
            // wall (marching-cubes ripples) leaves long but thin gaps.
            Some(last) if thin_gap(bvh, x, y, last.1, c[0]) => last.1 = c[1],
            _ => intervals.push((c[0], c[1])),
        }
    }
    intervals
}

/// Plug-interval gaps along a column thinner than this are merged, m.
const MIN_GAP_M: f64 = 0.1e-3;

/// Whether the gap `(z0, z1)` of the column at `(x, y)` is a sliver: shorter
/// than [`MIN_GAP_M`], or its middle is within half that of the plug.
fn thin_gap(bvh: &TriangleBvh, x: f64, y: f64, z0: f64, z1: f64) -> bool {
    if z1 - z0 < MIN_GAP_M {
        return true;
    }
    let mid = Vec3::new(x, y, 0.5 * (z0 + z1));
    bvh.closest_point(&mid, 0.5 * MIN_GAP_M).is_some()
}

pub(crate) fn columns(bvh: &TriangleBvh, lo: &Vec3, hi: &Vec3, spacing_m: f64) -> Columns {
    let pad = 2.0 * spacing_m;
    let lo2 = [lo.x - pad, lo.y - pad];
    let dims = [
        ((hi.x - lo.x + 2.0 * pad) / spacing_m).ceil() as usize + 2,
        ((hi.y - lo.y + 2.0 * pad) / spacing_m).ceil() as usize + 2,
    ];
    // Jitter the columns off the grid so rays do not run along mesh edges.
    let jitter = 0.137 * spacing_m;
    let data: Vec<(f64, bool)> = (0..dims[0] * dims[1])
        .into_par_iter()
        .map(|k| {
            let (i, j) = (k % dims[0], k / dims[0]);
            let (x, y) = (
                lo2[0] + i as f64 * spacing_m + jitter,
                lo2[1] + j as f64 * spacing_m + jitter,
            );
            let iv = column_intervals(bvh, x, y, lo.z - 1e-3, hi.z + 1e-3);
            match iv.len() {
                0 => (f64::NAN, false),
                1 => (0.5 * (iv[0].0 + iv[0].1), false),
                _ => {
                    let longest = iv
                        .iter()
                        .max_by(|a, b| (a.1 - a.0).total_cmp(&(b.1 - b.0)))
                        .copied()
                        .unwrap_or(iv[0]);
                    (0.5 * (longest.0 + longest.1), true)
                }
            }
        })
        .collect();
    Columns {
        lo: lo2,
        spacing_m,
        dims,
        height: data.iter().map(|d| d.0).collect(),
        undercut: data.iter().map(|d| d.1).collect(),
    }
}

/// Undercut area and the deepest undercut (lateral distance to a releasing column).
pub(crate) fn undercut_stats(cols: &Columns) -> (f64, f64) {
    let cell = cols.spacing_m * cols.spacing_m;
    let area = cols.undercut.iter().filter(|&&u| u).count() as f64 * cell;
    let [nx, ny] = cols.dims;
    let releasing: Vec<(usize, usize)> = (0..nx * ny)
        .filter(|&k| !cols.undercut[k] && !cols.height[k].is_nan())
        .map(|k| (k % nx, k / nx))
        .collect();
    let mut worst = 0.0f64;
    for k in (0..nx * ny).filter(|&k| cols.undercut[k]) {
        let (i, j) = (k % nx, k / nx);
        let d2 = releasing
            .iter()
            .map(|&(a, b)| (a as f64 - i as f64).powi(2) + (b as f64 - j as f64).powi(2))
            .fold(f64::INFINITY, f64::min);
        // Distance to the releasing region's edge (half a column short of its centre).
        worst = worst.max((d2.sqrt() - 0.5) * cols.spacing_m);
    }
    (area, worst)
}

/// Fills the parting height outside the plug by diffusion from the plug's columns.
fn fill_parting(cols: &mut Columns) {
    let [nx, ny] = cols.dims;
    let fixed: Vec<bool> = cols.height.iter().map(|h| !h.is_nan()).collect();
    let known: Vec<f64> = cols
        .height
        .iter()
        .copied()
        .filter(|h| !h.is_nan())
        .collect();
    let mean = if known.is_empty() {
        0.0
    } else {
        known.iter().sum::<f64>() / known.len() as f64
    };
    for (h, f) in cols.height.iter_mut().zip(&fixed) {
        if !f {
            *h = mean;
        }
    }
    for _ in 0..400 {
        let prev = cols.height.clone();
        for j in 0..ny {
            for i in 0..nx {
                let k = i + nx * j;
                if fixed[k] {
                    continue;
                }
                let mut s = 0.0;
                let mut n = 0.0;
                for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (a, b) = (i as i64 + di, j as i64 + dj);
                    if a >= 0 && b >= 0 && (a as usize) < nx && (b as usize) < ny {
                        s += prev[a as usize + nx * b as usize];
                        n += 1.0;
                    }
                }
                cols.height[k] = s / n;
            }
        }
    }
}

/// Four pins near the block corners, on the parting surface.
fn key_positions(lo: &Vec3, hi: &Vec3, key_zone: f64, cols: &Columns) -> Vec<Vec3> {
    let inset = 0.5 * key_zone + 0.5e-3;
    [
        (lo.x + inset, lo.y + inset),
        (hi.x - inset, lo.y + inset),
        (lo.x + inset, hi.y - inset),
        (hi.x - inset, hi.y - inset),
    ]
    .iter()
    .map(|&(x, y)| Vec3::new(x, y, cols.parting_height(x, y)))
    .collect()
}

/// The faceplate: the largest set of triangles sharing (within 8°) one normal.
/// Returns its area-weighted centroid and normal.
fn sprue_site(plug: &TriangleMesh) -> (Vec3, Vec3) {
    let faces: Vec<(Vec3, f64, Vec3)> = (0..plug.triangles.len())
        .map(|t| {
            let [a, b, c] = plug.triangle_vertices(t);
            let n = (b - a).cross(&(c - a));
            let area = 0.5 * n.norm();
            (
                n.try_normalize(1e-30).unwrap_or(Vec3::z()),
                area,
                (a + b + c) / 3.0,
            )
        })
        .collect();
    let cos_tol = 8f64.to_radians().cos();
    let step = (faces.len() / 400).max(1);
    let best = (0..faces.len())
        .step_by(step)
        .map(|i| {
            let n = faces[i].0;
            let area: f64 = faces
                .iter()
                .filter(|f| f.0.dot(&n) > cos_tol)
                .map(|f| f.1)
                .sum();
            (area, n)
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|x| x.1)
        .unwrap_or(Vec3::z());
    let (mut sum, mut area) = (Vec3::zeros(), 0.0);
    for f in faces.iter().filter(|f| f.0.dot(&best) > cos_tol) {
        sum += f.2 * f.1;
        area += f.1;
    }
    (
        if area > 0.0 {
            sum / area
        } else {
            Vec3::zeros()
        },
        best,
    )
}

/// Local maxima of height along `up` (within 3 mm), away from the sprue, highest first.
fn vent_sites(plug: &TriangleMesh, up: &Vec3, sprue: &Vec3, max_vents: usize) -> Vec<Vec3> {
    let radius = 3e-3;
    let h: Vec<f64> = plug.vertices.iter().map(|v| v.dot(up)).collect();
    let sprue_h = sprue.dot(up);
    let tree = f2e_geom::KdTree::new(&plug.vertices);
    let mut maxima: Vec<(f64, Vec3)> = (0..plug.vertices.len())
        .into_par_iter()
        .filter_map(|i| {
            let v = plug.vertices[i];
            let lateral = (v - sprue) - up * (v - sprue).dot(up);
            if lateral.norm() < radius || h[i] < sprue_h - 1e-3 {
                return None;
            }
            let mut out = Vec::new();
            f2e_geom::NearestNeighbors::radius(&tree, &v, radius, &mut out);
            out.iter().all(|n| h[n.index] <= h[i]).then_some((h[i], v))
        })
        .collect();
    maxima.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut chosen: Vec<Vec3> = Vec::new();
    for (_, v) in maxima {
        if chosen.len() >= max_vents {
            break;
        }
        if chosen.iter().all(|c| (c - v).norm() > radius) {
            chosen.push(v);
        }
    }
    chosen
}

/// Median distance from A's pin side vertices to B's surface.
fn measure_key_clearance(
    a: &TriangleMesh,
    b: &TriangleMesh,
    keys: &[Vec3],
    config: &MouldConfig,
) -> f64 {
    let bvh_b = TriangleBvh::geometry_only(b);
    let r = 0.5 * config.key_diameter_m;
    let mut d: Vec<f64> = a
        .vertices
        .iter()
        .filter(|v| {
            keys.iter().any(|k| {
                let rel = *v - k;
                let radial = rel.x.hypot(rel.y);
                (radial - r).abs() < 0.5 * config.voxel_size_m
                    && rel.z > 0.3 * config.key_height_m
                    && rel.z < 0.7 * config.key_height_m
            })
        })
        .filter_map(|v| {
            bvh_b
                .closest_point(v, f64::INFINITY)
                .map(|h| h.distance_sq.sqrt())
        })
        .collect();
    d.sort_by(f64::total_cmp);
    d.get(d.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The print frames of the halves from the mould frame: A as is (outer
/// face z = lo down), B turned over about x, both on z = 0, side by side.
fn print_layout(lo: &Vec3, hi: &Vec3, gap: f64) -> (Se3, Se3) {
    let a = Se3 {
        rotation: So3::identity(),
        translation: -*lo,
    };
    let flip = So3::exp(&Vec3::new(std::f64::consts::PI, 0.0, 0.0));
    // After the flip (x, y, z) -> (x, -y, -z): B's top face (z = hi.z) goes to z = -hi.z.
    let shift = Vec3::new(-lo.x + (hi.x - lo.x) + gap, hi.y, hi.z);
    let b = Se3 {
        rotation: flip,
        translation: shift,
    };
    (a, b)
}

/// Appends `other`'s vertices and triangles to `mesh`.
fn append(mesh: &mut TriangleMesh, other: &TriangleMesh) {
    let base = mesh.vertices.len() as u32;
    mesh.vertices.extend_from_slice(&other.vertices);
    mesh.triangles
        .extend(other.triangles.iter().map(|t| t.map(|v| v + base)));
    mesh.normals = None;
}

/// The columns of `plug` rotated so that `d` is the local z axis.
fn columns_along(plug: &TriangleMesh, d: &Vec3, spacing_m: f64) -> Columns {
    let (e1, e2) = orthonormal_pair(d);
    let r = nalgebra::Matrix3::from_rows(&[e1.transpose(), e2.transpose(), d.transpose()]);
    let local = TriangleMesh::new(
        plug.vertices.iter().map(|v| r * v).collect(),
        plug.triangles.clone(),
    );
    let lb = TriangleBvh::geometry_only(&local);
    let (lo, hi) = local.bounds().unwrap_or((Vec3::zeros(), Vec3::zeros()));
    columns(&lb, &lo, &hi, spacing_m)
}

/// Undercut column count of `plug` drawn along `d` (coarse columns).
fn undercut_count(plug: &TriangleMesh, d: &Vec3, spacing_m: f64) -> usize {
    columns_along(plug, d, spacing_m)
        .undercut
        .iter()
        .filter(|&&u| u)
        .count()
}

/// The deepest undercut and its area for `plug` drawn along `d` at the
/// final column spacing.
fn undercut_fine(plug: &TriangleMesh, d: &Vec3, spacing_m: f64) -> (f64, f64) {
    let (area, depth) = undercut_stats(&columns_along(plug, d, spacing_m));
    (depth, area)
}

/// Fibonacci-hemisphere candidates (plus the principal and frame axes)
/// ranked by undercut column count on
/// coarse columns; the best few are re-ranked by the deepest undercut (then
/// its area) on the final columns and refined by tilts of 8, 4 and 2 degrees
/// on the same measure.
fn best_draw_direction(plug: &TriangleMesh, config: &MouldConfig) -> Vec3 {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let n = config.draw_candidates;
    let coarse = (config.column_spacing_m * 2.0).max(0.5e-3);
    let fine = config.column_spacing_m;
    let mut candidates: Vec<Vec3> = (0..n)
        .map(|i| {
            let z = 1.0 - (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let th = golden * i as f64;
            Vec3::new(r * th.cos(), r * th.sin(), z)
        })
        .collect();
    // The plug's principal axes and the frame's axes: the natural draws of
    // box-like parts, which a coarse hemisphere misses by up to its spacing.
    candidates.extend(principal_axes(&plug.vertices));
    candidates.extend([Vec3::x(), Vec3::y(), Vec3::z()]);
    let mut ranked: Vec<(usize, Vec3)> = candidates
        .par_iter()
        .map(|d| (undercut_count(plug, d, coarse), *d))
        .collect();
    ranked.sort_by_key(|x| x.0);
    let score = |d: &Vec3| {
        let (depth, area) = undercut_fine(plug, d, fine);
        (depth, area, *d)
    };
    let better =
        |a: &(f64, f64, Vec3), b: &(f64, f64, Vec3)| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1));
    let Some(mut best) = ranked
        .par_iter()
        .take(FINE_CANDIDATES)
        .map(|(_, d)| score(d))
        .min_by(better)
    else {
        return Vec3::z();
    };
    for step_deg in [8.0f64, 4.0, 2.0] {
        let (e1, e2) = orthonormal_pair(&best.2);
        let t = step_deg.to_radians().tan();
        let tilts: Vec<Vec3> = [e1, -e1, e2, -e2]
            .iter()
            .map(|e| (best.2 + e * t).normalize())
            .collect();
        if let Some(c) = tilts.par_iter().map(score).min_by(better)
            && better(&c, &best).is_lt()
        {
            best = c;
        }
    }
    best.2
}

/// The eigenvectors of the covariance of `points` (none for fewer than 3).
fn principal_axes(points: &[Vec3]) -> Vec<Vec3> {
    if points.len() < 3 {
        return Vec::new();
    }
    let mean = points.iter().sum::<Vec3>() / points.len() as f64;
    let cov = points
        .iter()
        .map(|p| (p - mean) * (p - mean).transpose())
        .fold(nalgebra::Matrix3::zeros(), |a, b| a + b);
    let eig = cov.symmetric_eigen();
    (0..3)
        .filter_map(|k| eig.eigenvectors.column(k).into_owned().try_normalize(1e-12))
        .collect()
}

/// Coarse-ranked draw directions re-ranked on the final columns.
const FINE_CANDIDATES: usize = 4;

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use f2e_geom::mesh_checks::check_mesh;

    /// Half A: a ball, and a box cut off from it that touches half B (the
    /// slab above z = 1.1 mm, off the samples) across the parting plane.
    /// The box goes to B: each half is one piece, and no material is lost.
    #[test]
    fn a_piece_cut_off_from_one_half_goes_to_the_other() {
        let (lo, hi) = (Vec3::repeat(-5e-3), Vec3::repeat(5e-3));
        let ball = |p: &Vec3| (p - Vec3::new(-2e-3, 0.0, -2e-3)).norm() - 2.5e-3;
        let piece = |p: &Vec3| {
            aabb(
                p,
                &Vec3::new(2e-3, -1e-3, 0.1e-3),
                &Vec3::new(4e-3, 1e-3, 1.1e-3),
            )
        };
        let slab = |p: &Vec3| {
            aabb(
                p,
                &Vec3::new(-4e-3, -4e-3, 1.1e-3),
                &Vec3::new(4e-3, 4e-3, 4.1e-3),
            )
        };
        let voxel = 0.25e-3;
        let mut a = SdfGrid::sample(&lo, &hi, voxel, 2, |p| ball(p).min(piece(p))).unwrap();
        let mut b = SdfGrid::sample(&lo, &hi, voxel, 2, slab).unwrap();
        let before = a.inside_count() + b.inside_count();
        let moved = hand_over_islands(&mut a, &mut b);
        // The box holds (2 mm x 2 mm x 1 mm) / voxel³ = 256 samples, give or take its faces.
        assert!((150..500).contains(&moved), "moved {moved}");
        assert_eq!(a.inside_count() + b.inside_count(), before);
        let (ma, mb) = (a.extract().unwrap(), b.extract().unwrap());
        let (ca, cb) = (check_mesh(&ma), check_mesh(&mb));
        assert!(ca.is_solid() && cb.is_solid());
        assert_eq!((ca.components, cb.components), (1, 1));
        let ball_m3 = 4.0 / 3.0 * std::f64::consts::PI * 2.5e-3f64.powi(3);
        assert!(
            (ca.volume_m3 - ball_m3).abs() < 0.03 * ball_m3,
            "A {}",
            ca.volume_m3
        );
        let slab_and_box = 8e-3 * 8e-3 * 3e-3 + 2e-3 * 2e-3 * 1e-3;
        assert!(
            (cb.volume_m3 - slab_and_box).abs() < 0.02 * slab_and_box,
            "B {}",
            cb.volume_m3
        );
    }

    /// A crumb of one sample in a half, touching nothing, is dropped.
    #[test]
    fn a_loose_crumb_is_dropped() {
        let (lo, hi) = (Vec3::repeat(-3e-3), Vec3::repeat(3e-3));
        let voxel = 0.25e-3;
        let mut a = SdfGrid::sample(&lo, &hi, voxel, 2, |p| p.norm() - 1.5e-3).unwrap();
        let mut b = SdfGrid::sample(&lo, &hi, voxel, 2, |p| 2.5e-3 - p.z).unwrap();
        let crumb = a
            .nearest_index(&Vec3::new(2.5e-3, 2.5e-3, -2.5e-3))
            .unwrap();
        a.values[crumb] = -1e-5;
        let before = a.inside_count();
        hand_over_islands(&mut a, &mut b);
        assert_eq!(a.inside_count(), before - 1);
        assert!(a.values[crumb] > 0.0 && b.values[crumb] > 0.0);
        assert_eq!(check_mesh(&a.extract().unwrap()).components, 1);
    }
}
