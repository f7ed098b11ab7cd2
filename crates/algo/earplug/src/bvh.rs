//! A bounding-volume hierarchy over a triangle mesh: closest point, signed
//! distance and first ray hit.
//!
//! Median split on the longest centroid axis, leaves of a few triangles, and a
//! depth-first query that visits the nearer child first and prunes by box
//! distance. The sign of the distance comes from the angle-weighted
//! pseudonormal of the closest feature (Bærentzen & Aanæs, "Signed distance
//! computation using the angle weighted pseudonormal", IEEE TVCG 2005): exact
//! for closed meshes and, near the surface, for open ones (positive on the side
//! the normals point to).

use f2e_geom::{TriangleMesh, Vec3};

use crate::closest_point_triangle::{TriangleFeature, closest_point_triangle};
use crate::edge_hash::{EdgeMap, edge_map};

/// Boundary hits are signed by the triangles within this factor of the distance.
const BOUNDARY_VOTE_FACTOR: f64 = 1.5;

/// Triangles per leaf.
const LEAF_SIZE: usize = 4;

/// Relative slack on the bound a known mesh point gives a closest-point query.
const KNOWN_SLACK: f64 = 1e-6;

/// Absolute slack on that bound, m.
const KNOWN_SLACK_M: f64 = 1e-9;

#[derive(Clone, Debug)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    /// Leaf: first triangle slot; inner: index of the left child (right = left + 1).
    start: u32,
    /// Leaf: triangle count; inner: 0.
    count: u32,
}

/// The closest point on the mesh to a query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestHit {
    /// The closest point, m.
    pub point: Vec3,
    /// Index of its triangle.
    pub triangle: usize,
    /// Squared distance to the query, m².
    pub distance_sq: f64,
    /// The feature of the triangle it lies on.
    pub feature: TriangleFeature,
}

/// A BVH over the triangles of a mesh, with pseudonormals for signed distance.
#[derive(Clone, Debug)]
pub struct TriangleBvh {
    tris: Vec<[Vec3; 3]>,
    order: Vec<u32>,
    nodes: Vec<Node>,
    face_normals: Vec<Vec3>,
    /// Per triangle, the pseudonormals of its three edges.
    edge_normals: Vec<[Vec3; 3]>,
    /// Per vertex, the angle-weighted pseudonormal.
    vertex_normals: Vec<Vec3>,
    indices: Vec<[u32; 3]>,
    /// Per triangle, whether each edge is used by this triangle only.
    boundary_edge: Vec<[bool; 3]>,
    /// Per vertex, whether it touches a boundary edge.
    boundary_vertex: Vec<bool>,
}

impl TriangleBvh {
    /// Builds the hierarchy. Degenerate triangles are kept (they only contribute
    /// as segments); indices must be in range (`mesh.validate()`).
    pub fn new(mesh: &TriangleMesh) -> Self {
        let mut bvh = Self::geometry_only(mesh);
        let (face_normals, edge_normals, vertex_normals) = pseudonormals(mesh, &bvh.tris);
        let (boundary_edge, boundary_vertex) = boundaries(mesh);
        bvh.face_normals = face_normals;
        bvh.edge_normals = edge_normals;
        bvh.vertex_normals = vertex_normals;
        bvh.boundary_edge = boundary_edge;
        bvh.boundary_vertex = boundary_vertex;
        bvh
    }

    /// The hierarchy without pseudonormals and boundary flags, for
    /// [`Self::closest_point`] and [`Self::ray_hit`] only (the signed queries
    /// need [`Self::new`]); the same tree as `new` builds, at a fraction of
    /// the cost.
    pub(crate) fn geometry_only(mesh: &TriangleMesh) -> Self {
        let tris: Vec<[Vec3; 3]> = (0..mesh.triangles.len())
            .map(|t| mesh.triangle_vertices(t))
            .collect();
        let centroids: Vec<Vec3> = tris.iter().map(|t| (t[0] + t[1] + t[2]) / 3.0).collect();
        let mut order: Vec<u32> = (0..tris.len() as u32).collect();
        let mut nodes = vec![Node {
            lo: Vec3::zeros(),
            hi: Vec3::zeros(),
            start: 0,
            count: 0,
        }];
        if !tris.is_empty() {
            build(&tris, &centroids, &mut order, &mut nodes, 0, 0, tris.len());
        }
        Self {
            boundary_edge: Vec::new(),
            boundary_vertex: Vec::new(),
            tris,
            order,
            nodes,
            face_normals: Vec::new(),
            edge_normals: Vec::new(),
            vertex_normals: Vec::new(),
            indices: mesh.triangles.clone(),
        }
    }

