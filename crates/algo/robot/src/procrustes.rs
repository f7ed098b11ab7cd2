//! Orthogonal Procrustes (Kabsch) for rotation-axis alignment.

use f2e_geom::{Mat3, So3};

/// The rotation `X = V diag(1, 1, ±1) Uᵀ` maximising `tr(X H)` for
/// `H = U S Vᵀ` (i.e. minimising `Σ |α − X β|²` for `H = Σ β αᵀ`), and the
/// singular values of `H` in descending order.
pub(crate) fn kabsch(h: &Mat3) -> (So3, [f64; 3]) {
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return (So3::identity(), [0.0; 3]);
    };
    let v = v_t.transpose();
    let det = (v * u.transpose()).determinant();
    let mut s = [
        svd.singular_values[0],
        svd.singular_values[1],
        svd.singular_values[2],
    ];
    // The reflection fix goes on the axis of the smallest singular value.
    let smallest = (0..3).min_by(|&i, &j| s[i].total_cmp(&s[j])).unwrap_or(2);
    let mut diag = Mat3::identity();
    if det < 0.0 {
        diag[(smallest, smallest)] = -1.0;
    }
    s.sort_by(|a, b| b.total_cmp(a));
    (
        So3::from_matrix_orthonormalized(&(v * diag * u.transpose())),
        s,
    )
}
