//! Closest point on a triangle, with the feature (face, edge, corner) it lies on.
//!
//! Ericson, *Real-Time Collision Detection* (2005), §5.1.5: Voronoi regions of
//! the corners and edges are tested in turn; otherwise the point projects into
//! the face. The feature picks the right pseudonormal for the sign of the
//! distance (Bærentzen & Aanæs 2005).

use f2e_geom::Vec3;

/// The part of a triangle the closest point lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TriangleFeature {
    /// The interior of the face.
    Face,
    /// Edge `k`, from corner `k` to corner `(k + 1) % 3`.
    Edge(u8),
    /// Corner `k`.
    Vertex(u8),
}

/// The closest point to `p` on triangle `[a, b, c]` and its feature.
pub fn closest_point_triangle(p: &Vec3, tri: &[Vec3; 3]) -> (Vec3, TriangleFeature) {
    let [a, b, c] = tri;
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, TriangleFeature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, TriangleFeature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, TriangleFeature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, TriangleFeature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, TriangleFeature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, TriangleFeature::Edge(1));
    }
    let denom = va + vb + vc;
    if denom.abs() <= f64::MIN_POSITIVE {
        // Degenerate (zero-area) triangle: fall back to its longest edge.
        return closest_on_longest_edge(p, tri);
    }
    let v = vb / denom;
    let w = vc / denom;
    (a + ab * v + ac * w, TriangleFeature::Face)
}

fn closest_on_longest_edge(p: &Vec3, tri: &[Vec3; 3]) -> (Vec3, TriangleFeature) {
    let k = (0..3)
        .max_by(|&i, &j| {
            let li = (tri[(i + 1) % 3] - tri[i]).norm_squared();
            let lj = (tri[(j + 1) % 3] - tri[j]).norm_squared();
            li.total_cmp(&lj)
        })
        .unwrap_or(0);
    let (s, e) = (tri[k], tri[(k + 1) % 3]);
    let d = e - s;
    let len2 = d.norm_squared();
    if len2 <= f64::MIN_POSITIVE {
        return (s, TriangleFeature::Vertex(k as u8));
    }
    let t = ((p - s).dot(&d) / len2).clamp(0.0, 1.0);
    (s + d * t, TriangleFeature::Edge(k as u8))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Reference: minimise over a fine barycentric sampling plus the exact edges.
    fn brute(p: &Vec3, tri: &[Vec3; 3]) -> f64 {
        let mut best = f64::INFINITY;
        for k in 0..3 {
            let (s, e) = (tri[k], tri[(k + 1) % 3]);
            let d = e - s;
            let t = ((p - s).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
            best = best.min((s + d * t - p).norm());
        }
        let n = (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).normalize();
        let q = p - n * n.dot(&(p - tri[0]));
        // Inside test by same-side signs.
        let inside = (0..3).all(|k| {
            let e = tri[(k + 1) % 3] - tri[k];
            e.cross(&(q - tri[k])).dot(&n) >= 0.0
        });
        if inside {
            best = best.min((q - p).norm());
        }
        best
    }

    #[test]
    fn matches_reference_on_random_triangles() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut r =
            || Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - Vec3::repeat(1.0);
        for _ in 0..2000 {
            let tri = [r(), r(), r()];
            let p = r() * 2.0;
            let (q, _) = closest_point_triangle(&p, &tri);
            assert!(((q - p).norm() - brute(&p, &tri)).abs() < 1e-9);
        }
    }

    #[test]
    fn features_are_right() {
        let tri = [Vec3::zeros(), Vec3::x(), Vec3::y()];
        assert_eq!(
            closest_point_triangle(&Vec3::new(0.2, 0.2, 1.0), &tri).1,
            TriangleFeature::Face
        );
        assert_eq!(
            closest_point_triangle(&Vec3::new(-1.0, -1.0, 0.0), &tri).1,
            TriangleFeature::Vertex(0)
        );
        assert_eq!(
            closest_point_triangle(&Vec3::new(0.5, -1.0, 0.0), &tri).1,
            TriangleFeature::Edge(0)
        );
        assert_eq!(
            closest_point_triangle(&Vec3::new(1.0, 1.0, 0.0), &tri).1,
            TriangleFeature::Edge(1)
        );
        assert_eq!(
            closest_point_triangle(&Vec3::new(-1.0, 0.5, 0.0), &tri).1,
            TriangleFeature::Edge(2)
        );
    }
}
