//! Morphological opening of a closed solid: the union of all balls of a
//! radius that fit inside it.
//!
//! Erode by `r` (the solid's distance field shifted by `r`), keep the main
//! piece, then dilate by `r` (the eroded piece's distance field shifted back).
//! Fins, feather edges and necks thinner than `2 r` go, and convex edges are
//! rounded to `r`; everywhere else the surface stays. The result lies inside
//! the solid (up to the grid's sampling error), so it never reaches anywhere
//! the solid did not: the earplug opened cannot cut deeper into the skin.
//!
//! [`opened_field`] works on the grid the solid is sampled on: both distances
//! are to marching-cubes surfaces of that grid, measured from their own
//! cubes and carried over the band by [`crate::cell_distance`] (no triangle
//! hierarchy, no sign repair; matches the hierarchy's distances to a few
//! micrometres, see the tests). [`open_solid`] opens a mesh: its distance
//! comes from the hierarchy, the core's from the grid.

use f2e_geom::{TriangleMesh, Vec3};
use rayon::prelude::*;

use crate::bvh::TriangleBvh;
use crate::cell_distance::banded_distance_to_extracted;
use crate::error::EarplugError;
use crate::mould_core::banded_distance_grid;
use crate::sdf_grid::SdfGrid;
use crate::timing::timed;

/// Distances are exact this many voxels beyond the radius.
const BAND_VOXELS: f64 = 3.0;

/// The opening is computed on the samples within the band plus this many
/// voxels of the solid's inside samples.
const CROP_MARGIN_VOXELS: usize = 3;

/// The solid of `grid` (its negative samples, the surface [`SdfGrid::extract`]
/// makes of it) opened with balls of `radius_m`: the distance field of the
/// opened solid, exact within a band around it, on the samples of `grid`.
/// Keeps the eroded piece holding the deepest interior point.
///
/// The distances to the solid's surface and to the eroded core's are
/// measured on the grid itself ([`crate::cell_distance`]).
pub fn opened_field(grid: &SdfGrid, radius_m: f64) -> Result<SdfGrid, EarplugError> {
    let band_m = radius_m + BAND_VOXELS * grid.voxel_size_m;
    // Everything happens within the band of the solid: the work is done on
    // the part of the grid around it, and the samples beyond are outside
    // by the band.
    let (lo, hi) =
        inside_bounds(grid).ok_or_else(|| EarplugError::EmptySolid("nothing to open".into()))?;
    let margin = (band_m / grid.voxel_size_m).ceil() as usize + CROP_MARGIN_VOXELS;
    let (offset, dims) = grid.index_box(&lo, &hi, margin);
    let mut part = grid.crop(offset, dims);
    let solid = timed("opening: solid extract", || part.extract())?;
    // Only the inside distances matter (the core is where they exceed the
    // radius); outside, the side is enough.
    let distance = timed("opening: solid distance", || {
        banded_distance_to_extracted(&part, &solid, band_m, true)
    });
    let opened = opened_from_distance(distance, radius_m, band_m)?;
    let mut out = grid.clone();
    out.values.fill((band_m - radius_m) as f32);
    opened.paste_into(&mut out, offset);
    Ok(out)
}

/// The opening from `distance`, the solid's signed distance (exact inside
/// within `band_m`, the side elsewhere) on a grid holding the solid and its
/// band: eroded, its main piece kept, dilated. Outside the eroded core the
/// result is exact within the band; inside it, deeper than a voxel, it is
/// `-band_m - radius_m` (only its side matters there: the core lies a
/// radius inside the solid).
fn opened_from_distance(
    distance: SdfGrid,
    radius_m: f64,
    band_m: f64,
) -> Result<SdfGrid, EarplugError> {
    let mut eroded = distance.map(|_, v| v as f64 + radius_m);
    // The main piece is the largest: inside the band the eroded field is
    // clamped, so its "deepest" sample is the first of many equal ones and
    // may lie in a thin rim that the erosion cut off from the bowl (a
    // 1423 mm³ rim kept of a 3240 mm³ plug on one reconstructed ear).
    if timed("opening: keep", || eroded.keep_largest_component()) == 0 {
        return Err(EarplugError::EmptySolid(format!(
            "the solid is nowhere thicker than {} mm",
            2e3 * radius_m
        )));
    }
    let core = timed("opening: core extract", || eroded.extract())?;
    let opened = timed("opening: core distance", || {
        banded_distance_to_extracted(&eroded, &core, band_m, false)
    });
    Ok(opened.map(|_, v| v as f64 - radius_m))
}

/// The bounds of the inside (negative) samples of `grid`, if any.
fn inside_bounds(grid: &SdfGrid) -> Option<(Vec3, Vec3)> {
    let [nx, ny, _] = grid.dims;
    let plane = nx * ny;
    let (lo, hi) = grid
        .values
        .par_chunks(plane)
        .enumerate()
        .map(|(z, slab)| {
            let mut lo = [usize::MAX; 3];
            let mut hi = [0usize; 3];
            for (k, _) in slab.iter().enumerate().filter(|(_, v)| **v < 0.0) {
                let c = [k % nx, k / nx, z];
                for a in 0..3 {
                    lo[a] = lo[a].min(c[a]);
                    hi[a] = hi[a].max(c[a]);
                }
            }
            (lo, hi)
        })
        .reduce(
            || ([usize::MAX; 3], [0usize; 3]),
            |(l1, h1), (l2, h2)| {
                (
                    [0, 1, 2].map(|a| l1[a].min(l2[a])),
                    [0, 1, 2].map(|a| h1[a].max(h2[a])),
                )
            },
        );
    (lo[0] != usize::MAX).then(|| {
        (
            grid.position(lo[0], lo[1], lo[2]),
            grid.position(hi[0], hi[1], hi[2]),
        )
    })
}

