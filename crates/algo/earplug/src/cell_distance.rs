//! Banded signed distance to a marching-cubes surface, computed on the grid
//! it was extracted from.
//!
//! Marching cubes puts every triangle inside one cube of the grid, so a
//! sample at either end of a sign-changing edge (at most a voxel from the
//! surface, since the edge holds a vertex) has its closest point in one of
//! the eight cubes around it: those cubes' triangles give it its exact
//! distance. From these seeds the closest triangle is carried outward
//! ([`crate::closest_triangles`]). The sign is the grid's own (the surface
//! separates its negative samples from the others), so no pseudonormals,
//! sign votes or repair are needed.

use std::sync::atomic::{AtomicBool, Ordering};

use f2e_geom::{TriangleMesh, Vec3};
use rayon::prelude::*;

use crate::closest_triangles::{ClosestTriangles, WalkableMesh, distance_sq_to};
use crate::sdf_grid::SdfGrid;
use crate::timing::timed;

/// Samples farther than the band plus this many voxels do not pass their
/// triangle on (every sample within the band is reached through a chain of
/// samples within half a cube diagonal of its closest-point segment).
const EXPAND_MARGIN_VOXELS: f64 = 1.0;

/// Cubes per parallel task.
const CHUNK: usize = 1 << 14;

/// The signed distance to `mesh` within `band_m`, `±band_m` beyond (the
/// side from `grid`), on the samples of `grid` on the `inside` side (and
/// those at the corners of the cubes the surface crosses); the others are
/// `±band_m` too. `mesh` must be what [`SdfGrid::extract`] made of `grid`
/// (after which `grid`'s signs are the mesh's sides).
pub(crate) fn banded_distance_to_extracted(
    grid: &SdfGrid,
    mesh: &TriangleMesh,
    band_m: f64,
    inside: bool,
) -> SdfGrid {
    let walkable = WalkableMesh::new(mesh);
    let cells = CellTriangles::new(grid, &walkable.tris);
    let seeds = timed("cell distance: seeds", || seeds(grid, &walkable, &cells));
    let expand_m = band_m + EXPAND_MARGIN_VOXELS * grid.voxel_size_m;
    let closest = timed("cell distance: layers", || {
        ClosestTriangles::propagate(grid, &walkable, &seeds, expand_m, |i| {
            (grid.values[i] < 0.0) == inside
        })
    });
    let band = band_m as f32;
    let mut out = grid.clone();
    out.values
        .par_iter_mut()
        .zip(closest.distances_sq())
        .for_each(|(v, &d2)| {
            let d = if d2.is_finite() {
                (d2.sqrt() as f32).min(band)
            } else {
                band
            };
            *v = if *v < 0.0 { -d } else { d };
        });
    out
}

/// The triangles of each cube (by the cube holding their centroid), as a
/// compressed list: cube `c` holds `order[start[c]..start[c + 1]]`.
struct CellTriangles {
    cubes: [usize; 3],
    start: Vec<u32>,
    order: Vec<u32>,
}

impl CellTriangles {
    fn new(grid: &SdfGrid, tris: &[[Vec3; 3]]) -> Self {
        let cubes = grid.dims.map(|n| n.saturating_sub(1).max(1));
        let h = grid.voxel_size_m;
        let cube_of = |t: &[Vec3; 3]| {
            let c = ((t[0] + t[1] + t[2]) / 3.0 - grid.origin) / h;
            let k = [0, 1, 2].map(|a| (c[a].floor().max(0.0) as usize).min(cubes[a] - 1));
            k[0] + cubes[0] * (k[1] + cubes[1] * k[2])
        };
        let of: Vec<u32> = tris.par_iter().map(|t| cube_of(t) as u32).collect();
        let mut start = vec![0u32; cubes[0] * cubes[1] * cubes[2] + 1];
        for &c in &of {
            start[c as usize + 1] += 1;
        }
        for c in 1..start.len() {
            start[c] += start[c - 1];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; tris.len()];
        for (t, &c) in of.iter().enumerate() {
            order[fill[c as usize] as usize] = t as u32;
            fill[c as usize] += 1;
        }
        Self {
            cubes,
            start,
            order,
        }
    }

    /// The cubes holding triangles, ascending.
    fn occupied(&self) -> Vec<usize> {
        (0..self.start.len() - 1)
            .into_par_iter()
            .filter(|&c| self.start[c + 1] > self.start[c])
            .collect()
    }

