//! Mesh checks run on every printable output: watertight, edge-manifold,
//! consistently oriented, free of self-intersections, positive volume.
//!
//! [`check_mesh`] builds an undirected edge map (boundary, manifold and
//! orientation counts, connected components through shared edges) and finds
//! intersecting triangle pairs with a uniform-grid broad phase and an exact
//! segment/triangle narrow phase ([`triangles_intersect`]). Pairs that share an
//! edge are never counted; pairs that share one vertex are counted only when the
//! edge opposite the shared vertex pierces the other triangle. Touching within a
//! tiny relative tolerance is not an intersection, so marching-cubes output with
//! coincident vertices passes.

use std::collections::HashMap;

use rayon::prelude::*;

use crate::mesh::TriangleMesh;
use crate::types::Vec3;

/// What [`check_mesh`] found. A printable solid passes [`MeshReport::is_solid`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeshReport {
    /// Number of triangles checked.
    pub triangles: usize,
    /// Every edge is shared by exactly two triangles (no boundary, no non-manifold edge).
    pub watertight: bool,
    /// No edge is shared by more than two triangles.
    pub edge_manifold: bool,
    /// No edge is used twice in the same direction (neighbouring triangles agree on orientation).
    pub consistently_oriented: bool,
    /// Number of intersecting triangle pairs that do not share an edge.
    pub self_intersections: usize,
    /// Signed enclosed volume, m³ (positive for outward orientation).
    pub volume_m3: f64,
    /// Edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Triangles with (numerically) zero area or repeated indices.
    pub degenerate_triangles: usize,
    /// Connected components (triangles connected through shared edges).
    pub components: usize,
}

impl MeshReport {
    /// Whether the mesh is a valid printable solid: non-empty, watertight,
    /// edge-manifold, consistently oriented, no self-intersections and a
    /// positive volume.
    pub fn is_solid(&self) -> bool {
        self.triangles > 0
            && self.watertight
            && self.edge_manifold
            && self.consistently_oriented
            && self.self_intersections == 0
            && self.volume_m3 > 0.0
    }

    /// A one-line human-readable list of the failed checks (empty when solid).
    pub fn failures(&self) -> String {
        let mut out = Vec::new();
        if self.triangles == 0 {
            out.push("no triangles".to_string());
        }
        if !self.watertight {
            out.push(format!(
                "not watertight ({} boundary edges)",
                self.boundary_edges
            ));
        }
        if !self.edge_manifold {
            out.push(format!("{} non-manifold edges", self.non_manifold_edges));
        }
        if !self.consistently_oriented {
            out.push("inconsistent orientation".to_string());
        }
        if self.self_intersections > 0 {
            out.push(format!(
                "{} self-intersecting triangle pairs",
                self.self_intersections
            ));
        }
        if self.volume_m3 <= 0.0 {
            out.push(format!("non-positive volume {:.3e} m³", self.volume_m3));
        }
        out.join(", ")
    }
}

/// Runs every check on `mesh`. Triangles indexing past the vertex list are
/// counted as degenerate and otherwise ignored (call `mesh.validate()` first
/// for a clear error).
pub fn check_mesh(mesh: &TriangleMesh) -> MeshReport {
    let n_v = mesh.vertices.len();
    let valid: Vec<bool> = mesh
        .triangles
        .iter()
        .map(|t| {
            t.iter().all(|&i| (i as usize) < n_v) && t[0] != t[1] && t[1] != t[2] && t[0] != t[2]
        })
        .collect();
    let edges = edge_map(mesh, &valid);
    let mut boundary_edges = 0;
    let mut non_manifold_edges = 0;
    let mut consistently_oriented = true;
    for use_ in edges.values() {
        match use_.count {
            1 => boundary_edges += 1,
            2 => {}
            _ => non_manifold_edges += 1,
        }
        if use_.forward > 1 || use_.backward > 1 {
            consistently_oriented = false;
        }
    }
    let degenerate_triangles = (0..mesh.triangles.len())
        .filter(|&t| !valid[t] || is_degenerate(&mesh.triangle_vertices(t)))
        .count();
    MeshReport {
        triangles: mesh.triangles.len(),
        watertight: boundary_edges == 0 && non_manifold_edges == 0,
        edge_manifold: non_manifold_edges == 0,
        consistently_oriented,
        self_intersections: count_self_intersections(mesh, &valid),
        volume_m3: signed_volume(mesh, &valid),
        boundary_edges,
        non_manifold_edges,
        degenerate_triangles,
        components: count_components(mesh, &valid, &edges),
    }
}

