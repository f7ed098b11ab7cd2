//! PCA normals (Open3D's `estimate_normals` with a hybrid search), oriented
//! towards a viewpoint.

use crate::nn::{DenseGrid, KdTree, NearestNeighbors};
use crate::point_cloud::PointCloud;
use crate::types::{Mat3, Vec3};
use rayon::prelude::*;

/// Neighbourhood of the normal fit.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NormalConfig {
    /// Search radius, metres (Open3D `KDTreeSearchParamHybrid.radius`). Default 3 mm.
    pub radius_m: f64,
    /// At most this many neighbours (Open3D `max_nn`). Default 30.
    pub max_neighbors: usize,
}

impl Default for NormalConfig {
    fn default() -> Self {
        Self {
            radius_m: 0.003,
            max_neighbors: 30,
        }
    }
}

/// The unit eigenvector of the smallest eigenvalue of a symmetric 3x3 matrix,
/// and the surface variation λ0 / (λ0 + λ1 + λ2).
///
/// Closed form, as Open3D's `FastEigen3x3`: the eigenvalues by the
/// trigonometric solution of the characteristic cubic (on the matrix scaled
/// to unit largest entry), the eigenvector as the largest cross product of
/// two rows of `A - λ0 I`. Five times cheaper than an iterative solver; the
/// normal fit calls it once per point of every frame. Tested against
/// nalgebra's `SymmetricEigen`.
pub fn smallest_eigenvector(cov: &Mat3) -> (Vec3, f64) {
    let scale = cov.amax();
    if !(scale.is_finite() && scale > 0.0) {
        return (Vec3::z(), 0.0);
    }
    let a = cov / scale;
    let q = a.trace() / 3.0;
    let off = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let diag = (a[(0, 0)] - q).powi(2) + (a[(1, 1)] - q).powi(2) + (a[(2, 2)] - q).powi(2);
    let p = ((diag + 2.0 * off) / 6.0).sqrt();
    if p < 1e-12 {
        // A multiple of the identity: every direction is an eigenvector.
        return (Vec3::z(), if q > 0.0 { 1.0 / 3.0 } else { 0.0 });
    }
    let b = (a - Mat3::identity() * q) / p;
    let r = (0.5 * b.determinant()).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    let middle = 3.0 * q - largest - smallest;
    let sum = largest.max(0.0) + middle.max(0.0) + smallest.max(0.0);
    let curvature = if sum > 0.0 {
        smallest.max(0.0) / sum
    } else {
        0.0
    };
    let normal = null_direction(&(a - Mat3::identity() * smallest)).or_else(|| {
        // λ0 = λ1: the null space is a plane, orthogonal to λ2's eigenvector.
        null_direction(&(a - Mat3::identity() * largest)).map(|v| any_orthogonal(&v))
    });
    (normal.unwrap_or_else(Vec3::z), curvature)
}

/// The unit vector `m` maps to (nearly) zero, when `m` has rank 2: the
/// largest cross product of two of its rows.
fn null_direction(m: &Mat3) -> Option<Vec3> {
    let (r0, r1, r2) = (
        m.row(0).transpose(),
        m.row(1).transpose(),
        m.row(2).transpose(),
    );
    let candidates = [r0.cross(&r1), r0.cross(&r2), r1.cross(&r2)];
    let best = candidates
        .iter()
        .max_by(|a, b| a.norm_squared().total_cmp(&b.norm_squared()))?;
    let n2 = best.norm_squared();
    // Rank below 2 (a repeated eigenvalue): no unique null direction.
    let rows2 = r0
        .norm_squared()
        .max(r1.norm_squared())
        .max(r2.norm_squared());
    (n2 > 1e-20 * rows2 * rows2 && n2 > 0.0).then(|| best / n2.sqrt())
}

/// A unit vector orthogonal to the unit vector `v`.
fn any_orthogonal(v: &Vec3) -> Vec3 {
    let axis = if v.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    v.cross(&axis).normalize()
}

/// Estimates a normal for every point of `cloud` from its neighbours in
/// `index` (which must index `cloud.points`). Points with fewer than three
/// neighbours get the normal `+z`. Orientation is arbitrary; see
/// [`orient_normals_towards`].
pub fn estimate_normals(
    cloud: &PointCloud,
    index: &impl NearestNeighbors,
    config: &NormalConfig,
) -> Vec<Vec3> {
    estimate_normals_and_variation(cloud, index, config)
        .into_iter()
        .map(|(n, _)| n)
        .collect()
}

