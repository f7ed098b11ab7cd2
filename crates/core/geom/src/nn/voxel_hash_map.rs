//! A voxel hash map for bounded-radius search, as in kiss-icp.

use super::{NearestNeighbors, Neighbor, sort_neighbors};
use crate::types::Vec3;
use std::collections::HashMap;

/// Points bucketed by a cubic voxel grid. Radius queries visit the voxels the
/// query ball touches; k-NN queries grow the searched shell until the k-th
/// distance is proven. Exact, and fastest when queries have a small radius
/// relative to the voxel size.
#[derive(Clone, Debug)]
pub struct VoxelHashMap {
    voxel_size_m: f64,
    cells: HashMap<[i64; 3], Vec<u32>>,
    points: Vec<Vec3>,
    finite: usize,
}

impl VoxelHashMap {
    /// Indexes `points` with voxels of edge `voxel_size_m` (> 0). Non-finite
    /// points are stored but never returned.
    pub fn new(points: &[Vec3], voxel_size_m: f64) -> Self {
        let voxel_size_m = if voxel_size_m.is_finite() && voxel_size_m > 0.0 {
            voxel_size_m
        } else {
            1.0
        };
        let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        let mut finite = 0;
        for (i, p) in points.iter().enumerate() {
            if p.iter().all(|x| x.is_finite()) {
                cells
                    .entry(Self::key(p, voxel_size_m))
                    .or_default()
                    .push(i as u32);
                finite += 1;
            }
        }
        Self {
            voxel_size_m,
            cells,
            points: points.to_vec(),
            finite,
        }
    }

    fn key(p: &Vec3, s: f64) -> [i64; 3] {
        let f = |x: f64| (x / s).floor().clamp(-1e15, 1e15) as i64;
        [f(p.x), f(p.y), f(p.z)]
    }

    /// Voxel edge length, metres.
    pub fn voxel_size_m(&self) -> f64 {
        self.voxel_size_m
    }

    /// Visits the points in the voxels of the shell at Chebyshev distance `ring` around `c`.
    fn visit_shell(&self, c: [i64; 3], ring: i64, query: &Vec3, out: &mut Vec<Neighbor>) {
        for dx in -ring..=ring {
            for dy in -ring..=ring {
                for dz in -ring..=ring {
                    if dx.abs().max(dy.abs()).max(dz.abs()) != ring {
                        continue;
                    }
                    if let Some(idx) = self.cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        out.extend(idx.iter().map(|&i| Neighbor {
                            index: i as usize,
                            distance_sq: (self.points[i as usize] - query).norm_squared(),
                        }));
                    }
                }
            }
        }
    }
}

impl NearestNeighbors for VoxelHashMap {
    fn len(&self) -> usize {
        self.points.len()
    }

    fn knn(&self, query: &Vec3, k: usize, out: &mut Vec<Neighbor>) {
        out.clear();
        if k == 0 || self.finite == 0 || !query.iter().all(|x| x.is_finite()) {
            return;
        }
        let c = Self::key(query, self.voxel_size_m);
        let mut ring = 0i64;
        loop {
            self.visit_shell(c, ring, query, out);
            // Everything within `ring * s` of the query has been visited.
            let proven = ring as f64 * self.voxel_size_m;
            if out.len() >= k {
                sort_neighbors(out);
                if out[k - 1].distance_sq <= proven * proven || out.len() == self.finite {
                    out.truncate(k);
                    return;
                }
            }
            if out.len() == self.finite {
                sort_neighbors(out);
                out.truncate(k);
                return;
            }
            ring += 1;
            if ring > 64 {
                // Sparse far-away data: fall back to a scan of all cells.
                out.clear();
                for idx in self.cells.values() {
                    out.extend(idx.iter().map(|&i| Neighbor {
                        index: i as usize,
                        distance_sq: (self.points[i as usize] - query).norm_squared(),
                    }));
                }
                sort_neighbors(out);
                out.truncate(k);
                return;
            }
        }
    }

    fn radius(&self, query: &Vec3, radius_m: f64, out: &mut Vec<Neighbor>) {
        out.clear();
        if !query.iter().all(|x| x.is_finite()) || radius_m.is_nan() || radius_m < 0.0 {
            return;
        }
        let s = self.voxel_size_m;
        let lo = Self::key(&(query - Vec3::repeat(radius_m)), s);
        let hi = Self::key(&(query + Vec3::repeat(radius_m)), s);
        let r2 = radius_m * radius_m;
        let cells = (hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1);
        if cells as usize > 4 * self.cells.len().max(1) {
            for idx in self.cells.values() {
                for &i in idx {
                    let d = (self.points[i as usize] - query).norm_squared();
                    if d <= r2 {
                        out.push(Neighbor {
                            index: i as usize,
                            distance_sq: d,
                        });
                    }
                }
            }
        } else {
            for x in lo[0]..=hi[0] {
                for y in lo[1]..=hi[1] {
                    for z in lo[2]..=hi[2] {
                        if let Some(idx) = self.cells.get(&[x, y, z]) {
                            for &i in idx {
                                let d = (self.points[i as usize] - query).norm_squared();
                                if d <= r2 {
                                    out.push(Neighbor {
                                        index: i as usize,
                                        distance_sq: d,
                                    });
                                }
                            }
                        }
                    }
                }
            }
        }
        sort_neighbors(out);
    }
}
