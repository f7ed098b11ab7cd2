//! Closest triangles carried outward from seed samples over a grid.
//!
//! Each new 26-connected layer of samples starts from the nearest of its
//! measured neighbours' triangles (closest-point propagation: Mauch, "A fast
//! algorithm for computing the closest point and distance transform", 2000)
//! and walks the mesh from there: while the closest point on the current
//! triangle lies on an edge or a corner, the triangles around that feature
//! are tried and the nearest taken. Neighbouring samples' closest points are
//! close on the surface but, with triangles smaller than the voxel, rarely
//! on the same triangle; the walk finds the one the sample's own closest
//! point lies on (a local minimum of the distance over the surface, the
//! global one unless the sample is near the medial axis, where the
//! neighbours' starts reach the other sheets).
//!
//! The layers are computed from the previous ones only (Jacobi order), in
//! parallel and with the same answer however the work is split.

use std::sync::atomic::{AtomicBool, Ordering};

use f2e_geom::{TriangleMesh, Vec3};
use rayon::prelude::*;

use crate::closest_point_triangle::{TriangleFeature, closest_point_triangle};
use crate::sdf_grid::SdfGrid;

/// No triangle assigned.
const NONE: u32 = u32::MAX;

/// Samples per parallel task.
const CHUNK: usize = 1 << 14;

/// Settling stops after this many rounds.
const MAX_SETTLE_ROUNDS: usize = 16;

/// A walk over the mesh stops after this many moves.
const MAX_WALK_STEPS: usize = 64;

/// A triangle mesh with, per vertex, the triangles around it.
pub(crate) struct WalkableMesh {
    /// Corner positions per triangle.
    pub(crate) tris: Vec<[Vec3; 3]>,
    indices: Vec<[u32; 3]>,
    /// Vertex `v`'s triangles are `ring[ring_start[v]..ring_start[v + 1]]`.
    ring_start: Vec<u32>,
    ring: Vec<u32>,
}

impl WalkableMesh {
    pub(crate) fn new(mesh: &TriangleMesh) -> Self {
        let tris: Vec<[Vec3; 3]> = (0..mesh.triangles.len())
            .map(|t| mesh.triangle_vertices(t))
            .collect();
        let mut ring_start = vec![0u32; mesh.vertices.len() + 1];
        for idx in &mesh.triangles {
            for &v in idx {
                ring_start[v as usize + 1] += 1;
            }
        }
        for v in 1..ring_start.len() {
            ring_start[v] += ring_start[v - 1];
        }
        let mut fill = ring_start.clone();
        let mut ring = vec![0u32; 3 * mesh.triangles.len()];
        for (t, idx) in mesh.triangles.iter().enumerate() {
            for &v in idx {
                ring[fill[v as usize] as usize] = t as u32;
                fill[v as usize] += 1;
            }
        }
        Self {
            tris,
            indices: mesh.triangles.clone(),
            ring_start,
            ring,
        }
    }

    fn around(&self, v: u32) -> &[u32] {
        &self.ring[self.ring_start[v as usize] as usize..self.ring_start[v as usize + 1] as usize]
    }

    /// From triangle `t` at squared distance `d2` from `p`, moves to the
    /// nearest triangle around a corner of the current one while that is
    /// nearer (ties keep the current triangle, so the walk ends). With
    /// `whole_ring` false only the corners of the feature `p` is closest to
    /// are looked around, and a face ends the walk (the cheap first pass).
    pub(crate) fn walk(&self, p: &Vec3, mut t: u32, mut d2: f64, whole_ring: bool) -> (u32, f64) {
        for _ in 0..MAX_WALK_STEPS {
            let idx = self.indices[t as usize];
            let corners: &[u32] = if whole_ring {
                &idx
            } else {
                match closest_point_triangle(p, &self.tris[t as usize]).1 {
                    TriangleFeature::Face => return (t, d2),
                    TriangleFeature::Edge(k) => &[idx[k as usize], idx[(k as usize + 1) % 3]],
                    TriangleFeature::Vertex(k) => &[idx[k as usize]],
                }
            };
            let mut best = (d2, t);
            for &v in corners {
                for &u in self.around(v) {
                    if u == t {
                        continue;
                    }
                    let du = distance_sq_to(p, &self.tris[u as usize]);
                    if du < best.0 || (du == best.0 && best.1 != t && u < best.1) {
                        best = (du, u);
                    }
                }
            }
            if best.1 == t {
                return (t, d2);
            }
            (d2, t) = best;
        }
        (t, d2)
    }
}

