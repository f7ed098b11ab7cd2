//! Test helpers: an independent point-to-mesh distance (k-d tree over
//! vertices, exact point-triangle distance over their incident triangles).
#![allow(dead_code)]

use f2e_geom::{TriangleMesh, Vec3};
use f2e_sim::SimConfig;
use std::collections::HashMap;

/// Closest point on triangle `abc` to `p` (Ericson, Real-Time Collision Detection 5.1.5).
pub fn closest_on_triangle(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> Vec3 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return *c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// Distance from points to a mesh, exact up to `CELL_M * REACH` (a uniform
/// grid of triangle bounding boxes; independent of the simulator's BVH).
pub struct MeshDistance<'a> {
    mesh: &'a TriangleMesh,
    cells: HashMap<(i64, i64, i64), Vec<u32>>,
}

const CELL_M: f64 = 0.001;
const REACH: i64 = 2;

fn cell_of(p: &Vec3) -> (i64, i64, i64) {
    (
        (p.x / CELL_M).floor() as i64,
        (p.y / CELL_M).floor() as i64,
        (p.z / CELL_M).floor() as i64,
    )
}

impl<'a> MeshDistance<'a> {
    pub fn new(mesh: &'a TriangleMesh) -> Self {
        let mut cells: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
        for t in 0..mesh.triangles.len() {
            let [a, b, c] = mesh.triangle_vertices(t);
            let lo = cell_of(&a.inf(&b).inf(&c));
            let hi = cell_of(&a.sup(&b).sup(&c));
            for x in lo.0..=hi.0 {
                for y in lo.1..=hi.1 {
                    for z in lo.2..=hi.2 {
                        cells.entry((x, y, z)).or_default().push(t as u32);
                    }
                }
            }
        }
        Self { mesh, cells }
    }

    /// The distance, or `CELL_M * REACH` if nothing is that close.
    pub fn distance(&self, p: &Vec3) -> f64 {
        let c = cell_of(p);
        let mut best = CELL_M * REACH as f64;
        for x in c.0 - REACH..=c.0 + REACH {
            for y in c.1 - REACH..=c.1 + REACH {
                for z in c.2 - REACH..=c.2 + REACH {
                    if let Some(tris) = self.cells.get(&(x, y, z)) {
                        for &t in tris {
                            let [a, b, cc] = self.mesh.triangle_vertices(t as usize);
                            best = best.min((closest_on_triangle(p, &a, &b, &cc) - p).norm());
                        }
                    }
                }
            }
        }
        best
    }
}

/// A small, fast configuration for tests.
pub fn small(mut cfg: SimConfig, frames: u32) -> SimConfig {
    cfg.frames = frames;
    cfg.camera.width = 320;
    cfg.camera.height = 240;
    cfg.shape.ear_edge_m = 0.0005;
    cfg.shape.head_edge_m = 0.004;
    cfg
}
