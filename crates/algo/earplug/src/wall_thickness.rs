//! Wall thickness of a closed solid by inward ray casting.
//!
//! From each vertex a ray goes along the inward vertex normal; the distance to
//! the first wall it hits is the local thickness (the "ray" method of print
//! preparation tools). Hits closer than `min_hit_m` are ignored: they are the
//! vertex's own neighbourhood at concave creases.

use f2e_geom::TriangleMesh;
use rayon::prelude::*;

use crate::bvh::TriangleBvh;

/// Thickness statistics over the vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallThickness {
    /// Smallest thickness, m (infinite if no ray hit anything).
    pub min_m: f64,
    /// 1st percentile of the thickness, m.
    pub p01_m: f64,
}

/// Thickness of `mesh` (closed, outward) by inward rays from the vertices
/// where `include` is true (all of them when `include` is empty).
pub fn wall_thickness(mesh: &TriangleMesh, min_hit_m: f64, include: &[bool]) -> WallThickness {
    let mut m = mesh.clone();
    if m.normals.is_none() {
        m.compute_vertex_normals();
    }
    let normals = m.normals.clone().unwrap_or_default();
    let bvh = TriangleBvh::new(&m);
    let mut t: Vec<f64> = m
        .vertices
        .par_iter()
        .zip(&normals)
        .enumerate()
        .filter(|(i, _)| include.get(*i).copied().unwrap_or(true))
        .filter_map(|(_, (v, n))| {
            bvh.ray_hit(v, &(-n), min_hit_m, f64::INFINITY)
                .map(|(s, _)| s)
        })
        .collect();
    t.sort_by(f64::total_cmp);
    WallThickness {
        min_m: t.first().copied().unwrap_or(f64::INFINITY),
        p01_m: t.get(t.len() / 100).copied().unwrap_or(f64::INFINITY),
    }
}
