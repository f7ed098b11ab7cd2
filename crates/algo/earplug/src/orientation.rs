//! Making triangle orientation consistent before signed distances are taken.
//!
//! Within each edge-connected component, orientation is propagated across
//! manifold edges from a seed triangle; then the part (consistent with the
//! seed, or flipped) with less area is flipped, so a few wrongly wound
//! triangles in a correctly oriented surface are repaired and the majority
//! orientation (skin to air) is kept.

use f2e_geom::TriangleMesh;

use crate::edge_hash::{EdgeMap, edge_map};

/// Returns `mesh` with each component's triangles wound like its majority,
/// and how many triangles were flipped.
pub fn orient_consistently(mesh: &TriangleMesh) -> (TriangleMesh, usize) {
    let n = mesh.triangles.len();
    let mut by_edge: EdgeMap<Vec<u32>> = edge_map(n * 3 / 2);
    for (t, idx) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (idx[k], idx[(k + 1) % 3]);
            by_edge
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push(t as u32);
        }
    }
    let area = |t: usize| {
        let [a, b, c] = mesh.triangle_vertices(t);
        0.5 * (b - a).cross(&(c - a)).norm()
    };
    // flip[t]: whether t must be flipped to agree with its component's seed.
    let mut flip: Vec<Option<bool>> = vec![None; n];
    let mut out = mesh.clone();
    let mut flipped = 0;
    for seed in 0..n {
        if flip[seed].is_some() {
            continue;
        }
        flip[seed] = Some(false);
        let mut component = vec![seed];
        let mut stack = vec![seed];
        while let Some(t) = stack.pop() {
            let idx = mesh.triangles[t];
            let ft = flip[t].unwrap_or(false);
            for k in 0..3 {
                let (a, b) = (idx[k], idx[(k + 1) % 3]);
                let Some(nb) = by_edge.get(&(a.min(b), a.max(b))) else {
                    continue;
                };
                if nb.len() != 2 {
                    continue;
                }
                for &u in nb {
                    let u = u as usize;
                    if u == t || flip[u].is_some() {
                        continue;
                    }
                    // Consistent neighbours use the shared edge in opposite directions.
                    let uidx = mesh.triangles[u];
                    let same_direction = (0..3).any(|j| uidx[j] == a && uidx[(j + 1) % 3] == b);
                    flip[u] = Some(ft ^ same_direction);
                    component.push(u);
                    stack.push(u);
                }
            }
        }
        let (mut keep_area, mut flip_area) = (0.0, 0.0);
        for &t in &component {
            if flip[t] == Some(true) {
                flip_area += area(t);
            } else {
                keep_area += area(t);
            }
        }
        let flip_marked = flip_area <= keep_area;
        for &t in &component {
            if (flip[t] == Some(true)) == flip_marked {
                out.triangles[t].swap(1, 2);
                flipped += 1;
            }
        }
    }
    if flipped > 0 {
        out.normals = None;
    }
    (out, flipped)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repairs_a_flipped_triangle_in_a_grid() {
        let good = f2e_geom::testing::grid_mesh(6, 1.0);
        let mut bad = good.clone();
        bad.triangles[7].swap(0, 1);
        bad.triangles[12].swap(1, 2);
        let (fixed, flipped) = orient_consistently(&bad);
        assert_eq!(flipped, 2);
        for t in 0..good.triangles.len() {
            let [a, b, c] = fixed.triangle_vertices(t);
            assert!((b - a).cross(&(c - a)).z > 0.0);
        }
        assert_eq!(orient_consistently(&good).1, 0);
    }
}
