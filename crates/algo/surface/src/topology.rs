//! Mesh topology helpers: edge use counts, boundary loops, connected
//! components. Used by the mesh clean-up and by the tests (watertightness and
//! orientation of marching cubes output).

use crate::fast_hash::IntMap;
use f2e_geom::{TriangleMesh, Vec3};

fn pack(a: u32, b: u32) -> u64 {
    ((a as u64) << 32) | b as u64
}

/// How often each directed edge `(a, b)` is used by a triangle.
pub(crate) fn directed_edge_counts(mesh: &TriangleMesh) -> IntMap<u64, u32> {
    let mut counts: IntMap<u64, u32> = IntMap::default();
    for t in &mesh.triangles {
        for k in 0..3 {
            *counts.entry(pack(t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    counts
}

/// Summary of a mesh's edge structure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg(test)]
pub(crate) struct EdgeReport {
    /// Undirected edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// Undirected edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Directed edges used twice (neighbours with opposite orientation).
    pub misoriented_edges: usize,
}

#[cfg(test)]
impl EdgeReport {
    /// Closed, edge-manifold and consistently oriented.
    pub fn watertight_oriented(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }
}

/// Counts boundary, non-manifold and mis-oriented edges.
#[cfg(test)]
pub(crate) fn edge_report(mesh: &TriangleMesh) -> EdgeReport {
    let directed = directed_edge_counts(mesh);
    let mut report = EdgeReport {
        boundary_edges: 0,
        non_manifold_edges: 0,
        misoriented_edges: 0,
    };
    for (&key, &count) in &directed {
        let (a, b) = ((key >> 32) as u32, key as u32);
        if count > 1 {
            report.misoriented_edges += 1;
        }
        let reverse = directed.get(&pack(b, a)).copied().unwrap_or(0);
        if a < b || reverse == 0 {
            let total = count + reverse;
            if total == 1 {
                report.boundary_edges += 1;
            } else if total > 2 {
                report.non_manifold_edges += 1;
            }
        }
    }
    report
}

/// Directed boundary edges `(a, b)` (used once, reverse unused), sorted.
pub(crate) fn boundary_edges(mesh: &TriangleMesh) -> Vec<(u32, u32)> {
    let directed = directed_edge_counts(mesh);
    let mut out: Vec<(u32, u32)> = directed
        .iter()
        .filter(|&(&key, &count)| {
            let (a, b) = ((key >> 32) as u32, key as u32);
            count == 1 && !directed.contains_key(&pack(b, a))
        })
        .map(|(&key, _)| ((key >> 32) as u32, key as u32))
        .collect();
    out.sort_unstable();
    out
}

/// Closed boundary loops (vertex sequences) from directed boundary edges.
/// Vertices where several loops touch are split arbitrarily but every edge is
/// used once.
pub(crate) fn boundary_loops(mesh: &TriangleMesh) -> Vec<Vec<u32>> {
    let edges = boundary_edges(mesh);
    let mut next: IntMap<u32, Vec<u32>> = IntMap::default();
    for &(a, b) in &edges {
        next.entry(a).or_default().push(b);
    }
    let mut loops = Vec::new();
    for &(start, _) in &edges {
        let mut cycle = vec![start];
        let mut current = start;
        while let Some(n) = next.get_mut(&current).and_then(|c| c.pop()) {
            if n == start {
                loops.push(std::mem::take(&mut cycle));
                break;
            }
            cycle.push(n);
            current = n;
            if cycle.len() > edges.len() {
                break;
            }
        }
    }
    loops.retain(|l| l.len() >= 3);
    loops
}

/// Component label of each triangle (triangles sharing a vertex are
/// connected) and the number of components.
pub(crate) fn triangle_components(mesh: &TriangleMesh) -> (Vec<u32>, usize) {
    let n = mesh.vertices.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    for t in &mesh.triangles {
        let r0 = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let r = find(&mut parent, v);
            if r != r0 {
                parent[r as usize] = r0;
            }
        }
    }
    let mut label_of_root: IntMap<u32, u32> = IntMap::default();
    let mut labels = Vec::with_capacity(mesh.triangles.len());
    for t in &mesh.triangles {
        let root = find(&mut parent, t[0]);
        let next = label_of_root.len() as u32;
        labels.push(*label_of_root.entry(root).or_insert(next));
    }
    (labels, label_of_root.len())
}

/// The mesh restricted to the triangles where `keep` is true, with unused
/// vertices removed (attributes follow).
pub(crate) fn select_triangles(mesh: &TriangleMesh, keep: &[bool]) -> TriangleMesh {
    let mut new_index = vec![u32::MAX; mesh.vertices.len()];
    let mut vertices = Vec::new();
    let mut old_of_new = Vec::new();
    let mut triangles = Vec::new();
    for (t, _) in mesh.triangles.iter().zip(keep).filter(|(_, k)| **k) {
        triangles.push(t.map(|v| {
            if new_index[v as usize] == u32::MAX {
                new_index[v as usize] = vertices.len() as u32;
                vertices.push(mesh.vertices[v as usize]);
                old_of_new.push(v as usize);
            }
            new_index[v as usize]
        }));
    }
    TriangleMesh {
        vertices,
        triangles,
        normals: mesh
            .normals
            .as_ref()
            .map(|n| old_of_new.iter().map(|&i| n[i]).collect()),
        colors: mesh
            .colors
            .as_ref()
            .map(|c| old_of_new.iter().map(|&i| c[i]).collect()),
    }
}

/// Vertex-to-vertex adjacency (sorted, unique neighbours).
pub(crate) fn vertex_neighbors(mesh: &TriangleMesh) -> Vec<Vec<u32>> {
    let mut adj = vec![Vec::new(); mesh.vertices.len()];
    for t in &mesh.triangles {
        for k in 0..3 {
            adj[t[k] as usize].push(t[(k + 1) % 3]);
            adj[t[(k + 1) % 3] as usize].push(t[k]);
        }
    }
    for a in &mut adj {
        a.sort_unstable();
        a.dedup();
    }
    adj
}

/// The connected components that `keep(area_m2, diameter_m, largest_area_m2)`
/// accepts (area, bounding-box diagonal, and the largest component's area:
/// MeshLab's "remove isolated pieces" by area or by diameter), and how many
/// components were dropped.
pub fn large_components(
    mesh: &TriangleMesh,
    keep: impl Fn(f64, f64, f64) -> bool,
) -> (TriangleMesh, usize) {
    let (labels, count) = triangle_components(mesh);
    if count <= 1 {
        return (mesh.clone(), 0);
    }
    let mut area = vec![0.0; count];
    let mut bounds = vec![(Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)); count];
    for (t, &l) in labels.iter().enumerate() {
        let [a, b, c] = mesh.triangle_vertices(t);
        area[l as usize] += 0.5 * (b - a).cross(&(c - a)).norm();
        let (lo, hi) = &mut bounds[l as usize];
        for p in [a, b, c] {
            *lo = lo.inf(&p);
            *hi = hi.sup(&p);
        }
    }
    let largest = area.iter().cloned().fold(0.0, f64::max);
    let kept: Vec<bool> = area
        .iter()
        .zip(&bounds)
        .map(|(&a, (lo, hi))| keep(a, (hi - lo).norm(), largest))
        .collect();
    let removed = kept.iter().filter(|&&k| !k).count();
    let selected: Vec<bool> = labels.iter().map(|&l| kept[l as usize]).collect();
    (select_triangles(mesh, &selected), removed)
}
