//! A bounding-volume hierarchy over triangles for exact, fast ray casting
//! (nearest hit and any-hit occlusion). Median split on the longest centroid
//! axis, leaves of up to [`LEAF_SIZE`] triangles, `f32` storage.

use f2e_geom::{TriangleMesh, Vec3};

/// Most triangles in a leaf.
const LEAF_SIZE: usize = 4;

type V3 = [f32; 3];

#[inline]
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline]
fn dot(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[derive(Clone, Copy, Debug)]
struct Node {
    min: V3,
    max: V3,
    /// Leaf: first index into `order`; inner: index of the left child (right = left + 1).
    first_or_left: u32,
    /// Leaf: number of triangles; inner: 0.
    count: u32,
}

#[derive(Clone, Copy, Debug)]
struct Tri {
    v0: V3,
    e1: V3,
    e2: V3,
}

/// The nearest intersection of a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Ray parameter: hit = origin + t·dir (with an unnormalised `dir`, t is in its units).
    pub t: f64,
    /// Index of the triangle in the mesh.
    pub triangle: u32,
    /// Barycentric coordinates (weights of vertices 1 and 2).
    pub bary: (f64, f64),
}

/// A BVH over the triangles of a mesh.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
    tris: Vec<Tri>,
    /// Mesh triangle index of each stored triangle.
    order: Vec<u32>,
}

