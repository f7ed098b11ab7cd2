//! A bounding-volume hierarchy over triangles: exact closest-point queries
//! (surface metrics) and first-hit ray casts (visibility, rendering of depth
//! maps in tests). Median split on the longest centroid axis, small leaves.

use f2e_geom::{TriangleMesh, Vec3};

/// Triangles per leaf.
const LEAF_SIZE: usize = 4;

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    /// Leaf: first triangle in `order`; inner: index of the left child (right = left + 1).
    first: u32,
    /// Triangles in a leaf; 0 for an inner node.
    count: u32,
}

/// The closest point of a mesh to a query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPoint {
    /// Index of the triangle it lies on.
    pub triangle: usize,
    /// The point.
    pub point: Vec3,
    /// Squared distance to the query, m².
    pub distance_sq: f64,
}

/// A BVH over the triangles of one mesh (a copy of their corners).
#[derive(Clone, Debug)]
pub struct TriangleBvh {
    nodes: Vec<Node>,
    order: Vec<u32>,
    corners: Vec<[Vec3; 3]>,
}

fn bounds_of(corners: &[[Vec3; 3]], ids: &[u32]) -> (Vec3, Vec3) {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for &i in ids {
        for p in &corners[i as usize] {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
    }
    (lo, hi)
}

impl TriangleBvh {
    /// Builds the hierarchy over all triangles of `mesh`.
    pub fn new(mesh: &TriangleMesh) -> Self {
        let corners: Vec<[Vec3; 3]> = (0..mesh.triangles.len())
            .map(|t| mesh.triangle_vertices(t))
            .collect();
        let mut order: Vec<u32> = (0..corners.len() as u32).collect();
        let centroids: Vec<Vec3> = corners.iter().map(|c| (c[0] + c[1] + c[2]) / 3.0).collect();
        let mut nodes = Vec::with_capacity(2 * corners.len() / LEAF_SIZE + 1);
        let (lo, hi) = bounds_of(&corners, &order);
        nodes.push(Node {
            lo,
            hi,
            first: 0,
            count: order.len() as u32,
        });
        let mut stack = vec![(0usize, 0usize, order.len())];
        while let Some((node, start, end)) = stack.pop() {
            if end - start <= LEAF_SIZE {
                continue;
            }
            let ids = &mut order[start..end];
            let (clo, chi) = ids.iter().fold(
                (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
                |(lo, hi), &i| {
                    (
                        lo.inf(&centroids[i as usize]),
                        hi.sup(&centroids[i as usize]),
                    )
                },
            );
            let axis = (chi - clo).imax();
            let mid = ids.len() / 2;
            ids.select_nth_unstable_by(mid, |&a, &b| {
                centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
            });
            let left = nodes.len();
            for (s, e) in [(start, start + mid), (start + mid, end)] {
                let (lo, hi) = bounds_of(&corners, &order[s..e]);
                nodes.push(Node {
                    lo,
                    hi,
                    first: s as u32,
                    count: (e - s) as u32,
                });
            }
            nodes[node].first = left as u32;
            nodes[node].count = 0;
            stack.push((left, start, start + mid));
            stack.push((left + 1, start + mid, end));
        }
        Self {
            nodes,
            order,
            corners,
        }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.corners.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.corners.is_empty()
    }

    /// The closest point on the mesh within `max_distance_m` of `query`.
    pub fn closest_point(&self, query: &Vec3, max_distance_m: f64) -> Option<ClosestPoint> {
        if self.corners.is_empty() {
            return None;
        }
        let mut best: Option<ClosestPoint> = None;
        let mut best_sq = max_distance_m * max_distance_m;
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if box_distance_sq(&node.lo, &node.hi, query) > best_sq {
                continue;
            }
            if node.count > 0 {
                for &t in &self.order[node.first as usize..(node.first + node.count) as usize] {
                    let c = &self.corners[t as usize];
                    let p = closest_point_on_triangle(query, &c[0], &c[1], &c[2]);
                    let d = (p - query).norm_squared();
                    if d <= best_sq {
                        best_sq = d;
                        best = Some(ClosestPoint {
                            triangle: t as usize,
                            point: p,
                            distance_sq: d,
                        });
                    }
                }
            } else {
                // Visit the nearer child first (pushed last).
                let (a, b) = (node.first, node.first + 1);
                let da = box_distance_sq(
                    &self.nodes[a as usize].lo,
                    &self.nodes[a as usize].hi,
                    query,
                );
                let db = box_distance_sq(
                    &self.nodes[b as usize].lo,
                    &self.nodes[b as usize].hi,
                    query,
                );
                if da < db {
                    stack.extend([b, a]);
                } else {
                    stack.extend([a, b]);
                }
            }
        }
        best
    }

    /// The first hit `(t, triangle)` of the ray `origin + t * dir` with
    /// `t` in `(t_min, t_max)` (`dir` need not be unit; `t` is in its units).
    pub fn first_hit(
        &self,
        origin: &Vec3,
        dir: &Vec3,
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, usize)> {
        if self.corners.is_empty() {
            return None;
        }
        let inv = dir.map(|d| 1.0 / d);
        let mut best: Option<(f64, usize)> = None;
        let mut t_best = t_max;
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if !ray_box(origin, &inv, &node.lo, &node.hi, t_min, t_best) {
                continue;
            }
            if node.count > 0 {
                for &t in &self.order[node.first as usize..(node.first + node.count) as usize] {
                    let c = &self.corners[t as usize];
                    if let Some(hit) = ray_triangle(origin, dir, &c[0], &c[1], &c[2])
                        && hit > t_min
                        && hit < t_best
                    {
                        t_best = hit;
                        best = Some((hit, t as usize));
                    }
                }
            } else {
                stack.extend([node.first, node.first + 1]);
            }
        }
        best
    }
}

