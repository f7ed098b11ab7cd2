//! Morphological opening of a closed solid: the union of all balls of a
//! radius that fit inside it.
//!
//! Erode by `r` (the solid's distance field shifted by `r`), keep the main
//! piece, then dilate by `r` (the eroded piece's distance field shifted back).
//! Fins, feather edges and necks thinner than `2 r` go, and convex edges are
//! rounded to `r`; everywhere else the surface stays. The result lies inside
//! the solid (up to the grid's sampling error), so it never reaches anywhere
//! the solid did not: the earplug opened cannot cut deeper into the skin.

use f2e_geom::{TriangleMesh, Vec3};

use crate::bvh::TriangleBvh;
use crate::error::EarplugError;
use crate::mould_core::banded_distance_on;
use crate::sdf_grid::SdfGrid;
use crate::timing::timed;

/// Distances are exact this many voxels beyond the radius.
const BAND_VOXELS: f64 = 3.0;

/// The opening is computed on the layout's samples within the band plus
/// this many voxels of the mesh's bounding box.
const CROP_MARGIN_VOXELS: usize = 3;

/// The distance field of `mesh` (closed, outward) opened with balls of
/// `radius_m`, sampled on the layout of `layout`. Keeps the eroded piece
/// holding the deepest interior point.
pub fn opened_field(
    mesh: &TriangleMesh,
    radius_m: f64,
    layout: &SdfGrid,
) -> Result<SdfGrid, EarplugError> {
    let band_m = radius_m + BAND_VOXELS * layout.voxel_size_m;
    // Everything happens within the band of the mesh: the work is done on
    // the part of the layout around it, and the samples beyond are outside
    // by the band (as the sign repair would find them).
    let (lo, hi) = mesh
        .bounds()
        .ok_or_else(|| EarplugError::EmptySolid("nothing to open".into()))?;
    let margin = (band_m / layout.voxel_size_m).ceil() as usize + CROP_MARGIN_VOXELS;
    let (offset, dims) = layout.index_box(&lo, &hi, margin);
    let part = layout.crop(offset, dims);
    let opened = opened_part(mesh, radius_m, band_m, &part)?;
    let mut out = layout.clone();
    out.values.fill((band_m - radius_m) as f32);
    opened.paste_into(&mut out, offset);
    Ok(out)
}

/// [`opened_field`] on `layout`, which holds the mesh and its band.
fn opened_part(
    mesh: &TriangleMesh,
    radius_m: f64,
    band_m: f64,
    layout: &SdfGrid,
) -> Result<SdfGrid, EarplugError> {
    let solid = timed("opening: solid distance", || {
        banded_distance_on(&TriangleBvh::new(mesh), layout, band_m)
    });
    let mut eroded = solid.map(|_, v| v as f64 + radius_m);
    let (deepest, value) = eroded
        .values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, v)| (i, *v))
        .ok_or_else(|| EarplugError::EmptySolid("empty grid".into()))?;
    if value >= 0.0 {
        return Err(EarplugError::EmptySolid(format!(
            "the solid is nowhere thicker than {} mm",
            2e3 * radius_m
        )));
    }
    let [nx, ny, _] = eroded.dims;
    let seed: Vec3 = eroded.position(deepest % nx, (deepest / nx) % ny, deepest / (nx * ny));
    timed("opening: keep", || eroded.keep_component(&seed));
    let core = timed("opening: core extract", || eroded.extract())?;
    let opened = timed("opening: core distance", || {
        banded_distance_on(&TriangleBvh::new(&core), layout, band_m)
    });
    Ok(opened.map(|_, v| v as f64 - radius_m))
}

/// Opens the closed, outward `mesh` with balls of `radius_m` on a grid of
/// `voxel_m` around it (see [`opened_field`]).
pub fn open_solid(
    mesh: &TriangleMesh,
    radius_m: f64,
    voxel_m: f64,
) -> Result<TriangleMesh, EarplugError> {
    let (lo, hi) = mesh
        .bounds()
        .ok_or_else(|| EarplugError::EmptySolid("nothing to open".into()))?;
    let layout = SdfGrid::sample(&lo, &hi, voxel_m, 2, |_| 0.0)?;
    opened_field(mesh, radius_m, &layout)?.extract()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives::aabb;

    /// A 6 mm cube with a 0.4 mm fin: opening with 0.5 mm balls removes the
    /// fin, keeps the cube's faces, and never grows the solid.
    #[test]
    fn fins_go_faces_stay() {
        let cube = |p: &Vec3| aabb(p, &Vec3::repeat(-3e-3), &Vec3::repeat(3e-3));
        let fin = |p: &Vec3| {
            aabb(
                p,
                &Vec3::new(2e-3, -0.2e-3, -2e-3),
                &Vec3::new(6e-3, 0.2e-3, 2e-3),
            )
        };
        let f = |p: &Vec3| cube(p).min(fin(p));
        let mut g =
            SdfGrid::sample(&Vec3::repeat(-4e-3), &Vec3::repeat(7e-3), 0.1e-3, 2, f).unwrap();
        let solid = g.extract().unwrap();
        let opened = open_solid(&solid, 0.5e-3, 0.1e-3).unwrap();
        let (lo, hi) = opened.bounds().unwrap();
        // The fin (out to x = 6 mm) is gone; the cube's faces are still at ±3 mm.
        assert!(hi.x < 3.05e-3, "fin left: hi {hi:?}");
        assert!(
            lo.x < -2.95e-3 && hi.y > 2.95e-3 && lo.z < -2.95e-3,
            "{lo:?} {hi:?}"
        );
        // Inside the original everywhere (up to a fraction of a voxel).
        for v in &opened.vertices {
            assert!(f(v) < 0.03e-3, "vertex {v:?} outside the solid by {}", f(v));
        }
        let checks = f2e_geom::mesh_checks::check_mesh(&opened);
        assert!(checks.is_solid() && checks.components == 1);
        // A cube opened by r loses its edges and corners: 12 edges of (1 - π/4) r² ...
        let v = checks.volume_m3;
        let expected = 216e-9 - 12.0 * (1.0 - std::f64::consts::FRAC_PI_4) * 0.25e-6 * 6e-3;
        assert!(
            (v - expected).abs() < 0.01 * expected,
            "volume {v} vs {expected}"
        );
    }
}
