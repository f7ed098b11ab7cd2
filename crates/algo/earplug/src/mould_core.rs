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

use crate::bvh::TriangleBvh;
use crate::earplug::VentBore;
use crate::error::EarplugError;
use crate::primitives::{capped_cylinder, capsule};
use crate::sdf_grid::SdfGrid;
use crate::sign_repair::repair_signs;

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
    let mut grid = layout.map(|p, _| bvh.signed_distance(p, band_m).unwrap_or(f64::INFINITY));
    let repair = repair_signs(&mut grid.values, grid.dims, 0.5 * grid.voxel_size_m, band_m);
    let [nx, ny, _] = grid.dims;
    for &i in &repair.unresolved {
        let p = grid.position(i % nx, (i / nx) % ny, i / (nx * ny));
        let side = bvh.signed_distance(&p, f64::INFINITY).unwrap_or(band_m);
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
    let mut filled = plug_sd.map(|p, v| {
        let v = v as f64;
        v.min(pins(p).max(v - reach_m))
    });
    let mut cast = plug_sd.map(|p, v| (v as f64).max(-pins(p)));
    let filled = filled.extract()?;
    let cast = cast.extract()?;
    let pins_in_cavity = filled.signed_volume_m3() - cast.signed_volume_m3();
    Ok((filled, pins_in_cavity))
}