impl TriangleBvh {
    /// Whether the ray `origin + t·dir` hits any triangle with
    /// `t_min < t < t_max`: an occlusion query, which stops at the first hit
    /// it meets instead of searching for the nearest (as [`Self::first_hit`]
    /// does) and allocates nothing.
    pub fn any_hit(&self, origin: &Vec3, dir: &Vec3, t_min: f64, t_max: f64) -> bool {
        if self.corners.is_empty() {
            return false;
        }
        let inv = dir.map(|d| 1.0 / d);
        // A median-split tree over at most 2^32 triangles is far shallower
        // than this; a deeper one falls back to the allocating search.
        let mut stack = [0u32; 96];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            if !ray_box(origin, &inv, &node.lo, &node.hi, t_min, t_max) {
                continue;
            }
            if node.count > 0 {
                for &t in &self.order[node.first as usize..(node.first + node.count) as usize] {
                    let c = &self.corners[t as usize];
                    if let Some(hit) = ray_triangle(origin, dir, &c[0], &c[1], &c[2])
                        && hit > t_min
                        && hit < t_max
                    {
                        return true;
                    }
                }
            } else if top + 2 <= stack.len() {
                stack[top] = node.first;
                stack[top + 1] = node.first + 1;
                top += 2;
            } else {
                return self.first_hit(origin, dir, t_min, t_max).is_some();
            }
        }
        false
    }
}

fn box_distance_sq(lo: &Vec3, hi: &Vec3, p: &Vec3) -> f64 {
    let d = (lo - p).sup(&Vec3::zeros()).sup(&(p - hi));
    d.norm_squared()
}