    /// The triangles indexed, in mesh order.
    pub(crate) fn triangles(&self) -> &[[Vec3; 3]] {
        &self.tris
    }

    /// Number of triangles indexed.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// The closest point on the mesh within `max_dist_m` (use `f64::INFINITY`
    /// for no limit), or `None` if there is none.
    pub fn closest_point(&self, p: &Vec3, max_dist_m: f64) -> Option<ClosestHit> {
        self.closest_point_near(p, max_dist_m, None)
    }

    /// [`Self::closest_point`] with `known`, any point on the mesh (e.g. the
    /// closest point of a neighbouring query): its distance bounds the
    /// search, so nearby queries in a row cost little. The answer is the
    /// same as without it (the subtrees it prunes hold nothing as close as
    /// the closest point, and the rest is visited in the same order).
    pub fn closest_point_near(
        &self,
        p: &Vec3,
        max_dist_m: f64,
        known: Option<&Vec3>,
    ) -> Option<ClosestHit> {
        let max_dist_m = match known {
            // Slack so rounding cannot prune the true closest triangle.
            Some(k) => max_dist_m.min((k - p).norm() * (1.0 + KNOWN_SLACK) + KNOWN_SLACK_M),
            None => max_dist_m,
        };
        if self.tris.is_empty() {
            return None;
        }
        let mut best: Option<ClosestHit> = None;
        let mut best_d2 = max_dist_m * max_dist_m;
        let mut stack: Vec<(u32, f64)> = Vec::with_capacity(64);
        stack.push((0, box_distance_sq(p, &self.nodes[0])));
        while let Some((ni, d2)) = stack.pop() {
            if d2 > best_d2 {
                continue;
            }
            let node = &self.nodes[ni as usize];
            if node.count > 0 {
                for slot in node.start..node.start + node.count {
                    let t = self.order[slot as usize] as usize;
                    let (q, feature) = closest_point_triangle(p, &self.tris[t]);
                    let dq = (q - p).norm_squared();
                    if dq <= best_d2 {
                        best_d2 = dq;
                        best = Some(ClosestHit {
                            point: q,
                            triangle: t,
                            distance_sq: dq,
                            feature,
                        });
                    }
                }
            } else {
                let (l, r) = (node.start, node.start + 1);
                let dl = box_distance_sq(p, &self.nodes[l as usize]);
                let dr = box_distance_sq(p, &self.nodes[r as usize]);
                // Push the farther child first so the nearer one is visited first.
                if dl < dr {
                    stack.push((r, dr));
                    stack.push((l, dl));
                } else {
                    stack.push((l, dl));
                    stack.push((r, dr));
                }
            }
        }
        best
    }

    /// The pseudonormal of the feature `hit` lies on.
    pub fn hit_normal(&self, hit: &ClosestHit) -> Vec3 {
        match hit.feature {
            TriangleFeature::Face => self.face_normals[hit.triangle],
            TriangleFeature::Edge(k) => self.edge_normals[hit.triangle][k as usize],
            TriangleFeature::Vertex(k) => {
                self.vertex_normals[self.indices[hit.triangle][k as usize] as usize]
            }
        }
    }

    /// Signed distance to the mesh, positive on the side the normals point to,
    /// or `None` when nothing lies within `max_dist_m`.
    ///
    /// When the closest feature lies on an open boundary (where the
    /// pseudonormal says nothing about the far side, e.g. a seam between
    /// surface pieces), the sign is a vote of the triangles within
    /// `BOUNDARY_VOTE_FACTOR` times the distance, each by the side of its
    /// plane the query is on, weighted by area over squared distance.
    pub fn signed_distance(&self, p: &Vec3, max_dist_m: f64) -> Option<f64> {
        let hit = self.closest_point(p, max_dist_m)?;
        Some(self.signed_distance_of(p, &hit))
    }

