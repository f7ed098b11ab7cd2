//! Taubin λ|μ smoothing (Taubin 1995): a shrinking Laplacian step followed
//! by an inflating one, a low-pass filter that keeps the volume. Boundary
//! vertices stay fixed so the crop rim does not pull in.

use crate::topology::{boundary_edges, vertex_neighbors};
use f2e_geom::{TriangleMesh, Vec3};

/// Smooths `mesh` in place with `iterations` λ/μ pairs of the uniform
/// (umbrella) Laplacian. Vertex normals are recomputed if present.
pub fn taubin_smooth(mesh: &mut TriangleMesh, iterations: usize, lambda: f64, mu: f64) {
    if iterations == 0 || mesh.vertices.is_empty() {
        return;
    }
    let adj = vertex_neighbors(mesh);
    let mut fixed = vec![false; mesh.vertices.len()];
    for (a, b) in boundary_edges(mesh) {
        fixed[a as usize] = true;
        fixed[b as usize] = true;
    }
    let mut next = mesh.vertices.clone();
    for _ in 0..iterations {
        for factor in [lambda, mu] {
            for (i, nbrs) in adj.iter().enumerate() {
                if fixed[i] || nbrs.is_empty() {
                    next[i] = mesh.vertices[i];
                    continue;
                }
                let mean: Vec3 = nbrs
                    .iter()
                    .map(|&j| mesh.vertices[j as usize])
                    .sum::<Vec3>()
                    / nbrs.len() as f64;
                next[i] = mesh.vertices[i] + factor * (mean - mesh.vertices[i]);
            }
            std::mem::swap(&mut mesh.vertices, &mut next);
        }
    }
    if mesh.normals.is_some() {
        mesh.compute_vertex_normals();
    }
}
