//! Spike removal: a vertex far from the centroid of its neighbours, relative
//! to its edge lengths, is an outlier reading that survived fusion.

use crate::topology::{boundary_edges, select_triangles, vertex_neighbors};
use f2e_geom::{TriangleMesh, Vec3};

/// Removes the triangles around spike vertices, `passes` times. Returns the
/// cleaned mesh and the number of spike vertices found.
pub(crate) fn remove_spikes(
    mesh: &TriangleMesh,
    factor: f64,
    passes: usize,
) -> (TriangleMesh, usize) {
    let mut current = mesh.clone();
    let mut total = 0;
    for _ in 0..passes {
        let adj = vertex_neighbors(&current);
        let mut boundary = vec![false; current.vertices.len()];
        for (a, b) in boundary_edges(&current) {
            boundary[a as usize] = true;
            boundary[b as usize] = true;
        }
        let spike: Vec<bool> = adj
            .iter()
            .enumerate()
            .map(|(i, nbrs)| {
                if boundary[i] || nbrs.len() < 3 {
                    return false;
                }
                let p = current.vertices[i];
                let mean: Vec3 = nbrs
                    .iter()
                    .map(|&j| current.vertices[j as usize])
                    .sum::<Vec3>()
                    / nbrs.len() as f64;
                let edge = nbrs
                    .iter()
                    .map(|&j| (current.vertices[j as usize] - p).norm())
                    .sum::<f64>()
                    / nbrs.len() as f64;
                // Use the neighbours' own spread so one long edge cannot hide a spike.
                let spread = nbrs
                    .iter()
                    .map(|&j| (current.vertices[j as usize] - mean).norm())
                    .sum::<f64>()
                    / nbrs.len() as f64;
                (p - mean).norm() > factor * spread.min(edge).max(f64::MIN_POSITIVE)
            })
            .collect();
        let found = spike.iter().filter(|&&s| s).count();
        if found == 0 {
            break;
        }
        total += found;
        let keep: Vec<bool> = current
            .triangles
            .iter()
            .map(|t| !t.iter().any(|&v| spike[v as usize]))
            .collect();
        current = select_triangles(&current, &keep);
    }
    (current, total)
}