/// [`estimate_normals`], and each neighbourhood's surface variation
/// `λ0 / (λ0 + λ1 + λ2)` (PCL's "curvature": 0 on a plane, 1/3 for
/// isotropic scatter; NaN where there are fewer than three neighbours and
/// the normal is the `+z` fallback).
pub fn estimate_normals_and_variation(
    cloud: &PointCloud,
    index: &impl NearestNeighbors,
    config: &NormalConfig,
) -> Vec<(Vec3, f64)> {
    cloud
        .points
        .par_iter()
        .map_init(Vec::new, |nbrs, p| {
            // The sums need the set, not the order.
            index.knn_within_unsorted(p, config.max_neighbors, config.radius_m, nbrs);
            if nbrs.len() < 3 {
                return (Vec3::z(), f64::NAN);
            }
            let n = nbrs.len() as f64;
            let mean = nbrs.iter().map(|nb| cloud.points[nb.index]).sum::<Vec3>() / n;
            let mut cov = Mat3::zeros();
            for nb in nbrs.iter() {
                let d = cloud.points[nb.index] - mean;
                cov += d * d.transpose();
            }
            smallest_eigenvector(&(cov / n))
        })
        .collect()
}

/// [`estimate_normals`] on the index it runs fastest on: a [`DenseGrid`]
/// with cells of the search radius when the cloud suits one (dense and
/// spread out, as a depth frame's cloud is), else a [`KdTree`]. Both find
/// the same neighbourhoods, so the normals agree to rounding (the sums run
/// in each index's own order).
pub fn estimate_normals_indexed(cloud: &PointCloud, config: &NormalConfig) -> Vec<Vec3> {
    estimate_normals_and_variation_indexed(cloud, config)
        .into_iter()
        .map(|(n, _)| n)
        .collect()
}

/// [`estimate_normals_and_variation`] on the index
/// [`estimate_normals_indexed`] picks.
pub fn estimate_normals_and_variation_indexed(
    cloud: &PointCloud,
    config: &NormalConfig,
) -> Vec<(Vec3, f64)> {
    match DenseGrid::new(&cloud.points, config.radius_m) {
        Some(grid) => estimate_normals_and_variation(cloud, &grid, config),
        None => estimate_normals_and_variation(cloud, &KdTree::new(&cloud.points), config),
    }
}

