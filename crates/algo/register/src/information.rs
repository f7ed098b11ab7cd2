//! The 6x6 information matrix of a registration edge, and the degeneracy test
//! built on it.
//!
//! **Convention (fixed; the pose graph relies on it).** `information` is
//! `Σ JᵢᵀJᵢ` over the inlier correspondences `(pᵢ, qᵢ, nᵢ)` of the
//! point-to-plane residual `rᵢ = nᵢ · (T pᵢ − qᵢ)`, differentiated with
//! respect to a LEFT perturbation `T = exp(δ) · T̂` of `target_from_source`,
//! `δ = [ρ; φ]` (translation first), in metres and radians, without any noise
//! scaling. With `p'ᵢ = T̂ pᵢ` that is `Jᵢ = [nᵢᵀ, (p'ᵢ × nᵢ)ᵀ]`. It is
//! Open3D's `get_information_matrix_from_point_clouds` idea, but for the
//! point-to-plane residual and in our `[ρ; φ]` ordering. Multiply by
//! `1 / σ²` (σ the point-to-plane noise in metres) to get an inverse
//! covariance.

use f2e_geom::{Mat6, NearestNeighbors, PointCloud, Se3, Vec3, Vec6};
use rayon::prelude::*;

/// Points per parallel chunk (fixed, so sums are reproducible).
pub(crate) const CHUNK: usize = 1024;

/// The Jacobian row `[nᵀ, (p' × n)ᵀ]` of the point-to-plane residual at the
/// aligned source point `p'` with target normal `n` (left perturbation).
pub fn point_to_plane_jacobian(p_aligned: &Vec3, n: &Vec3) -> Vec6 {
    let c = p_aligned.cross(n);
    Vec6::new(n.x, n.y, n.z, c.x, c.y, c.z)
}

/// `Σ JᵀJ` over pairs `(p', n)` (see the module docs).
pub fn information_from_pairs(pairs: &[(Vec3, Vec3)]) -> Mat6 {
    pairs
        .par_chunks(CHUNK)
        .map(|chunk| {
            chunk.iter().fold(Mat6::zeros(), |acc, (p, n)| {
                let j = point_to_plane_jacobian(p, n);
                acc + j * j.transpose()
            })
        })
        .collect::<Vec<_>>()
        .into_iter()
        .fold(Mat6::zeros(), |a, b| a + b)
}

/// The aligned source points with a target point within
/// `max_correspondence_distance_m`, paired with that target point's normal,
/// and the sum of their squared distances, m². `target` must carry normals
/// and `target_index` must index its points.
pub(crate) fn inlier_pairs(
    source: &PointCloud,
    target: &PointCloud,
    target_index: &impl NearestNeighbors,
    target_from_source: &Se3,
    max_correspondence_distance_m: f64,
) -> (Vec<(Vec3, Vec3)>, f64) {
    let Some(normals) = target.normals.as_deref() else {
        return (Vec::new(), 0.0);
    };
    let max_sq = max_correspondence_distance_m.powi(2);
    let (rotation, t) = (
        target_from_source.rotation.matrix(),
        target_from_source.translation,
    );
    let chunks: Vec<(Vec<(Vec3, Vec3)>, f64)> = source
        .points
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut out = Vec::with_capacity(chunk.len());
            let mut sum_sq = 0.0;
            for p in chunk {
                let pa = rotation * p + t;
                if let Some(nb) = target_index.nearest_within(&pa, max_correspondence_distance_m)
                    && nb.distance_sq <= max_sq
                    && let Some(n) = normals.get(nb.index)
                {
                    out.push((pa, *n));
                    sum_sq += nb.distance_sq;
                }
            }
            (out, sum_sq)
        })
        .collect();
    let mut pairs = Vec::with_capacity(chunks.iter().map(|c| c.0.len()).sum());
    let mut sum_sq = 0.0;
    for (c, s) in chunks {
        pairs.extend(c);
        sum_sq += s;
    }
    (pairs, sum_sq)
}

/// The information matrix of `source` aligned onto `target` by
/// `target_from_source` (module convention), and the inlier count.
pub fn information_matrix(
    source: &PointCloud,
    target: &PointCloud,
    target_index: &impl NearestNeighbors,
    target_from_source: &Se3,
    max_correspondence_distance_m: f64,
) -> (Mat6, usize) {
    let (pairs, _) = inlier_pairs(
        source,
        target,
        target_index,
        target_from_source,
        max_correspondence_distance_m,
    );
    (information_from_pairs(&pairs), pairs.len())
}

/// Smallest over largest eigenvalue of the point-to-plane information of
/// `pairs`, re-expressed about their centroid with rotations scaled by their
/// RMS radius, so that the ratio is unit-free: about 0 when a direction
/// (in-plane slide, spin about the normal of a plane) is unconstrained.
pub fn constraint_ratio(pairs: &[(Vec3, Vec3)]) -> f64 {
    if pairs.len() < 6 {
        return 0.0;
    }
    let centroid = pairs.iter().map(|(p, _)| p).sum::<Vec3>() / pairs.len() as f64;
    let radius = (pairs
        .iter()
        .map(|(p, _)| (p - centroid).norm_squared())
        .sum::<f64>()
        / pairs.len() as f64)
        .sqrt()
        .max(1e-12);
    let centred: Vec<(Vec3, Vec3)> = pairs
        .iter()
        .map(|(p, n)| ((p - centroid) / radius, *n))
        .collect();
    let h = information_from_pairs(&centred);
    let eig = h.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if hi > 0.0 && lo.is_finite() {
        (lo / hi).max(0.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use f2e_geom::testing::assert_jacobian_numeric;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn jacobian_matches_numeric_left_perturbation() {
        let t_hat = Se3::exp(&Vec6::new(0.02, -0.01, 0.03, 0.2, -0.1, 0.3));
        let p = Vec3::new(0.01, 0.02, 0.2);
        let q = Vec3::new(0.015, 0.01, 0.25);
        let n = Vec3::new(0.3, -0.2, 0.9).normalize();
        let f = |d: &DVector<f64>| {
            let delta = Vec6::from_iterator(d.iter().copied());
            let t = Se3::exp(&delta) * t_hat;
            DVector::from_element(1, n.dot(&(t.transform_point(&p) - q)))
        };
        let j = point_to_plane_jacobian(&t_hat.transform_point(&p), &n);
        let analytic = DMatrix::from_row_slice(1, 6, j.as_slice());
        assert_jacobian_numeric(f, &DVector::zeros(6), &analytic, 1e-7);
    }

    #[test]
    fn a_plane_is_degenerate_and_a_box_corner_is_not() {
        let mut plane = Vec::new();
        let mut corner = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let (a, b) = (i as f64 * 1e-3, j as f64 * 1e-3);
                plane.push((Vec3::new(a, b, 0.2), Vec3::z()));
                corner.push((Vec3::new(a, b, 0.0), Vec3::z()));
                corner.push((Vec3::new(a, 0.0, b), Vec3::y()));
                corner.push((Vec3::new(0.0, a, b), Vec3::x()));
            }
        }
        assert!(constraint_ratio(&plane) < 1e-12);
        assert!(constraint_ratio(&corner) > 1e-2);
    }
}
