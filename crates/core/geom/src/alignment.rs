//! Closed-form alignment: Kabsch/Umeyama (Umeyama 1991, without scale).
//! The one copy of this maths in the workspace.

use crate::lie::{Se3, So3};
use crate::types::{Mat3, Vec3};

/// The rotation `X` maximising `tr(X H)` for a correlation matrix
/// `H = Σ w β αᵀ` (so `X` minimises `Σ w |α − X β|²`), with the reflection
/// fix on the axis of the smallest singular value; also the singular values
/// of `H`, largest first (their ratios tell how well `X` is determined).
pub fn kabsch_rotation(h: &Mat3) -> (So3, [f64; 3]) {
    // nalgebra's `svd` sorts singular values in descending order.
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return (So3::identity(), [0.0; 3]);
    };
    let v = v_t.transpose();
    let mut diag = Mat3::identity();
    if (v * u.transpose()).determinant() < 0.0 {
        diag[(2, 2)] = -1.0;
    }
    let s = [
        svd.singular_values[0],
        svd.singular_values[1],
        svd.singular_values[2],
    ];
    (
        So3::from_matrix_orthonormalized(&(v * diag * u.transpose())),
        s,
    )
}

/// The rigid transform `a_from_b` minimising `Σ |a_i − T b_i|²`, or `None`
/// for fewer than three pairs, mismatched lengths, or collinear points
/// (a rotation about their line would be free).
pub fn umeyama_se3(a: &[Vec3], b: &[Vec3]) -> Option<Se3> {
    if a.len() != b.len() || a.len() < 3 {
        return None;
    }
    let n = a.len() as f64;
    let mean_a = a.iter().sum::<Vec3>() / n;
    let mean_b = b.iter().sum::<Vec3>() / n;
    let mut h = Mat3::zeros();
    for (pa, pb) in a.iter().zip(b) {
        h += (pb - mean_b) * (pa - mean_a).transpose();
    }
    let (rotation, s) = kabsch_rotation(&(h / n));
    if !(s[0] > 0.0 && s[1] >= 1e-12 * s[0]) {
        return None;
    }
    Some(Se3::new(rotation, mean_a - rotation * mean_b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Vec6;
    use approx::assert_relative_eq;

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
        assert_relative_eq!(
            umeyama_se3(&a, &pts).unwrap().matrix(),
            a_from_b.matrix(),
            epsilon = 1e-10
        );
        assert_relative_eq!(
            umeyama_se3(&pts, &a).unwrap().matrix(),
            a_from_b.inverse().matrix(),
            epsilon = 1e-10
        );
    }

    #[test]
    fn planar_points_never_give_a_reflection() {
        // Coplanar points: the smallest singular value is zero, where a naive
        // SVD solution may return a reflection.
        let pts: Vec<Vec3> = (0..20)
            .map(|i| Vec3::new((i % 5) as f64, (i / 5) as f64, 0.0))
            .collect();
        let r = So3::exp(&Vec3::new(0.3, -1.1, 0.4));
        let a: Vec<Vec3> = pts.iter().map(|p| r * *p).collect();
        let est = umeyama_se3(&a, &pts).unwrap();
        assert!(est.rotation.matrix().determinant() > 0.0);
        assert_relative_eq!(est.rotation.matrix(), r.matrix(), epsilon = 1e-10);
    }

    #[test]
    fn degenerate_input_is_none() {
        let line: Vec<Vec3> = (0..10).map(|i| Vec3::new(i as f64, 0.0, 0.0)).collect();
        assert!(umeyama_se3(&line, &line).is_none());
        assert!(umeyama_se3(&line[..2], &line[..2]).is_none());
    }
}
