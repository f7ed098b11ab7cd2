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
    let split: Vec<bool> = (0..mesh.vertices.len())
        .map(|i| include.get(i).copied().unwrap_or(true))
        .collect();
    wall_thickness_split(mesh, min_hit_m, &split).0
}

/// [`wall_thickness`] of the vertices where `split` is true and of the rest,
/// with one hierarchy and one ray per vertex.
pub fn wall_thickness_split(
    mesh: &TriangleMesh,
    min_hit_m: f64,
    split: &[bool],
) -> (WallThickness, WallThickness) {
    let computed;
    let normals = match &mesh.normals {
        Some(n) if n.len() == mesh.vertices.len() => n,
        _ => {
            let mut m = mesh.clone();
            m.compute_vertex_normals();
            computed = m.normals.unwrap_or_default();
            &computed
        }
    };
    let bvh = TriangleBvh::geometry_only(mesh);
    let hits: Vec<(bool, f64)> = mesh
        .vertices
        .par_iter()
        .zip(normals)
        .enumerate()
        .filter_map(|(i, (v, n))| {
            bvh.ray_hit(v, &(-n), min_hit_m, f64::INFINITY)
                .map(|(s, _)| (split.get(i).copied().unwrap_or(false), s))
        })
        .collect();
    let stats = |side: bool| {
        let mut t: Vec<f64> = hits.iter().filter(|h| h.0 == side).map(|h| h.1).collect();
        t.sort_by(f64::total_cmp);
        WallThickness {
            min_m: t.first().copied().unwrap_or(f64::INFINITY),
            p01_m: t.get(t.len() / 100).copied().unwrap_or(f64::INFINITY),
        }
    };
    (stats(true), stats(false))
}