/// How often an undirected edge is used, and in which direction.
#[derive(Default)]
struct EdgeUse {
    count: u32,
    forward: u32,
    backward: u32,
    first_triangle: u32,
    /// Triangles after the first (only for union-find; usually one).
    others: Vec<u32>,
}

fn edge_map(mesh: &TriangleMesh, valid: &[bool]) -> HashMap<(u32, u32), EdgeUse> {
    let mut edges: HashMap<(u32, u32), EdgeUse> =
        HashMap::with_capacity(mesh.triangles.len() * 3 / 2);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if !valid[t] {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let e = edges.entry((a.min(b), a.max(b))).or_default();
            if e.count == 0 {
                e.first_triangle = t as u32;
            } else {
                e.others.push(t as u32);
            }
            e.count += 1;
            if a < b {
                e.forward += 1;
            } else {
                e.backward += 1;
            }
        }
    }
    edges
}

fn count_components(
    mesh: &TriangleMesh,
    valid: &[bool],
    edges: &HashMap<(u32, u32), EdgeUse>,
) -> usize {
    let mut parent: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    for e in edges.values() {
        for &o in &e.others {
            let (ra, rb) = (find(&mut parent, e.first_triangle), find(&mut parent, o));
            if ra != rb {
                parent[ra.max(rb) as usize] = ra.min(rb);
            }
        }
    }
    (0..mesh.triangles.len() as u32)
        .filter(|&t| valid[t as usize] && find(&mut parent, t) == t)
        .count()
}

