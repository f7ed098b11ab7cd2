//! Closed-form rigid alignment of paired points (Kabsch 1976 / Umeyama 1991
//! without scale): the `target_from_source` minimising `Σ ‖q − (R p + t)‖²`.

use f2e_geom::{Mat3, Se3, So3, Vec3};

/// Least-squares `target_from_source` from pairs `(p_in_source, q_in_target)`;
/// `None` if there are fewer than three pairs or they are collinear.
pub fn kabsch(pairs: impl Iterator<Item = (Vec3, Vec3)> + Clone) -> Option<Se3> {
    let (mut n, mut mp, mut mq) = (0usize, Vec3::zeros(), Vec3::zeros());
    for (p, q) in pairs.clone() {
        n += 1;
        mp += p;
        mq += q;
    }
    if n < 3 {
        return None;
    }
    mp /= n as f64;
    mq /= n as f64;
    let mut cov = Mat3::zeros();
    for (p, q) in pairs {
        cov += (q - mq) * (p - mp).transpose();
    }
    let svd = cov.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let s = &svd.singular_values;
    // Collinear (or coincident) points leave a rotation about their line free.
    if !(s[1] > 1e-12 * s[0].max(1e-300)) {
        return None;
    }
    let mut d = Mat3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = So3::from_matrix_orthonormalized(&(u * d * v_t));
    let t = mq - r * mp;
    Some(Se3::new(r, t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use f2e_geom::Vec6;

    #[test]
    fn recovers_a_known_transform() {
        let truth = Se3::exp(&Vec6::new(0.1, -0.2, 0.3, 2.0, -1.0, 0.5));
        let p = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(0.3, 0.1, 1.0),
        ];
        let pairs = p.iter().map(|x| (*x, truth.transform_point(x)));
        let est = kabsch(pairs).unwrap();
        assert!((est.matrix() - truth.matrix()).abs().max() < 1e-12);
        let line = [Vec3::zeros(), Vec3::x(), Vec3::x() * 2.0];
        assert!(kabsch(line.iter().map(|x| (*x, *x))).is_none());
        assert!(kabsch(p[..2].iter().map(|x| (*x, *x))).is_none());
    }
}