    /// The signed distance of `p` given its closest point `hit` (from
    /// [`Self::closest_point`] or [`Self::closest_point_near`]), signed as
    /// [`Self::signed_distance`] does.
    pub fn signed_distance_of(&self, p: &Vec3, hit: &ClosestHit) -> f64 {
        let d = hit.distance_sq.sqrt();
        let side = if self.on_boundary(hit) {
            self.sign_vote(p, d * BOUNDARY_VOTE_FACTOR + 1e-4)
        } else {
            (p - hit.point).dot(&self.hit_normal(hit))
        };
        if side < 0.0 { -d } else { d }
    }

    /// Whether `hit` lies on an open boundary (edge of one triangle, or a vertex touching one).
    pub fn on_boundary(&self, hit: &ClosestHit) -> bool {
        match hit.feature {
            TriangleFeature::Face => false,
            TriangleFeature::Edge(k) => self.boundary_edge[hit.triangle][k as usize],
            TriangleFeature::Vertex(k) => {
                self.boundary_vertex[self.indices[hit.triangle][k as usize] as usize]
            }
        }
    }

    /// Area/distance²-weighted vote of the sides of the triangles within `radius_m`.
    fn sign_vote(&self, p: &Vec3, radius_m: f64) -> f64 {
        let r2 = radius_m * radius_m;
        let mut vote = 0.0;
        let mut stack = vec![0u32];
        while let Some(ni) = stack.pop() {
            let node = &self.nodes[ni as usize];
            if box_distance_sq(p, node) > r2 {
                continue;
            }
            if node.count > 0 {
                for slot in node.start..node.start + node.count {
                    let t = self.order[slot as usize] as usize;
                    let (q, _) = closest_point_triangle(p, &self.tris[t]);
                    let dq2 = (q - p).norm_squared();
                    if dq2 > r2 {
                        continue;
                    }
                    let tri = &self.tris[t];
                    let area = 0.5 * (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).norm();
                    let side = (p - q).dot(&self.face_normals[t]);
                    vote += area / (dq2 + 1e-12) * side.signum();
                }
            } else {
                stack.push(node.start);
                stack.push(node.start + 1);
            }
        }
        vote
    }

    /// The first intersection of the ray `origin + t * dir` (`dir` need not be
    /// unit) with `t` in `(t_min, t_max)`: returns `(t, triangle)`.
    pub fn ray_hit(
        &self,
        origin: &Vec3,
        dir: &Vec3,
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, usize)> {
        if self.tris.is_empty() {
            return None;
        }
        let inv = dir.map(|x| 1.0 / x);
        let mut best = t_max;
        let mut found = None;
        let mut stack = vec![0u32];
        while let Some(ni) = stack.pop() {
            let node = &self.nodes[ni as usize];
            if !ray_box(origin, &inv, node, t_min, best) {
                continue;
            }
            if node.count > 0 {
                for slot in node.start..node.start + node.count {
                    let t = self.order[slot as usize] as usize;
                    if let Some(s) = ray_triangle(origin, dir, &self.tris[t])
                        && s > t_min
                        && s < best
                    {
                        best = s;
                        found = Some((s, t));
                    }
                }
            } else {
                stack.push(node.start);
                stack.push(node.start + 1);
            }
        }
        found
    }
}