impl Bvh {
    /// Builds the hierarchy over `mesh` (O(n log n)).
    pub fn build(mesh: &TriangleMesh) -> Self {
        let n = mesh.triangles.len();
        let tri_pts: Vec<[V3; 3]> = (0..n)
            .map(|t| {
                mesh.triangle_vertices(t)
                    .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            })
            .collect();
        let centroids: Vec<V3> = tri_pts
            .iter()
            .map(|[a, b, c]| {
                [
                    (a[0] + b[0] + c[0]) / 3.0,
                    (a[1] + b[1] + c[1]) / 3.0,
                    (a[2] + b[2] + c[2]) / 3.0,
                ]
            })
            .collect();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let mut nodes = vec![Node {
            min: [0.0; 3],
            max: [0.0; 3],
            first_or_left: 0,
            count: n as u32,
        }];
        let mut stack = vec![(0usize, 0usize, n)];
        while let Some((node_id, start, end)) = stack.pop() {
            let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
            let (mut clo, mut chi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
            for &t in &order[start..end] {
                for p in &tri_pts[t as usize] {
                    for k in 0..3 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                let c = centroids[t as usize];
                for k in 0..3 {
                    clo[k] = clo[k].min(c[k]);
                    chi[k] = chi[k].max(c[k]);
                }
            }
            nodes[node_id].min = lo;
            nodes[node_id].max = hi;
            let count = end - start;
            let ext = sub(chi, clo);
            let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
                0
            } else if ext[1] >= ext[2] {
                1
            } else {
                2
            };
            if count <= LEAF_SIZE || ext[axis] <= 0.0 {
                nodes[node_id].first_or_left = start as u32;
                nodes[node_id].count = count as u32;
                continue;
            }
            let mid = start + count / 2;
            order[start..end].select_nth_unstable_by(count / 2, |a, b| {
                centroids[*a as usize][axis].total_cmp(&centroids[*b as usize][axis])
            });
            let left = nodes.len();
            let blank = Node {
                min: [0.0; 3],
                max: [0.0; 3],
                first_or_left: 0,
                count: 0,
            };
            nodes.push(blank);
            nodes.push(blank);
            nodes[node_id].first_or_left = left as u32;
            nodes[node_id].count = 0;
            stack.push((left, start, mid));
            stack.push((left + 1, mid, end));
        }
        let tris = order
            .iter()
            .map(|&t| {
                let [a, b, c] = tri_pts[t as usize];
                Tri {
                    v0: a,
                    e1: sub(b, a),
                    e2: sub(c, a),
                }
            })
            .collect();
        Self { nodes, tris, order }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// Whether the hierarchy holds no triangle.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    #[inline]
    fn slab(node: &Node, o: V3, inv: V3, t_max: f32) -> Option<f32> {
        let mut t0 = 0.0f32;
        let mut t1 = t_max;
        for k in 0..3 {
            let a = (node.min[k] - o[k]) * inv[k];
            let b = (node.max[k] - o[k]) * inv[k];
            let (near, far) = if a < b { (a, b) } else { (b, a) };
            t0 = t0.max(near);
            t1 = t1.min(far);
            if t0 > t1 {
                return None;
            }
        }
        Some(t0)
    }

    /// Möller–Trumbore; returns (t, u, v), both faces.
    #[inline]
    fn hit_tri(tri: &Tri, o: V3, d: V3, t_min: f32, t_max: f32) -> Option<(f32, f32, f32)> {
        let p = cross(d, tri.e2);
        let det = dot(tri.e1, p);
        if det.abs() < 1e-20 {
            return None;
        }
        let inv_det = 1.0 / det;
        let s = sub(o, tri.v0);
        let u = dot(s, p) * inv_det;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let q = cross(s, tri.e1);
        let v = dot(d, q) * inv_det;
        if v < 0.0 || u + v > 1.0 {
            return None;
        }
        let t = dot(tri.e2, q) * inv_det;
        (t > t_min && t < t_max).then_some((t, u, v))
    }

    fn traverse(
        &self,
        origin: &Vec3,
        dir: &Vec3,
        t_min: f64,
        t_max: f64,
        any: bool,
    ) -> Option<RayHit> {
        if self.nodes.is_empty() || self.tris.is_empty() {
            return None;
        }
        let o = [origin.x as f32, origin.y as f32, origin.z as f32];
        let d = [dir.x as f32, dir.y as f32, dir.z as f32];
        let inv = d.map(|c| {
            if c.abs() > 1e-30 {
                1.0 / c
            } else {
                1e30_f32.copysign(c)
            }
        });
        let (t_min, mut best_t) = (t_min as f32, t_max as f32);
        let mut best: Option<(u32, f32, f32)> = None;
        let mut stack = [0u32; 64];
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let node = &self.nodes[stack[sp] as usize];
            if Self::slab(node, o, inv, best_t).is_none() {
                continue;
            }
            if node.count > 0 {
                let first = node.first_or_left as usize;
                for i in first..first + node.count as usize {
                    if let Some((t, u, v)) = Self::hit_tri(&self.tris[i], o, d, t_min, best_t) {
                        best_t = t;
                        best = Some((i as u32, u, v));
                        if any {
                            break;
                        }
                    }
                }
                if any && best.is_some() {
                    break;
                }
            } else {
                let l = node.first_or_left;
                let tl = Self::slab(&self.nodes[l as usize], o, inv, best_t);
                let tr = Self::slab(&self.nodes[l as usize + 1], o, inv, best_t);
                match (tl, tr) {
                    (Some(a), Some(b)) => {
                        let (near, far) = if a <= b { (l, l + 1) } else { (l + 1, l) };
                        if sp + 2 <= stack.len() {
                            stack[sp] = far;
                            stack[sp + 1] = near;
                            sp += 2;
                        }
                    }
                    (Some(_), None) => {
                        stack[sp] = l;
                        sp += 1;
                    }
                    (None, Some(_)) => {
                        stack[sp] = l + 1;
                        sp += 1;
                    }
                    (None, None) => {}
                }
            }
        }
        best.map(|(i, u, v)| RayHit {
            t: best_t as f64,
            triangle: self.order[i as usize],
            bary: (u as f64, v as f64),
        })
    }

    /// The nearest hit of the ray `origin + t·dir` with `t_min < t < t_max`.
    pub fn intersect(&self, origin: &Vec3, dir: &Vec3, t_min: f64, t_max: f64) -> Option<RayHit> {
        self.traverse(origin, dir, t_min, t_max, false)
    }

    /// Whether anything blocks the ray for `t_min < t < t_max`.
    pub fn occluded(&self, origin: &Vec3, dir: &Vec3, t_min: f64, t_max: f64) -> bool {
        self.traverse(origin, dir, t_min, t_max, true).is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn brute(mesh: &TriangleMesh, o: &Vec3, d: &Vec3) -> Option<(f64, u32)> {
        let mut best: Option<(f64, u32)> = None;
        for t in 0..mesh.triangles.len() {
            let [a, b, c] = mesh.triangle_vertices(t);
            let e1 = b - a;
            let e2 = c - a;
            let p = d.cross(&e2);
            let det = e1.dot(&p);
            if det.abs() < 1e-15 {
                continue;
            }
            let s = o - a;
            let u = s.dot(&p) / det;
            let q = s.cross(&e1);
            let v = d.dot(&q) / det;
            let tt = e2.dot(&q) / det;
            if u >= 0.0
                && v >= 0.0
                && u + v <= 1.0
                && tt > 0.0
                && best.is_none_or(|(bt, _)| tt < bt)
            {
                best = Some((tt, t as u32));
            }
        }
        best
    }

    #[test]
    fn matches_brute_force_on_random_triangles() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut verts = Vec::new();
        let mut tris = Vec::new();
        for i in 0..300u32 {
            let c = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            for _ in 0..3 {
                verts.push(
                    c + Vec3::new(
                        rng.random_range(-0.2..0.2),
                        rng.random_range(-0.2..0.2),
                        rng.random_range(-0.2..0.2),
                    ),
                );
            }
            tris.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        let mesh = TriangleMesh::new(verts, tris);
        let bvh = Bvh::build(&mesh);
        let mut hits = 0;
        for _ in 0..2000 {
            let o = Vec3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                -4.0,
            );
            let d = Vec3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                1.0,
            );
            let got = bvh.intersect(&o, &d, 0.0, 1e9);
            let want = brute(&mesh, &o, &d);
            match (got, want) {
                (Some(g), Some((t, _))) => {
                    hits += 1;
                    assert!((g.t - t).abs() < 1e-4 * t.max(1.0), "{} vs {t}", g.t);
                }
                (None, None) => {}
                (g, w) => panic!("mismatch {g:?} vs {w:?}"),
            }
            assert_eq!(bvh.occluded(&o, &d, 0.0, 1e9), want.is_some());
        }
        assert!(hits > 100);
    }
}