fn ray_box(origin: &Vec3, inv: &Vec3, lo: &Vec3, hi: &Vec3, t_min: f64, t_max: f64) -> bool {
    let (mut t0, mut t1) = (t_min, t_max);
    for k in 0..3 {
        let (mut a, mut b) = ((lo[k] - origin[k]) * inv[k], (hi[k] - origin[k]) * inv[k]);
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        // NaN (0 * inf, a ray in the box's plane) keeps the interval open.
        if a > t0 {
            t0 = a;
        }
        if b < t1 {
            t1 = b;
        }
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Möller–Trumbore, both faces.
pub(crate) fn ray_triangle(origin: &Vec3, dir: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let p = dir.cross(&e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-30 {
        return None;
    }
    let inv_det = 1.0 / det;
    let s = origin - a;
    let u = s.dot(&p) * inv_det;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(&e1);
    let v = dir.dot(&q) * inv_det;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(&q) * inv_det)
}

/// The closest point of triangle `abc` to `p` (Ericson, Real-Time Collision
/// Detection, §5.1.5).
pub(crate) fn closest_point_on_triangle(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_soup(n: usize, size: f64, seed: u64) -> TriangleMesh {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut v = Vec::new();
        let mut t = Vec::new();
        for i in 0..n {
            let c = Vec3::new(rng.random(), rng.random(), rng.random());
            for _ in 0..3 {
                v.push(c + size * Vec3::new(rng.random(), rng.random(), rng.random()));
            }
            t.push([3 * i as u32, 3 * i as u32 + 1, 3 * i as u32 + 2]);
        }
        TriangleMesh::new(v, t)
    }

    #[test]
    fn closest_point_matches_brute_force() {
        let mesh = random_soup(300, 0.05, 1);
        let bvh = TriangleBvh::new(&mesh);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..200 {
            let q = Vec3::new(
                rng.random_range(-0.2..1.2),
                rng.random_range(-0.2..1.2),
                rng.random_range(-0.2..1.2),
            );
            let brute = (0..mesh.triangles.len())
                .map(|t| {
                    let [a, b, c] = mesh.triangle_vertices(t);
                    (closest_point_on_triangle(&q, &a, &b, &c) - q).norm_squared()
                })
                .fold(f64::INFINITY, f64::min);
            let got = bvh.closest_point(&q, 10.0).unwrap();
            assert!(
                (got.distance_sq - brute).abs() < 1e-15,
                "{} vs {brute}",
                got.distance_sq
            );
        }
        assert!(bvh.closest_point(&Vec3::repeat(10.0), 0.1).is_none());
    }

    #[test]
    fn closest_point_on_triangle_is_no_farther_than_dense_samples() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..100 {
            let r = |rng: &mut ChaCha8Rng| Vec3::new(rng.random(), rng.random(), rng.random());
            let (a, b, c, p) = (r(&mut rng), r(&mut rng), r(&mut rng), r(&mut rng) * 2.0);
            let d = (closest_point_on_triangle(&p, &a, &b, &c) - p).norm();
            let n = 60;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let q = a + (b - a) * (i as f64 / n as f64) + (c - a) * (j as f64 / n as f64);
                    assert!(d <= (q - p).norm() + 1e-12);
                }
            }
        }
    }

    #[test]
    fn first_hit_matches_brute_force() {
        let mesh = random_soup(300, 0.2, 4);
        let bvh = TriangleBvh::new(&mesh);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut hits = 0;
        for _ in 0..300 {
            let o = Vec3::new(
                rng.random_range(-0.5..1.5),
                rng.random_range(-0.5..1.5),
                -1.0,
            );
            let d = (Vec3::new(rng.random(), rng.random(), 0.5) - o).normalize();
            let brute = (0..mesh.triangles.len())
                .filter_map(|t| {
                    let [a, b, c] = mesh.triangle_vertices(t);
                    ray_triangle(&o, &d, &a, &b, &c).filter(|&h| h > 0.0)
                })
                .fold(f64::INFINITY, f64::min);
            match bvh.first_hit(&o, &d, 0.0, f64::INFINITY) {
                Some((t, _)) => {
                    hits += 1;
                    assert!((t - brute).abs() < 1e-12);
                }
                None => assert!(brute.is_infinite()),
            }
            // The occlusion query agrees with brute force for a segment that
            // ends before, and one that ends after, the nearest hit.
            for t_max in [0.5 * brute.min(3.0), brute + 1e-6, f64::INFINITY] {
                assert_eq!(
                    bvh.any_hit(&o, &d, 0.0, t_max),
                    brute < t_max,
                    "t_max {t_max}"
                );
            }
        }
        assert!(
            hits > 20,
            "only {hits} hits: the test would not test anything"
        );
    }
}