fn signed_volume(mesh: &TriangleMesh, valid: &[bool]) -> f64 {
    (0..mesh.triangles.len())
        .filter(|&t| valid[t])
        .map(|t| {
            let [a, b, c] = mesh.triangle_vertices(t);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

fn is_degenerate(tri: &[Vec3; 3]) -> bool {
    let [a, b, c] = tri;
    let scale = (b - a).norm().max((c - a).norm()).max((c - b).norm());
    (b - a).cross(&(c - a)).norm() <= 1e-12 * scale * scale
}

/// Counts intersecting triangle pairs with a uniform-grid broad phase.
fn count_self_intersections(mesh: &TriangleMesh, valid: &[bool]) -> usize {
    let tris: Vec<usize> = (0..mesh.triangles.len()).filter(|&t| valid[t]).collect();
    if tris.len() < 2 {
        return 0;
    }
    let boxes: Vec<(Vec3, Vec3)> = tris
        .iter()
        .map(|&t| {
            let [a, b, c] = mesh.triangle_vertices(t);
            (a.inf(&b).inf(&c), a.sup(&b).sup(&c))
        })
        .collect();
    let (lo, hi) = boxes
        .iter()
        .fold((boxes[0].0, boxes[0].1), |(l, h), (a, b)| {
            (l.inf(a), h.sup(b))
        });
    let mean_extent = boxes.iter().map(|(a, b)| (b - a).max()).sum::<f64>() / boxes.len() as f64;
    let extent = (hi - lo).max().max(f64::MIN_POSITIVE);
    // Cells about twice the mean triangle size, but at most 256 per axis.
    let cell = (2.0 * mean_extent)
        .max(extent / 256.0)
        .max(f64::MIN_POSITIVE);
    let dims = ((hi - lo) / cell).map(|x| (x.floor() as usize + 1).max(1));
    let cell_of = |p: &Vec3| -> [usize; 3] {
        let q = (p - lo) / cell;
        [0, 1, 2].map(|k| (q[k].floor().max(0.0) as usize).min(dims[k] - 1))
    };
    let mut cells: HashMap<usize, Vec<u32>> = HashMap::new();
    for (i, (a, b)) in boxes.iter().enumerate() {
        let (ca, cb) = (cell_of(a), cell_of(b));
        for z in ca[2]..=cb[2] {
            for y in ca[1]..=cb[1] {
                for x in ca[0]..=cb[0] {
                    cells
                        .entry(x + dims[0] * (y + dims[1] * z))
                        .or_default()
                        .push(i as u32);
                }
            }
        }
    }
    let mut keyed: Vec<(usize, Vec<u32>)> =
        cells.into_iter().filter(|(_, v)| v.len() > 1).collect();
    keyed.sort_unstable_by_key(|(k, _)| *k);
    keyed
        .par_iter()
        .map(|(key, members)| {
            let mut count = 0;
            for (m, &i) in members.iter().enumerate() {
                for &j in &members[m + 1..] {
                    let (bi, bj) = (&boxes[i as usize], &boxes[j as usize]);
                    let overlap_lo = bi.0.sup(&bj.0);
                    let overlap_hi = bi.1.inf(&bj.1);
                    if (0..3).any(|k| overlap_lo[k] > overlap_hi[k]) {
                        continue;
                    }
                    // Count each pair once: in the cell holding the overlap's low corner.
                    let c = cell_of(&overlap_lo);
                    if c[0] + dims[0] * (c[1] + dims[1] * c[2]) != *key {
                        continue;
                    }
                    if pair_intersects(mesh, tris[i as usize], tris[j as usize]) {
                        count += 1;
                    }
                }
            }
            count
        })
        .sum()
}

/// Whether triangles `s` and `t` of `mesh` intersect, handling shared vertices.
fn pair_intersects(mesh: &TriangleMesh, s: usize, t: usize) -> bool {
    let (ts, tt) = (mesh.triangles[s], mesh.triangles[t]);
    let shared: Vec<(usize, usize)> = (0..3)
        .flat_map(|i| (0..3).map(move |j| (i, j)))
        .filter(|&(i, j)| ts[i] == tt[j])
        .collect();
    let a = mesh.triangle_vertices(s);
    let b = mesh.triangle_vertices(t);
    match shared.len() {
        0 => triangles_intersect(&a, &b),
        1 => {
            // Only the edge opposite the shared corner can pierce the other triangle.
            let (i, j) = shared[0];
            let ea = (a[(i + 1) % 3], a[(i + 2) % 3]);
            let eb = (b[(j + 1) % 3], b[(j + 2) % 3]);
            segment_crosses_triangle(&ea.0, &ea.1, &b) || segment_crosses_triangle(&eb.0, &eb.1, &a)
        }
        _ => false,
    }
}

/// Relative tolerance of the orientation tests (in units of the cube of the
/// longest edge involved).
const ORIENT_REL_EPS: f64 = 1e-10;

fn orient3d(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3) -> f64 {
    (b - a).cross(&(c - a)).dot(&(d - a))
}

fn max_edge(tri: &[Vec3; 3]) -> f64 {
    (tri[1] - tri[0])
        .norm()
        .max((tri[2] - tri[1]).norm())
        .max((tri[0] - tri[2]).norm())
}

/// Whether segment `p`–`q` properly crosses the interior of triangle `tri`
/// (non-coplanar crossing; touching within tolerance does not count).
pub fn segment_crosses_triangle(p: &Vec3, q: &Vec3, tri: &[Vec3; 3]) -> bool {
    let scale = max_edge(tri).max((q - p).norm());
    let eps = ORIENT_REL_EPS * scale * scale * scale;
    let [a, b, c] = tri;
    let sp = orient3d(a, b, c, p);
    let sq = orient3d(a, b, c, q);
    if !((sp > eps && sq < -eps) || (sp < -eps && sq > eps)) {
        return false;
    }
    let t1 = orient3d(p, q, a, b);
    let t2 = orient3d(p, q, b, c);
    let t3 = orient3d(p, q, c, a);
    (t1 > eps && t2 > eps && t3 > eps) || (t1 < -eps && t2 < -eps && t3 < -eps)
}

/// Whether two triangles intersect (share interior points). Non-coplanar pairs
/// intersect iff an edge of one crosses the other; coplanar pairs are tested in
/// the plane (proper edge crossings or a corner strictly inside the other).
pub fn triangles_intersect(a: &[Vec3; 3], b: &[Vec3; 3]) -> bool {
    let scale = max_edge(a).max(max_edge(b));
    let eps = ORIENT_REL_EPS * scale * scale * scale;
    let da = b.map(|p| orient3d(&a[0], &a[1], &a[2], &p));
    if da.iter().all(|&d| d > eps) || da.iter().all(|&d| d < -eps) {
        return false;
    }
    let db = a.map(|p| orient3d(&b[0], &b[1], &b[2], &p));
    if db.iter().all(|&d| d > eps) || db.iter().all(|&d| d < -eps) {
        return false;
    }
    if da.iter().all(|d| d.abs() <= eps) {
        return coplanar_intersect(a, b);
    }
    (0..3).any(|k| segment_crosses_triangle(&a[k], &a[(k + 1) % 3], b))
        || (0..3).any(|k| segment_crosses_triangle(&b[k], &b[(k + 1) % 3], a))
}

fn coplanar_intersect(a: &[Vec3; 3], b: &[Vec3; 3]) -> bool {
    let n = (a[1] - a[0]).cross(&(a[2] - a[0]));
    let axis = n.iamax();
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let pa = a.map(|p| [p[u], p[v]]);
    let pb = b.map(|p| [p[u], p[v]]);
    let scale = max_edge(a).max(max_edge(b));
    let eps = 1e-10 * scale * scale;
    let o2 = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let sign = |x: f64| {
        if x > eps {
            1
        } else if x < -eps {
            -1
        } else {
            0
        }
    };
    for i in 0..3 {
        for j in 0..3 {
            let (p1, p2) = (pa[i], pa[(i + 1) % 3]);
            let (q1, q2) = (pb[j], pb[(j + 1) % 3]);
            let s1 = sign(o2(p1, p2, q1)) * sign(o2(p1, p2, q2));
            let s2 = sign(o2(q1, q2, p1)) * sign(o2(q1, q2, p2));
            if s1 < 0 && s2 < 0 {
                return true;
            }
        }
    }
    let strictly_inside = |t: &[[f64; 2]; 3], p: [f64; 2]| {
        let s = [
            sign(o2(t[0], t[1], p)),
            sign(o2(t[1], t[2], p)),
            sign(o2(t[2], t[0], p)),
        ];
        s.iter().all(|&x| x > 0) || s.iter().all(|&x| x < 0)
    };
    pb.iter().any(|&p| strictly_inside(&pa, p)) || pa.iter().any(|&p| strictly_inside(&pb, p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use crate::testing::box_mesh as cuboid;

    fn merged(a: &TriangleMesh, b: &TriangleMesh) -> TriangleMesh {
        let mut m = a.clone();
        let off = m.vertices.len() as u32;
        m.vertices.extend(&b.vertices);
        m.triangles
            .extend(b.triangles.iter().map(|t| t.map(|i| i + off)));
        m
    }

    fn unit() -> TriangleMesh {
        cuboid(Vec3::zeros(), Vec3::new(1.0, 1.0, 1.0))
    }

    #[test]
    fn cube_is_solid() {
        let r = check_mesh(&unit());
        assert!(r.is_solid(), "{r:?}");
        assert_eq!(r.components, 1);
        assert!((r.volume_m3 - 1.0).abs() < 1e-12);
        assert!(r.failures().is_empty());
    }

    #[test]
    fn missing_triangle_is_not_watertight() {
        let mut m = unit();
        m.triangles.pop();
        let r = check_mesh(&m);
        assert!(!r.watertight && r.edge_manifold && r.consistently_oriented);
        assert_eq!(r.boundary_edges, 3);
        assert!(!r.is_solid());
    }

    #[test]
    fn flipped_triangle_is_inconsistent() {
        let mut m = unit();
        m.triangles[3].swap(0, 1);
        let r = check_mesh(&m);
        assert!(r.watertight && !r.consistently_oriented && !r.is_solid());
    }

    #[test]
    fn inside_out_cube_has_negative_volume() {
        let mut m = unit();
        for t in &mut m.triangles {
            t.swap(0, 1);
        }
        let r = check_mesh(&m);
        assert!(r.watertight && r.consistently_oriented && r.volume_m3 < 0.0 && !r.is_solid());
    }

    #[test]
    fn fin_on_an_edge_is_non_manifold() {
        let mut m = unit();
        m.vertices.push(Vec3::new(0.5, -1.0, -1.0));
        m.triangles.push([0, 1, 8]);
        let r = check_mesh(&m);
        assert_eq!(r.non_manifold_edges, 1);
        assert!(!r.edge_manifold && !r.watertight && !r.is_solid());
    }

    #[test]
    fn disjoint_cubes_are_two_solid_components() {
        let m = merged(
            &unit(),
            &cuboid(Vec3::new(2.0, 0.0, 0.0), Vec3::new(3.0, 1.0, 1.0)),
        );
        let r = check_mesh(&m);
        assert!(r.is_solid(), "{r:?}");
        assert_eq!(r.components, 2);
    }

    #[test]
    fn overlapping_cubes_self_intersect() {
        let m = merged(
            &unit(),
            &cuboid(Vec3::new(0.5, 0.3, 0.2), Vec3::new(1.5, 1.3, 1.2)),
        );
        let r = check_mesh(&m);
        assert!(r.self_intersections > 0);
        assert!(!r.is_solid());
        // Nested cubes do not intersect (but are still not a valid single solid shell).
        let nested = merged(&unit(), &cuboid(Vec3::repeat(0.25), Vec3::repeat(0.75)));
        assert_eq!(check_mesh(&nested).self_intersections, 0);
    }

    #[test]
    fn triangle_pairs_known_answers() {
        let t = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let piercing = [
            Vec3::new(0.2, 0.2, -1.0),
            Vec3::new(0.2, 0.2, 1.0),
            Vec3::new(0.3, 0.3, 1.0),
        ];
        assert!(triangles_intersect(&t, &piercing));
        let above = piercing.map(|p| p + Vec3::new(0.0, 0.0, 2.5));
        assert!(!triangles_intersect(&t, &above));
        let beside = piercing.map(|p| p + Vec3::new(2.0, 0.0, 0.0));
        assert!(!triangles_intersect(&t, &beside));
        let coplanar = t.map(|p| p * 0.5 + Vec3::new(0.1, 0.1, 0.0));
        assert!(triangles_intersect(&t, &coplanar));
        let coplanar_far = t.map(|p| p + Vec3::new(3.0, 0.0, 0.0));
        assert!(!triangles_intersect(&t, &coplanar_far));
        // Touching corner to face is not an intersection.
        let touching = [
            Vec3::new(0.2, 0.2, 0.0),
            Vec3::new(0.2, 0.2, 1.0),
            Vec3::new(0.3, 0.4, 1.0),
        ];
        assert!(!triangles_intersect(&t, &touching));
    }

    #[test]
    fn grid_broad_phase_matches_brute_force() {
        for seed in 0..4 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut m = TriangleMesh::default();
            for i in 0..300u32 {
                let c = Vec3::new(rng.random(), rng.random(), rng.random()) * 4.0;
                for _ in 0..3 {
                    let d = Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
                    m.vertices.push(c + d * 0.6);
                }
                m.triangles.push([3 * i, 3 * i + 1, 3 * i + 2]);
            }
            let valid = vec![true; m.triangles.len()];
            let mut brute = 0;
            for s in 0..m.triangles.len() {
                for t in s + 1..m.triangles.len() {
                    if pair_intersects(&m, s, t) {
                        brute += 1;
                    }
                }
            }
            assert!(brute > 0, "seed {seed}: test needs intersections");
            assert_eq!(count_self_intersections(&m, &valid), brute, "seed {seed}");
        }
    }

    #[test]
    fn shared_vertex_pierce_is_found() {
        // Two triangles sharing vertex 0, the second one's far edge piercing the first.
        let m = TriangleMesh::new(
            vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
                Vec3::new(0.5, 0.5, -1.0),
                Vec3::new(0.5, 0.5, 1.0),
            ],
            vec![[0, 1, 2], [0, 3, 4]],
        );
        assert!(pair_intersects(&m, 0, 1));
        let m2 = TriangleMesh::new(m.vertices.clone(), vec![[0, 1, 2], [0, 4, 1]]);
        assert!(!pair_intersects(&m2, 0, 1));
    }
}