    /// The triangles of cube `(x, y, z)`, or none past the grid.
    fn of(&self, x: i64, y: i64, z: i64) -> &[u32] {
        let [cx, cy, cz] = self.cubes.map(|n| n as i64);
        if x < 0 || y < 0 || z < 0 || x >= cx || y >= cy || z >= cz {
            return &[];
        }
        let c = (x + cx * (y + cy * z)) as usize;
        &self.order[self.start[c] as usize..self.start[c + 1] as usize]
    }
}

/// Every corner of a cube holding triangles, measured against the
/// triangles of the eight cubes around it: `(sample, triangle, squared
/// distance)`, ascending.
fn seeds(grid: &SdfGrid, mesh: &WalkableMesh, cells: &CellTriangles) -> Vec<(usize, u32, f64)> {
    let tris = &mesh.tris;
    let [nx, ny, _] = grid.dims;
    let n = grid.values.len();
    let claimed: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
    let [cx, cy, _] = cells.cubes;
    let mut corners: Vec<usize> = cells
        .occupied()
        .par_chunks(CHUNK)
        .flat_map_iter(|chunk| {
            let mut out = Vec::new();
            for &c in chunk {
                let (x, y, z) = (c % cx, (c / cx) % cy, c / (cx * cy));
                for corner in 0..8 {
                    let i = (x + (corner & 1))
                        + nx * ((y + ((corner >> 1) & 1)) + ny * (z + ((corner >> 2) & 1)));
                    if !claimed[i].swap(true, Ordering::Relaxed) {
                        out.push(i);
                    }
                }
            }
            out
        })
        .collect();
    corners.par_sort_unstable();
    corners
        .par_iter()
        .map(|&i| {
            let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
            let p = grid.position(x, y, z);
            let (x, y, z) = (x as i64, y as i64, z as i64);
            let mut best = (f64::INFINITY, u32::MAX);
            for dz in [-1, 0] {
                for dy in [-1, 0] {
                    for dx in [-1, 0] {
                        for &t in cells.of(x + dx, y + dy, z + dz) {
                            let d2 = distance_sq_to(&p, &tris[t as usize]);
                            if d2 < best.0 || (d2 == best.0 && t < best.1) {
                                best = (d2, t);
                            }
                        }
                    }
                }
            }
            // Only degenerate triangles (no distance) around: no seed.
            (best.1 != u32::MAX).then(|| {
                let (t, d2) = mesh.walk(&p, best.1, best.0, true);
                (i, t, d2)
            })
        })
        .flatten()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::TriangleBvh;
    use crate::mould_core::banded_distance_on;

    /// Largest |grid - hierarchy| distance by bin of a voxel of distance,
    /// over a sampled shape (each side measured by its own pass).
    fn errors(f: impl Fn(&Vec3) -> f64 + Sync, lo: f64, hi: f64, h: f64, band: f64) -> Vec<f32> {
        let mut g = SdfGrid::sample(&Vec3::repeat(lo), &Vec3::repeat(hi), h, 8, f).unwrap();
        let mesh = g.extract().unwrap();
        let exact = banded_distance_on(&TriangleBvh::new(&mesh), &g, band);
        let mut bins = vec![0f32; (band / h).ceil() as usize + 1];
        let inside = banded_distance_to_extracted(&g, &mesh, band, true);
        let outside = banded_distance_to_extracted(&g, &mesh, band, false);
        for (a, b) in inside
            .values
            .iter()
            .zip(&outside.values)
            .zip(&exact.values)
            .map(|((i, o), b)| (if *b < 0.0 { i } else { o }, b))
        {
            let k = ((b.abs() as f64 / h) as usize).min(bins.len() - 1);
            bins[k] = bins[k].max((a - b).abs());
        }
        bins
    }

    /// Against the triangle hierarchy's distances to the same mesh, on
    /// either side: within a hundredth of a voxel everywhere in the band.
    #[test]
    fn sphere_and_box_distances_match_the_mesh() {
        let h = 0.2e-3;
        let e = errors(|p| p.norm() - 3e-3, -3e-3, 3e-3, h, 1e-3);
        eprintln!("sphere {e:?}");
        assert!(e.iter().all(|&x| x < 0.01 * h as f32), "sphere {e:?}");
        let e = errors(
            |p| crate::primitives::aabb(p, &Vec3::repeat(-2e-3), &Vec3::new(2e-3, 1e-3, 2.5e-3)),
            -2.5e-3,
            2.5e-3,
            h,
            1e-3,
        );
        eprintln!("box {e:?}");
        assert!(e.iter().all(|&x| x < 0.01 * h as f32), "box {e:?}");
    }
}