/// Per sample of a grid, the closest triangle found and its squared distance.
pub(crate) struct ClosestTriangles {
    triangle: Vec<u32>,
    distance_sq: Vec<f64>,
}

impl ClosestTriangles {
    /// From `seeds` (`(sample, triangle, squared distance)`, exact, ascending
    /// by sample), layer by layer over the samples `may_visit` allows; a
    /// sample farther than `expand_m` from its triangle is measured but does
    /// not pass it on.
    pub(crate) fn propagate(
        layout: &SdfGrid,
        mesh: &WalkableMesh,
        seeds: &[(usize, u32, f64)],
        expand_m: f64,
        may_visit: impl Fn(usize) -> bool + Sync,
    ) -> Self {
        let n = layout.values.len();
        let claimed: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
        let mut triangle = vec![NONE; n];
        let mut distance_sq = vec![f64::INFINITY; n];
        for &(i, t, d2) in seeds {
            claimed[i].store(true, Ordering::Relaxed);
            triangle[i] = t;
            distance_sq[i] = d2;
        }
        let mut out = Self {
            triangle,
            distance_sq,
        };
        let expand_d2 = expand_m * expand_m;
        let mut frontier: Vec<usize> = seeds.iter().map(|s| s.0).collect();
        let mut measured = Vec::new();
        let t0 = std::time::Instant::now();
        while !frontier.is_empty() {
            measured.extend_from_slice(&frontier);
            frontier = out.next_layer(layout, mesh, &frontier, expand_d2, &claimed, &may_visit);
        }
        tracing::debug!(
            elapsed_ms = t0.elapsed().as_secs_f64() * 1e3,
            measured = measured.len(),
            "closest triangles: layers"
        );
        let t0 = std::time::Instant::now();
        // The layers saw only the neighbours before them: where a sample's
        // closest triangle lies on the far side (thin walls, bores), a
        // later neighbour may hold it. Settle until nothing changes.
        measured.par_sort_unstable();
        let mut active = measured;
        let mut mark: Vec<AtomicBool> = Vec::new();
        for _ in 0..MAX_SETTLE_ROUNDS {
            if active.is_empty() {
                break;
            }
            let changed = out.settle(layout, mesh, &active);
            if mark.is_empty() {
                mark = (0..n).map(|_| AtomicBool::new(false)).collect();
            }
            active = changed
                .par_chunks(CHUNK)
                .flat_map_iter(|chunk| {
                    let mut next = Vec::new();
                    for &i in chunk {
                        for_each_neighbour(i, layout.dims, |j| {
                            if claimed[j].load(Ordering::Relaxed)
                                && !mark[j].swap(true, Ordering::Relaxed)
                            {
                                next.push(j);
                            }
                        });
                    }
                    next
                })
                .collect();
            active.par_sort_unstable();
            active
                .par_iter()
                .for_each(|&j| mark[j].store(false, Ordering::Relaxed));
        }
        tracing::debug!(
            elapsed_ms = t0.elapsed().as_secs_f64() * 1e3,
            "closest triangles: settle"
        );
        out
    }

    /// Each of the `active` samples takes the nearest of its own and its
    /// measured neighbours' triangles (walked from there) when that is
    /// nearer; returns those that changed (ascending).
    fn settle(&mut self, layout: &SdfGrid, mesh: &WalkableMesh, active: &[usize]) -> Vec<usize> {
        let dims = layout.dims;
        let (triangle, distance_sq) = (&self.triangle, &self.distance_sq);
        let found: Vec<Option<(u32, f64)>> = active
            .par_iter()
            .map(|&i| {
                let [nx, ny, _] = dims;
                let own = (distance_sq[i], triangle[i]);
                if own.1 == NONE {
                    return None;
                }
                let p = layout.position(i % nx, (i / nx) % ny, i / (nx * ny));
                let best = best_of_neighbours(&p, i, dims, triangle, mesh, own);
                (best.1 != own.1).then(|| mesh.walk(&p, best.1, best.0, true))
            })
            .collect();
        let mut changed = Vec::new();
        for (&i, f) in active.iter().zip(found) {
            if let Some((t, d2)) = f {
                self.triangle[i] = t;
                self.distance_sq[i] = d2;
                changed.push(i);
            }
        }
        changed
    }

