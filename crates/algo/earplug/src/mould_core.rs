//! Core pins: straight rods laid in the mould that form a bore in the cast,
//! such as the earplug's vent.
//!
//! A bore through the plug is an undercut for every draw direction (the mould
//! material inside it would be locked in the cast). Casting practice forms it
//! with a removable core instead: the mould cavity is the plug with the bore
//! filled, each half carries a half-channel for every pin, the pins are laid
//! in before the halves close, and they are pulled out along their axes
//! before the halves open. The plug's bent vent (tip to canal entrance,
//! entrance to faceplate) takes two pins that meet at the bend
//! ([`MouldCore::for_vent`]).

use f2e_geom::{TriangleMesh, Vec3};
use rayon::prelude::*;

use crate::bvh::TriangleBvh;
use crate::earplug::VentBore;
use crate::error::EarplugError;
use crate::primitives::{capped_cylinder, capsule};
use crate::sdf_grid::SdfGrid;
use crate::sign_repair::repair_signs;
use crate::timing::timed;

/// A straight core pin: it fills the capsule `inner`–`outer` and continues
/// past `outer` out of the mould block (the way it is pulled out).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MouldCore {
    /// The pin's tip inside the cast (e.g. the vent's bend), m.
    pub inner: Vec3,
    /// Where it leaves the cast; the pin runs on in this direction, m.
    pub outer: Vec3,
    /// Pin radius (the bore's), m.
    pub radius_m: f64,
}

impl MouldCore {
    /// The two pins of a vent bore: from the bend out through the canal tip,
    /// and from the bend out through the faceplate.
    pub fn for_vent(vent: &VentBore) -> [MouldCore; 2] {
        let [tip, bend, face] = vent.path;
        [tip, face].map(|outer| MouldCore {
            inner: bend,
            outer,
            radius_m: vent.radius_m,
        })
    }

    /// Checks the pin is finite, non-degenerate, with a positive radius.
    pub fn validate(&self) -> Result<(), EarplugError> {
        let finite = self
            .inner
            .iter()
            .chain(self.outer.iter())
            .all(|x| x.is_finite());
        if !finite || (self.outer - self.inner).norm() <= 0.0 {
            return Err(EarplugError::InvalidConfig(
                "a core pin needs two distinct finite end points".into(),
            ));
        }
        if !(self.radius_m.is_finite() && self.radius_m > 0.0 && self.radius_m < 0.01) {
            return Err(EarplugError::InvalidConfig(format!(
                "core pin radius {} m must be in (0, 10 mm)",
                self.radius_m
            )));
        }
        Ok(())
    }

    /// Distance to the pin extended `reach_m` past `outer` (inside negative).
    pub(crate) fn channel_distance(&self, p: &Vec3, reach_m: f64) -> f64 {
        let dir = (self.outer - self.inner).normalize();
        capped_cylinder(p, &self.inner, &(self.outer + dir * reach_m), self.radius_m).min(capsule(
            p,
            &self.inner,
            &self.inner,
            self.radius_m,
        ))
    }
}

/// Exact distance within `band_m` of `bvh`'s closed surface, beyond it only
/// the side (sign repair; the unresolved ones measured exactly).
pub(crate) fn banded_distance_grid(
    bvh: &TriangleBvh,
    lo: &Vec3,
    hi: &Vec3,
    voxel_m: f64,
    band_m: f64,
) -> Result<SdfGrid, EarplugError> {
    let layout = SdfGrid::sample(lo, hi, voxel_m, 2, |_| 0.0)?;
    Ok(banded_distance_on(bvh, &layout, band_m))
}

/// [`banded_distance_grid`] on the sample layout of `layout`.
pub(crate) fn banded_distance_on(bvh: &TriangleBvh, layout: &SdfGrid, band_m: f64) -> SdfGrid {
    // Only samples near a triangle's box can be within the band; the rest
    // are beyond it without a query. Along a row, the previous sample's
    // closest point bounds the next query.
    let mut near = layout.clone();
    near.values = timed("banded: mask", || {
        near_samples(layout, bvh.triangles(), band_m)
    })
    .into_iter()
    .map(|n| if n { 1.0 } else { 0.0 })
    .collect();
    let t0 = std::time::Instant::now();
    let mut grid = near.map_rows(
        || None::<Vec3>,
        |_, p, near, known| {
            if near == 0.0 {
                return f64::INFINITY;
            }
            match bvh.closest_point_near(p, band_m, known.as_ref()) {
                Some(hit) => {
                    *known = Some(hit.point);
                    bvh.signed_distance_of(p, &hit)
                }
                None => f64::INFINITY,
            }
        },
    );
    tracing::debug!(
        elapsed_ms = t0.elapsed().as_secs_f64() * 1e3,
        near = near.values.iter().filter(|v| **v > 0.0).count(),
        "banded: queries"
    );
    let repair = timed("banded: repair", || {
        repair_signs(&mut grid.values, grid.dims, 0.5 * grid.voxel_size_m, band_m)
    });
    tracing::debug!(unresolved = repair.unresolved.len(), "banded");
    let [nx, ny, _] = grid.dims;
    let mut unresolved = repair.unresolved;
    unresolved.sort_unstable();
    let sides: Vec<f64> = unresolved
        .par_iter()
        .map_init(
            || None::<Vec3>,
            |known, &i| {
                let p = grid.position(i % nx, (i / nx) % ny, i / (nx * ny));
                match bvh.closest_point_near(&p, f64::INFINITY, known.as_ref()) {
                    Some(hit) => {
                        *known = Some(hit.point);
                        bvh.signed_distance_of(&p, &hit)
                    }
                    None => band_m,
                }
            },
        )
        .collect();
    for (&i, side) in unresolved.iter().zip(sides) {
        grid.values[i] = band_m.copysign(side) as f32;
    }
    grid
}

