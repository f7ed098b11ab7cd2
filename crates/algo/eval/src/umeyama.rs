//! Umeyama's closed-form rigid alignment without scale (Umeyama 1991, eqs. 34–42).

use f2e_geom::{Mat3, Se3, So3, Vec3};

/// The rigid transform `a_from_b` minimising `Σ |a_i − T b_i|²`, or `None` for
/// fewer than three points or a degenerate (collinear) configuration where
/// the rotation is not determined.
pub fn umeyama_se3(a: &[Vec3], b: &[Vec3]) -> Option<Se3> {
    if a.len() != b.len() || a.len() < 3 {
        return None;
    }
    let n = a.len() as f64;
    let mean_a = a.iter().sum::<Vec3>() / n;
    let mean_b = b.iter().sum::<Vec3>() / n;
    let mut cov = Mat3::zeros();
    for (pa, pb) in a.iter().zip(b) {
        cov += (pa - mean_a) * (pb - mean_b).transpose();
    }
    cov /= n;
    let svd = cov.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut s = Mat3::identity();
    if (u.determinant() * v_t.determinant()) < 0.0 {
        s[(2, 2)] = -1.0;
    }
    // Rank check: the second singular value must be non-negligible.
    let sv = svd.singular_values;
    let largest = sv.max();
    let mut sorted = [sv[0], sv[1], sv[2]];
    sorted.sort_by(|x, y| y.total_cmp(x));
    if largest <= 0.0 || sorted[1] < 1e-12 * largest {
        return None;
    }
    let r = u * s * v_t;
    let rotation = So3::from_matrix_orthonormalized(&r);
    let translation = mean_a - rotation * mean_b;
    Some(Se3::new(rotation, translation))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use f2e_geom::Vec6;

    #[test]
    fn recovers_a_known_transform_both_ways() {
        let pts: Vec<Vec3> = (0..50)
            .map(|i| {
                let t = i as f64 * 0.13;
                Vec3::new(t.sin(), (2.0 * t).cos(), 0.3 * t)
            })
            .collect();
        let a_from_b = Se3::exp(&Vec6::new(0.1, -0.2, 0.3, 0.5, -0.4, 1.2));
        let a: Vec<Vec3> = pts.iter().map(|p| a_from_b * *p).collect();
        let est = umeyama_se3(&a, &pts).unwrap();
        assert_relative_eq!(est.matrix(), a_from_b.matrix(), epsilon = 1e-10);
        let back = umeyama_se3(&pts, &a).unwrap();
        assert_relative_eq!(back.matrix(), a_from_b.inverse().matrix(), epsilon = 1e-10);
    }

    #[test]
    fn degenerate_input_is_none() {
        let line: Vec<Vec3> = (0..10).map(|i| Vec3::new(i as f64, 0.0, 0.0)).collect();
        assert!(umeyama_se3(&line, &line).is_none());
        assert!(umeyama_se3(&line[..2], &line[..2]).is_none());
    }
}