/// Flips each normal so that it points towards `viewpoint` (e.g. the camera
/// centre, which for a camera-frame cloud is the origin).
pub fn orient_normals_towards(points: &[Vec3], normals: &mut [Vec3], viewpoint: &Vec3) {
    for (p, n) in points.iter().zip(normals.iter_mut()) {
        if n.dot(&(viewpoint - p)) < 0.0 {
            *n = -*n;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::KdTree;
    use approx::assert_relative_eq;

    /// nalgebra's iterative solver as the reference.
    fn reference(cov: &Mat3) -> (Vec3, f64, f64) {
        let eig = nalgebra::SymmetricEigen::new(*cov);
        let i = eig.eigenvalues.imin();
        let mut sorted: Vec<f64> = eig.eigenvalues.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        let gap = (sorted[1] - sorted[0]) / sorted[2].abs().max(1e-300);
        let sum: f64 = eig.eigenvalues.iter().map(|l| l.max(0.0)).sum();
        (
            eig.eigenvectors.column(i).into_owned(),
            eig.eigenvalues[i].max(0.0) / sum,
            gap,
        )
    }

    #[test]
    fn closed_form_eigenvector_matches_nalgebra() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut worst = 0.0_f64;
        for case in 0..20_000 {
            // Random rotation, eigenvalues from isotropic to a flat patch
            // (ratios down to 1e-8, as for a noise-free plane).
            let axis = Vec3::new(rng.random(), rng.random(), rng.random()) - Vec3::repeat(0.5);
            let r = nalgebra::Rotation3::new(axis * 6.0);
            let flat = 10f64.powf(-8.0 * rng.random::<f64>());
            let l = Vec3::new(1.0, rng.random_range(0.05..1.0), flat * rng.random::<f64>());
            let scale = 10f64.powf(rng.random_range(-12.0..2.0));
            let cov = r.matrix() * Mat3::from_diagonal(&(l * scale)) * r.matrix().transpose();
            let (n, curv) = smallest_eigenvector(&cov);
            let (n_ref, curv_ref, gap) = reference(&cov);
            assert!((n.norm() - 1.0).abs() < 1e-12, "case {case}: not unit");
            assert!(
                (curv - curv_ref).abs() < 1e-9,
                "case {case}: curvature {curv} vs {curv_ref}"
            );
            if gap > 1e-3 {
                let angle = n.dot(&n_ref).abs().min(1.0).acos();
                worst = worst.max(angle);
                assert!(angle < 1e-6, "case {case}: {angle} rad off (gap {gap})");
            }
        }
        assert!(worst < 1e-6, "{worst}");
        // Degenerate inputs: no NaN, a unit vector.
        for cov in [
            Mat3::zeros(),
            Mat3::identity(),
            Mat3::from_diagonal(&Vec3::new(1.0, 1.0, 0.0)),
        ] {
            let (n, c) = smallest_eigenvector(&cov);
            assert!((n.norm() - 1.0).abs() < 1e-12 && c.is_finite(), "{cov}");
        }
        let (n, _) = smallest_eigenvector(&Mat3::from_diagonal(&Vec3::new(1.0, 1.0, 0.0)));
        assert!(n.z.abs() > 1.0 - 1e-12, "{n}");
        let (n, _) = smallest_eigenvector(&Mat3::from_diagonal(&Vec3::new(2.0, 1e-3, 1e-3)));
        assert!(n.x.abs() < 1e-12, "{n}");
    }

    #[test]
    fn plane_normals_point_to_viewpoint() {
        let pts: Vec<Vec3> = (0..400)
            .map(|i| {
                Vec3::new(
                    (i % 20) as f64 * 1e-3,
                    (i / 20) as f64 * 1e-3,
                    0.3 + 1e-4 * ((i % 20) as f64 * 1e-3),
                )
            })
            .collect();
        let cloud = PointCloud::from_points(pts);
        let tree = KdTree::new(&cloud.points);
        let mut n = estimate_normals(&cloud, &tree, &NormalConfig::default());
        orient_normals_towards(&cloud.points, &mut n, &Vec3::zeros());
        let expected = Vec3::new(-1e-4, 0.0, 1.0).normalize() * -1.0;
        for v in &n {
            assert_relative_eq!(*v, expected, epsilon = 1e-6);
        }
    }

    #[test]
    fn sphere_normals_are_radial() {
        let mut pts = Vec::new();
        for i in 0..60 {
            for j in 0..120 {
                let th = std::f64::consts::PI * (i as f64 + 0.5) / 60.0;
                let ph = 2.0 * std::f64::consts::PI * j as f64 / 120.0;
                pts.push(Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * 0.05);
            }
        }
        let cloud = PointCloud::from_points(pts);
        let tree = KdTree::new(&cloud.points);
        let mut n = estimate_normals(
            &cloud,
            &tree,
            &NormalConfig {
                radius_m: 0.01,
                max_neighbors: 20,
            },
        );
        orient_normals_towards(&cloud.points, &mut n, &Vec3::new(0.0, 0.0, 0.0));
        for (p, v) in cloud.points.iter().zip(&n) {
            assert!(v.dot(&(-p.normalize())) > 0.995);
        }
    }

    /// The grid path gives the k-d tree path's normals to rounding (same
    /// neighbourhoods, summed in another order) on a noisy sheet where the
    /// 30-point cap cuts most neighbourhoods.
    #[test]
    fn indexed_normals_equal_the_kd_tree_ones() {
        let mut next = crate::testing::lcg(3);
        let pts: Vec<Vec3> = (0..6000)
            .map(|_| {
                let (u, v) = (next() * 0.06, next() * 0.05);
                Vec3::new(u, v, 0.25 + 0.004 * (90.0 * u).sin() + 2e-4 * next())
            })
            .collect();
        let cloud = PointCloud::from_points(pts);
        let config = NormalConfig::default();
        assert!(DenseGrid::new(&cloud.points, config.radius_m).is_some());
        let by_tree = estimate_normals(&cloud, &KdTree::new(&cloud.points), &config);
        let by_grid = estimate_normals_indexed(&cloud, &config);
        for (g, t) in by_grid.iter().zip(&by_tree) {
            // The same orientation too: both come from the same eigen-solve.
            assert!((g - t).norm() < 1e-9, "{g} vs {t}");
        }
    }
}