/// The cavity the mould is built around: `plug` with the pins' bores filled,
/// and the volume of the pins inside it (the cavity minus that is what is
/// cast), m³.
pub(crate) fn fill_cores(
    plug: &TriangleMesh,
    cores: &[MouldCore],
    voxel_m: f64,
) -> Result<(TriangleMesh, f64), EarplugError> {
    let (mut lo, mut hi) = plug
        .bounds()
        .ok_or_else(|| EarplugError::InvalidMesh("empty plug".into()))?;
    for c in cores {
        for p in [c.inner, c.outer] {
            lo = lo.inf(&(p - Vec3::repeat(c.radius_m)));
            hi = hi.sup(&(p + Vec3::repeat(c.radius_m)));
        }
    }
    let bvh = TriangleBvh::new(plug);
    let band_m = 3.0 * voxel_m;
    let plug_sd = banded_distance_grid(&bvh, &lo, &hi, voxel_m, band_m)?;
    let pins = |p: &Vec3| {
        cores
            .iter()
            .map(|c| capsule(p, &c.inner, &c.outer, c.radius_m))
            .fold(f64::INFINITY, f64::min)
    };
    // Only the bore is filled, not the pins' stubs outside the plug: a bore
    // point is within the bore radius of the plug's wall.
    let reach_m = cores.iter().map(|c| c.radius_m).fold(0.0, f64::max) + voxel_m;
    let (filled, cast) = rayon::join(
        || {
            plug_sd
                .map(|p, v| {
                    let v = v as f64;
                    v.min(pins(p).max(v - reach_m))
                })
                .extract()
        },
        || plug_sd.map(|p, v| (v as f64).max(-pins(p))).extract(),
    );
    let (filled, cast) = (filled?, cast?);
    let pins_in_cavity = filled.signed_volume_m3() - cast.signed_volume_m3();
    Ok((filled, pins_in_cavity))
}

/// Per sample of `layout`, whether it may lie within `band_m` of a triangle:
/// the samples in each triangle's bounding box grown by more than the band
/// (every other sample is farther than the band from every triangle).
pub(crate) fn near_samples(layout: &SdfGrid, tris: &[[Vec3; 3]], band_m: f64) -> Vec<bool> {
    let dims = layout.dims;
    let h = layout.voxel_size_m;
    let mut mark = vec![false; dims[0] * dims[1] * dims[2]];
    let last = dims.map(|n| n as i64 - 1);
    // One sample more than the band, for rounding.
    let k = (band_m / h).ceil().max(0.0) as usize + 1;
    let reach = k as i64 + 1;
    for tri in tris {
        let lo = tri[0].inf(&tri[1]).inf(&tri[2]);
        let hi = tri[0].sup(&tri[1]).sup(&tri[2]);
        let a = [0, 1, 2].map(|j| ((lo[j] - layout.origin[j]) / h).floor());
        let b = [0, 1, 2].map(|j| ((hi[j] - layout.origin[j]) / h).ceil());
        // Triangles beyond the band of the whole grid mark nothing.
        if (0..3).any(|j| !(b[j] >= -(reach as f64) && a[j] <= (last[j] + reach) as f64)) {
            continue;
        }
        let a = a.map(|v| v as i64);
        let b = b.map(|v| v as i64);
        let a = [0, 1, 2].map(|j| a[j].clamp(0, last[j]));
        let b = [0, 1, 2].map(|j| b[j].clamp(0, last[j]));
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                let row = dims[0] * (y as usize + dims[1] * z as usize);
                for x in a[0]..=b[0] {
                    mark[row + x as usize] = true;
                }
            }
        }
    }
    dilate(&mut mark, dims, k);
    mark
}

/// Grows `mask` (`x + nx * (y + ny * z)`) by `k` samples along each axis.
fn dilate(mask: &mut [bool], dims: [usize; 3], k: usize) {
    let [nx, ny, _] = dims;
    mask.par_chunks_mut(nx)
        .for_each(|row| dilate_lines(row, 1, k));
    mask.par_chunks_mut(nx * ny)
        .for_each(|slab| dilate_lines(slab, nx, k));
    dilate_lines(mask, nx * ny, k);
}

/// Grows `v` (lines `v[j * width + i]` over `j`, one per `i`) by `k` along `j`.
fn dilate_lines(v: &mut [bool], width: usize, k: usize) {
    let count = v.len() / width;
    let src = v.to_vec();
    let mut seen: Vec<Option<usize>> = vec![None; width];
    for j in 0..count {
        for i in 0..width {
            if src[j * width + i] {
                seen[i] = Some(j);
            }
            if seen[i].is_some_and(|s| j - s <= k) {
                v[j * width + i] = true;
            }
        }
    }
    seen.fill(None);
    for j in (0..count).rev() {
        for i in 0..width {
            if src[j * width + i] {
                seen[i] = Some(j);
            }
            if seen[i].is_some_and(|s| s - j <= k) {
                v[j * width + i] = true;
            }
        }
    }
}