fn build(
    tris: &[[Vec3; 3]],
    centroids: &[Vec3],
    order: &mut [u32],
    nodes: &mut Vec<Node>,
    ni: usize,
    start: usize,
    end: usize,
) {
    let first = tris[order[start] as usize][0];
    let (mut lo, mut hi) = (first, first);
    let (mut clo, mut chi) = (
        centroids[order[start] as usize],
        centroids[order[start] as usize],
    );
    for &t in &order[start..end] {
        for v in &tris[t as usize] {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        clo = clo.inf(&centroids[t as usize]);
        chi = chi.sup(&centroids[t as usize]);
    }
    nodes[ni].lo = lo;
    nodes[ni].hi = hi;
    if end - start <= LEAF_SIZE || (chi - clo).max() <= 0.0 {
        nodes[ni].start = start as u32;
        nodes[ni].count = (end - start) as u32;
        return;
    }
    let axis = (chi - clo).imax();
    let mid = start + (end - start) / 2;
    order[start..end].select_nth_unstable_by(mid - start, |&a, &b| {
        centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
    });
    let left = nodes.len();
    let empty = Node {
        lo: Vec3::zeros(),
        hi: Vec3::zeros(),
        start: 0,
        count: 0,
    };
    nodes.push(empty.clone());
    nodes.push(empty);
    nodes[ni].start = left as u32;
    nodes[ni].count = 0;
    build(tris, centroids, order, nodes, left, start, mid);
    build(tris, centroids, order, nodes, left + 1, mid, end);
}

fn box_distance_sq(p: &Vec3, node: &Node) -> f64 {
    let d = (node.lo - p).sup(&Vec3::zeros()).sup(&(p - node.hi));
    d.norm_squared()
}

fn ray_box(origin: &Vec3, inv: &Vec3, node: &Node, t_min: f64, t_max: f64) -> bool {
    let (mut t0, mut t1) = (t_min, t_max);
    for k in 0..3 {
        let a = (node.lo[k] - origin[k]) * inv[k];
        let b = (node.hi[k] - origin[k]) * inv[k];
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        // NaN (0 * inf) means the ray lies in the slab plane: keep the interval.
        if a.is_finite() || a == f64::INFINITY {
            t0 = t0.max(a);
        }
        if b.is_finite() || b == f64::NEG_INFINITY {
            t1 = t1.min(b);
        }
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Möller–Trumbore ray/triangle intersection: the ray parameter, if it hits.
fn ray_triangle(origin: &Vec3, dir: &Vec3, tri: &[Vec3; 3]) -> Option<f64> {
    let e1 = tri[1] - tri[0];
    let e2 = tri[2] - tri[0];
    let pv = dir.cross(&e2);
    let det = e1.dot(&pv);
    if det.abs() < 1e-30 {
        return None;
    }
    let inv = 1.0 / det;
    let tv = origin - tri[0];
    let u = tv.dot(&pv) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = tv.cross(&e1);
    let v = dir.dot(&qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(&qv) * inv)
}

/// Boundary flags of edges (per triangle corner) and vertices.
fn boundaries(mesh: &TriangleMesh) -> (Vec<[bool; 3]>, Vec<bool>) {
    let mut count: EdgeMap<u32> = edge_map(mesh.triangles.len() * 3 / 2);
    for idx in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (idx[k], idx[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let mut vertex = vec![false; mesh.vertices.len()];
    let edges = mesh
        .triangles
        .iter()
        .map(|idx| {
            [0, 1, 2].map(|k| {
                let (a, b) = (idx[k], idx[(k + 1) % 3]);
                let boundary = count.get(&(a.min(b), a.max(b))).copied().unwrap_or(0) == 1;
                if boundary {
                    vertex[a as usize] = true;
                    vertex[b as usize] = true;
                }
                boundary
            })
        })
        .collect();
    (edges, vertex)
}

type Pseudonormals = (Vec<Vec3>, Vec<[Vec3; 3]>, Vec<Vec3>);

/// Unit face normals, edge pseudonormals (sum of the adjacent face normals)
/// and angle-weighted vertex pseudonormals.
fn pseudonormals(mesh: &TriangleMesh, tris: &[[Vec3; 3]]) -> Pseudonormals {
    let face: Vec<Vec3> = tris
        .iter()
        .map(|t| {
            let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
            let len = n.norm();
            if len > 0.0 { n / len } else { Vec3::zeros() }
        })
        .collect();
    let mut edge_sum: EdgeMap<Vec3> = edge_map(tris.len() * 3 / 2);
    let mut vertex = vec![Vec3::zeros(); mesh.vertices.len()];
    for (t, idx) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (idx[k], idx[(k + 1) % 3]);
            *edge_sum
                .entry((a.min(b), a.max(b)))
                .or_insert_with(Vec3::zeros) += face[t];
            let p = tris[t][k];
            let u = tris[t][(k + 1) % 3] - p;
            let w = tris[t][(k + 2) % 3] - p;
            let denom = u.norm() * w.norm();
            if denom > 0.0 {
                let angle = (u.dot(&w) / denom).clamp(-1.0, 1.0).acos();
                vertex[idx[k] as usize] += face[t] * angle;
            }
        }
    }
    let edges = mesh
        .triangles
        .iter()
        .map(|idx| {
            [0, 1, 2].map(|k| {
                let (a, b) = (idx[k], idx[(k + 1) % 3]);
                edge_sum
                    .get(&(a.min(b), a.max(b)))
                    .copied()
                    .unwrap_or_else(Vec3::zeros)
            })
        })
        .collect();
    (face, edges, vertex)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A closed UV sphere with outward triangles.
    pub(crate) fn sphere(radius: f64, n_lat: usize, n_lon: usize) -> TriangleMesh {
        let mut v = vec![Vec3::new(0.0, 0.0, radius)];
        for i in 1..n_lat {
            let th = std::f64::consts::PI * i as f64 / n_lat as f64;
            for j in 0..n_lon {
                let ph = 2.0 * std::f64::consts::PI * j as f64 / n_lon as f64;
                v.push(Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * radius);
            }
        }
        v.push(Vec3::new(0.0, 0.0, -radius));
        let ring = |i: usize, j: usize| (1 + (i - 1) * n_lon + j % n_lon) as u32;
        let south = (v.len() - 1) as u32;
        let mut t = Vec::new();
        for j in 0..n_lon {
            t.push([0, ring(1, j), ring(1, j + 1)]);
            t.push([south, ring(n_lat - 1, j + 1), ring(n_lat - 1, j)]);
        }
        for i in 1..n_lat - 1 {
            for j in 0..n_lon {
                t.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
                t.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
            }
        }
        TriangleMesh::new(v, t)
    }

    #[test]
    fn closest_point_matches_brute_force() {
        let mesh = sphere(0.01, 24, 48);
        let bvh = TriangleBvh::new(&mesh);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..500 {
            let p = Vec3::new(rng.random(), rng.random(), rng.random()) * 0.04 - Vec3::repeat(0.02);
            let hit = bvh.closest_point(&p, f64::INFINITY).expect("non-empty");
            let brute = (0..mesh.triangles.len())
                .map(|t| {
                    (closest_point_triangle(&p, &mesh.triangle_vertices(t)).0 - p).norm_squared()
                })
                .fold(f64::INFINITY, f64::min);
            assert!((hit.distance_sq - brute).abs() < 1e-15);
            // Sign agrees with inside/outside of the sphere's polyhedron (radius test away from the surface).
            let sd = bvh.signed_distance(&p, f64::INFINITY).expect("non-empty");
            if (p.norm() - 0.01).abs() > 5e-4 {
                assert_eq!(sd > 0.0, p.norm() > 0.01, "p = {p:?}, sd = {sd}");
            }
        }
        assert!(bvh.closest_point(&Vec3::new(1.0, 0.0, 0.0), 0.1).is_none());
    }

    #[test]
    fn sign_is_exact_at_vertices_and_edges() {
        // A cube's corners and edges are where face normals alone get the sign wrong.
        let cube = f2e_geom::testing::box_mesh(Vec3::zeros(), Vec3::repeat(1.0));
        let bvh = TriangleBvh::new(&cube);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..2000 {
            let p = Vec3::new(rng.random(), rng.random(), rng.random()) * 3.0 - Vec3::repeat(1.0);
            let inside = p.iter().all(|&x| (0.0..=1.0).contains(&x));
            let outside_d = (p - p.map(|x| x.clamp(0.0, 1.0))).norm();
            let inside_d = p
                .iter()
                .map(|&x| x.min(1.0 - x))
                .fold(f64::INFINITY, f64::min);
            let expected = if inside { -inside_d } else { outside_d };
            let sd = bvh.signed_distance(&p, f64::INFINITY).expect("non-empty");
            assert!((sd - expected).abs() < 1e-9, "p {p:?}: {sd} vs {expected}");
        }
    }

    #[test]
    fn ray_hits_sphere_where_expected() {
        let r = 0.01;
        let mesh = sphere(r, 48, 96);
        let bvh = TriangleBvh::new(&mesh);
        let (t, _) = bvh
            .ray_hit(&Vec3::new(-0.05, 0.0, 0.0), &Vec3::x(), 0.0, f64::INFINITY)
            .expect("hits");
        assert!((t - 0.04).abs() < 1e-4, "t = {t}");
        // From the centre outwards: one radius.
        let (t2, _) = bvh
            .ray_hit(
                &Vec3::zeros(),
                &Vec3::new(0.0, 1.0, 1.0).normalize(),
                0.0,
                1.0,
            )
            .expect("hits");
        assert!((t2 - r).abs() < 1e-4);
        assert!(
            bvh.ray_hit(&Vec3::new(0.0, 0.02, 0.0), &Vec3::x(), 0.0, 1.0)
                .is_none()
        );
    }
}