/// Opens the closed, outward `mesh` with balls of `radius_m` on a grid of
/// `voxel_m` around it (see [`opened_field`]): the mesh is sampled (exact
/// distance near it by the triangle hierarchy, the side beyond), opened
/// and extracted.
pub fn open_solid(
    mesh: &TriangleMesh,
    radius_m: f64,
    voxel_m: f64,
) -> Result<TriangleMesh, EarplugError> {
    let (lo, hi) = mesh
        .bounds()
        .ok_or_else(|| EarplugError::EmptySolid("nothing to open".into()))?;
    let band_m = radius_m + BAND_VOXELS * voxel_m;
    let distance = banded_distance_grid(&TriangleBvh::new(mesh), &lo, &hi, voxel_m, band_m)?;
    opened_from_distance(distance, radius_m, band_m)?.extract()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mould_core::banded_distance_on;
    use crate::primitives::{aabb, capsule};

    /// The opening as it was first built, the oracle: the distances to the
    /// solid's and the core's meshes by the triangle hierarchy (pseudonormal
    /// signs and sign repair), on every sample of the band.
    fn mesh_distance_opened_field(grid: &SdfGrid, radius_m: f64) -> SdfGrid {
        let band_m = radius_m + BAND_VOXELS * grid.voxel_size_m;
        let mut grid = grid.clone();
        let raw = grid.extract().unwrap();
        let solid = banded_distance_on(&TriangleBvh::new(&raw), &grid, band_m);
        let mut eroded = solid.map(|_, v| v as f64 + radius_m);
        eroded.keep_largest_component();
        let core = eroded.extract().unwrap();
        banded_distance_on(&TriangleBvh::new(&core), &eroded, band_m)
            .map(|_, v| v as f64 - radius_m)
    }

    /// A block with a fin, a ball on a thin neck and a bore, at the plug's
    /// voxel and radius: the grid opening matches the mesh-distance one
    /// (same sides everywhere, distances within a small fraction of a voxel
    /// around the opened surface).
    #[test]
    fn matches_the_mesh_distance_opening() {
        let (h, r) = (0.2e-3, 0.4e-3);
        let block = |p: &Vec3| aabb(p, &Vec3::repeat(-3e-3), &Vec3::new(3e-3, 3e-3, 2e-3));
        let fin = |p: &Vec3| {
            aabb(
                p,
                &Vec3::new(2e-3, -0.25e-3, -2e-3),
                &Vec3::new(5.5e-3, 0.25e-3, 1.5e-3),
            )
        };
        let ball = |p: &Vec3| (p - Vec3::new(-1e-3, 0.0, 5.2e-3)).norm() - 1.5e-3;
        let neck = |p: &Vec3| {
            capsule(
                p,
                &Vec3::new(-1e-3, 0.0, 1.5e-3),
                &Vec3::new(-1e-3, 0.0, 4e-3),
                0.35e-3,
            )
        };
        let bore = |p: &Vec3| {
            capsule(
                p,
                &Vec3::new(1e-3, 1e-3, -4e-3),
                &Vec3::new(1e-3, 1e-3, 4e-3),
                0.5e-3,
            )
        };
        let f = |p: &Vec3| block(p).min(fin(p)).min(ball(p)).min(neck(p)).max(-bore(p));
        let grid =
            SdfGrid::sample(&Vec3::repeat(-4e-3), &Vec3::new(6e-3, 4e-3, 7e-3), h, 8, f).unwrap();
        let fast = opened_field(&grid, r).unwrap();
        let oracle = mesh_distance_opened_field(&grid, r);
        let (mut worst, mut near) = (0f32, 0);
        for (a, b) in fast.values.iter().zip(&oracle.values) {
            if b.abs() > 0.05 * h as f32 {
                assert_eq!(a < &0.0, b < &0.0, "sides differ: {a} vs {b}");
            }
            if b.abs() < h as f32 {
                near += 1;
                worst = worst.max((a - b).abs());
            }
        }
        eprintln!(
            "{near} samples within a voxel of the opened surface: largest difference {worst} m"
        );
        assert!(near > 1000);
        assert!(worst < 0.05 * h as f32, "largest difference {worst} m");
        // The fin and the neck are gone, the bore stays open.
        let mut fast = fast;
        let opened = fast.extract().unwrap();
        let (_, hi) = opened.bounds().unwrap();
        assert!(hi.x < 3.5e-3, "fin left: {hi:?}");
        assert_eq!(f2e_geom::mesh_checks::check_mesh(&opened).components, 1);
        let bore_axis = grid.nearest_index(&Vec3::new(1e-3, 1e-3, 0.0)).unwrap();
        assert!(fast.values[bore_axis] > 0.0);
    }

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