    /// The squared distances (infinite where nothing was found).
    pub(crate) fn distances_sq(&self) -> &[f64] {
        &self.distance_sq
    }

    /// Measures the unclaimed, visitable 26-neighbours of the `frontier`
    /// samples within `expand_d2` against their measured neighbours'
    /// triangles; returns them (ascending).
    fn next_layer(
        &mut self,
        layout: &SdfGrid,
        mesh: &WalkableMesh,
        frontier: &[usize],
        expand_d2: f64,
        claimed: &[AtomicBool],
        may_visit: &(impl Fn(usize) -> bool + Sync),
    ) -> Vec<usize> {
        let dims = layout.dims;
        let (triangle, distance_sq) = (&self.triangle, &self.distance_sq);
        // Each new sample is claimed by exactly one frontier sample (which
        // one does not matter: the layer is sorted).
        let mut layer: Vec<usize> = frontier
            .par_chunks(CHUNK)
            .flat_map_iter(|chunk| {
                let mut out = Vec::new();
                for &i in chunk {
                    if distance_sq[i] > expand_d2 {
                        continue;
                    }
                    for_each_neighbour(i, dims, |j| {
                        if !claimed[j].load(Ordering::Relaxed)
                            && may_visit(j)
                            && !claimed[j].swap(true, Ordering::Relaxed)
                        {
                            out.push(j);
                        }
                    });
                }
                out
            })
            .collect();
        layer.par_sort_unstable();
        let found: Vec<(u32, f64)> = layer
            .par_iter()
            .map(|&i| {
                let [nx, ny, _] = dims;
                let p = layout.position(i % nx, (i / nx) % ny, i / (nx * ny));
                let best = best_of_neighbours(&p, i, dims, triangle, mesh, (f64::INFINITY, NONE));
                if best.1 == NONE {
                    (NONE, f64::INFINITY)
                } else {
                    mesh.walk(&p, best.1, best.0, false)
                }
            })
            .collect();
        for (&i, (t, d2)) in layer.iter().zip(found) {
            self.triangle[i] = t;
            self.distance_sq[i] = d2;
        }
        layer
    }
}

/// The closest to `p` of `seed` and the triangles of sample `i`'s up to 26
/// neighbours (each tried once; ties to the lower triangle index), as
/// `(distance², triangle)`.
fn best_of_neighbours(
    p: &Vec3,
    i: usize,
    dims: [usize; 3],
    triangle: &[u32],
    mesh: &WalkableMesh,
    seed: (f64, u32),
) -> (f64, u32) {
    let mut tried = [NONE; 27];
    tried[0] = seed.1;
    let mut n_tried = 1;
    let mut best = seed;
    for_each_neighbour(i, dims, |j| {
        let t = triangle[j];
        if t == NONE || tried[..n_tried].contains(&t) {
            return;
        }
        tried[n_tried] = t;
        n_tried += 1;
        let d2 = distance_sq_to(p, &mesh.tris[t as usize]);
        if d2 < best.0 || (d2 == best.0 && t < best.1) {
            best = (d2, t);
        }
    });
    best
}

/// Calls `f` with each of the up to 26 neighbours of sample `i`.
fn for_each_neighbour(i: usize, dims: [usize; 3], mut f: impl FnMut(usize)) {
    let [nx, ny, nz] = dims;
    let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
    for zz in z.saturating_sub(1)..=(z + 1).min(nz - 1) {
        for yy in y.saturating_sub(1)..=(y + 1).min(ny - 1) {
            let row = nx * (yy + ny * zz);
            for xx in x.saturating_sub(1)..=(x + 1).min(nx - 1) {
                let j = row + xx;
                if j != i {
                    f(j);
                }
            }
        }
    }
}

/// Squared distance from `p` to triangle `tri` (infinite for a degenerate
/// triangle the closest-point test cannot handle).
pub(crate) fn distance_sq_to(p: &Vec3, tri: &[Vec3; 3]) -> f64 {
    let d2 = (closest_point_triangle(p, tri).0 - p).norm_squared();
    if d2.is_nan() { f64::INFINITY } else { d2 }
}
