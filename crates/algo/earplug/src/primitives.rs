//! Signed-distance primitives and CSG operators (inside negative).
//!
//! Union is `min`, intersection `max`, subtraction `max(a, -b)`: the results
//! are exact distances outside a union and inside an intersection, and bounds
//! elsewhere, which is all marching cubes needs near the zero level.

use f2e_geom::Vec3;

/// Distance from `p` to the segment `a`–`b`, m.
pub fn segment_distance(p: &Vec3, a: &Vec3, b: &Vec3) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).norm()
}

/// A capsule (all points within `radius_m` of the segment `a`–`b`).
pub fn capsule(p: &Vec3, a: &Vec3, b: &Vec3, radius_m: f64) -> f64 {
    segment_distance(p, a, b) - radius_m
}

/// The half-space below the plane through `point` with unit normal `normal`.
pub fn half_space(p: &Vec3, point: &Vec3, normal: &Vec3) -> f64 {
    (p - point).dot(normal)
}

/// An axis-aligned box `[lo, hi]`.
pub fn aabb(p: &Vec3, lo: &Vec3, hi: &Vec3) -> f64 {
    let c = (lo + hi) * 0.5;
    let h = (hi - lo) * 0.5;
    let q = (p - c).abs() - h;
    q.sup(&Vec3::zeros()).norm() + q.max().min(0.0)
}

/// A finite cylinder of `radius_m` around the segment `a`–`b` with flat caps.
pub fn capped_cylinder(p: &Vec3, a: &Vec3, b: &Vec3, radius_m: f64) -> f64 {
    let axis = b - a;
    let len = axis.norm();
    if len <= 0.0 {
        return (p - a).norm() - radius_m;
    }
    let u = axis / len;
    let t = (p - a).dot(&u);
    let radial = ((p - a) - u * t).norm() - radius_m;
    let along = (t - len * 0.5).abs() - len * 0.5;
    let q = [radial, along];
    (q[0].max(0.0).powi(2) + q[1].max(0.0).powi(2)).sqrt() + q[0].max(q[1]).min(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_forms() {
        let a = Vec3::zeros();
        let b = Vec3::new(0.0, 0.0, 2.0);
        assert!((capsule(&Vec3::new(3.0, 0.0, 1.0), &a, &b, 1.0) - 2.0).abs() < 1e-12);
        assert!((capsule(&Vec3::new(0.0, 0.0, 4.0), &a, &b, 1.0) - 1.0).abs() < 1e-12);
        assert!((capped_cylinder(&Vec3::new(0.0, 0.0, 1.0), &a, &b, 1.0) + 1.0).abs() < 1e-12);
        assert!((capped_cylinder(&Vec3::new(0.5, 0.0, 1.0), &a, &b, 1.0) + 0.5).abs() < 1e-12);
        assert!((capped_cylinder(&Vec3::new(0.0, 0.0, 3.0), &a, &b, 1.0) - 1.0).abs() < 1e-12);
        assert!((capped_cylinder(&Vec3::new(4.0, 0.0, 6.0), &a, &b, 1.0) - 5.0).abs() < 1e-12);
        let (lo, hi) = (Vec3::zeros(), Vec3::repeat(1.0));
        assert!((aabb(&Vec3::new(0.5, 0.5, 0.9), &lo, &hi) + 0.1).abs() < 1e-12);
        assert!((aabb(&Vec3::new(2.0, 2.0, 0.5), &lo, &hi) - 2f64.sqrt()).abs() < 1e-12);
        assert!((half_space(&Vec3::new(0.0, 0.0, 3.0), &a, &Vec3::z()) - 3.0).abs() < 1e-12);
    }
}
