//! Generalized ICP (Segal, Haehnel & Thrun 2009), plane-to-plane form:
//! residual `e = T p − q` with cost `eᵀ (C_q + R C_p Rᵀ)⁻¹ e`, each covariance
//! regularised to a flat disc.

use super::config::{GicpCovariance, IcpConfig, IcpResult};
use super::engine::{Objective, System, check_inputs, run};
use crate::error::RegisterError;
use f2e_geom::{KdTree, LazyKdTree, Mat3, NearestNeighbors, PointCloud, Se3, Vec3};
use nalgebra::Matrix3x6;
use rayon::prelude::*;
use std::sync::OnceLock;

/// Per-point covariances from the `k` nearest neighbours in `index` (which
/// indexes `cloud.points`), regularised to eigenvalues `(ε, 1, 1)`: the
/// surface is a thin disc whose thin axis is the local normal.
pub fn estimate_covariances(
    cloud: &PointCloud,
    index: &impl NearestNeighbors,
    k: usize,
    epsilon: f64,
) -> Vec<Mat3> {
    cloud
        .points
        .par_iter()
        .map_init(Vec::new, |nbrs, p| {
            index.knn(p, k, nbrs);
            if nbrs.len() < 3 {
                return Mat3::identity() * epsilon;
            }
            let n = nbrs.len() as f64;
            let mean = nbrs.iter().map(|nb| cloud.points[nb.index]).sum::<Vec3>() / n;
            let mut cov = Mat3::zeros();
            for nb in nbrs.iter() {
                let d = cloud.points[nb.index] - mean;
                cov += d * d.transpose();
            }
            let eig = nalgebra::SymmetricEigen::new(cov / n);
            let mut imin = 0;
            for i in 1..3 {
                if eig.eigenvalues[i] < eig.eigenvalues[imin] {
                    imin = i;
                }
            }
            let mut values = Vec3::repeat(1.0);
            values[imin] = epsilon;
            let v = eig.eigenvectors;
            // Metric scale: the disc is 1 mm² wide; only ratios matter in the cost.
            v * Mat3::from_diagonal(&values) * v.transpose() * 1e-6
        })
        .collect()
}

/// The covariances [`estimate_covariances`] gives, with the disc's thin axis
/// along each given unit normal instead of a fitted one:
/// `(I − (1 − ε) n nᵀ) · 1e-6`.
pub fn covariances_from_normals(normals: &[Vec3], epsilon: f64) -> Vec<Mat3> {
    normals
        .iter()
        .map(|n| (Mat3::identity() - n * n.transpose() * (1.0 - epsilon)) * 1e-6)
        .collect()
}

/// The covariances of `cloud` as `config.gicp_covariance` says: from its
/// normals ([`covariances_from_normals`]) when it has them and that is
/// chosen, otherwise fitted to neighbours in `index` ([`estimate_covariances`]).
pub fn covariances_for(
    cloud: &PointCloud,
    index: &impl NearestNeighbors,
    config: &IcpConfig,
) -> Vec<Mat3> {
    match (&cloud.normals, config.gicp_covariance) {
        (Some(normals), GicpCovariance::Normals) => {
            covariances_from_normals(normals, config.gicp_epsilon)
        }
        _ => estimate_covariances(cloud, index, config.gicp_num_neighbors, config.gicp_epsilon),
    }
}

struct Gicp<'a> {
    target_points: &'a [Vec3],
    source_covs: &'a [Mat3],
    target_covs: &'a [Mat3],
}

impl Objective for Gicp<'_> {
    fn linearize(
        &self,
        i: usize,
        pa: &Vec3,
        j: usize,
        rotation: &Mat3,
        config: &IcpConfig,
        s: &mut System,
    ) {
        let e = pa - self.target_points[j];
        let c = self.target_covs[j] + rotation * self.source_covs[i] * rotation.transpose();
        let Some(m) = c.try_inverse() else { return };
        // d(exp(δ) p')/dδ = [I, −p'^]
        let mut jac = Matrix3x6::zeros();
        jac.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Mat3::identity());
        jac.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-f2e_geom::lie::hat(pa)));
        let w = config.kernel.weight(e.norm());
        let jt_m = jac.transpose() * m;
        s.h += w * jt_m * jac;
        s.g += w * (jt_m * e);
    }
}

/// Generalized ICP of `source` onto `target` from `guess_target_from_source`;
/// covariances are estimated here as `config.gicp_covariance` says (see
/// [`gicp_with`] to reuse them).
pub fn gicp(
    source: &PointCloud,
    target: &PointCloud,
    guess_target_from_source: &Se3,
    config: &IcpConfig,
) -> Result<IcpResult, RegisterError> {
    check_inputs(source, target, guess_target_from_source, config)?;
    // The source's tree is built only if its covariances need neighbours.
    let source_tree = OnceLock::new();
    let source_index = LazyKdTree::new(&source.points, &source_tree);
    let target_tree = KdTree::new(&target.points);
    let source_covs = covariances_for(source, &source_index, config);
    let target_covs = covariances_for(target, &target_tree, config);
    gicp_with(
        source,
        &source_covs,
        target,
        &target_covs,
        &target_tree,
        guess_target_from_source,
        config,
    )
}

/// [`gicp`] with precomputed covariances and target index.
pub fn gicp_with(
    source: &PointCloud,
    source_covs: &[Mat3],
    target: &PointCloud,
    target_covs: &[Mat3],
    target_index: &impl NearestNeighbors,
    guess_target_from_source: &Se3,
    config: &IcpConfig,
) -> Result<IcpResult, RegisterError> {
    check_inputs(source, target, guess_target_from_source, config)?;
    for (covs, cloud, what) in [
        (source_covs, source, "source covariances"),
        (target_covs, target, "target covariances"),
    ] {
        if covs.len() != cloud.len() {
            return Err(RegisterError::SizeMismatch {
                what,
                got: covs.len().to_string(),
                expected: cloud.len().to_string(),
            });
        }
    }
    let objective = Gicp {
        target_points: &target.points,
        source_covs,
        target_covs,
    };
    Ok(run(
        source,
        target,
        target_index,
        guess_target_from_source,
        &objective,
        config,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use f2e_geom::Vec6;
    use f2e_geom::testing::assert_jacobian_numeric;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn covariances_from_normals_match_the_fitted_ones_on_a_sphere() {
        // On a sphere the fitted disc's thin axis is the radial normal.
        let radius = 0.02;
        let mut points = Vec::new();
        for i in 0..60 {
            for j in 0..60 {
                let (th, ph) = (0.3 + i as f64 * 0.004, 0.2 + j as f64 * 0.004);
                points.push(Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * radius);
            }
        }
        let normals: Vec<Vec3> = points.iter().map(|p| p / radius).collect();
        let cloud = PointCloud::from_points(points.clone());
        let tree = KdTree::new(&cloud.points);
        let fitted = estimate_covariances(&cloud, &tree, 20, 1e-3);
        let from_normals = covariances_from_normals(&normals, 1e-3);
        // Away from the patch's edge (lopsided neighbourhoods) the two agree
        // to a hundredth of a radian of the thin axis.
        let mut worst = 0.0_f64;
        for i in 5..55 {
            for j in 5..55 {
                let k = i * 60 + j;
                worst = worst.max((fitted[k] - from_normals[k]).abs().max() * 1e6);
            }
        }
        assert!(worst < 0.01, "{worst}");
        // Both are discs: eigenvalues (ε, 1, 1) mm².
        let e = nalgebra::SymmetricEigen::new(from_normals[0]).eigenvalues;
        let mut e: Vec<f64> = e.iter().map(|v| v * 1e6).collect();
        e.sort_by(f64::total_cmp);
        assert!(
            (e[0] - 1e-3).abs() < 1e-12 && (e[1] - 1.0).abs() < 1e-12 && (e[2] - 1.0).abs() < 1e-12
        );
    }

    #[test]
    fn gicp_jacobian_matches_numeric() {
        let t_hat = Se3::exp(&Vec6::new(0.02, -0.01, 0.03, 0.2, -0.1, 0.3));
        let p = Vec3::new(0.01, 0.02, 0.2);
        let q = Vec3::new(0.015, 0.01, 0.25);
        let f = |d: &DVector<f64>| {
            let t = Se3::exp(&Vec6::from_iterator(d.iter().copied())) * t_hat;
            let e = t.transform_point(&p) - q;
            DVector::from_column_slice(e.as_slice())
        };
        let pa = t_hat.transform_point(&p);
        let mut jac = DMatrix::zeros(3, 6);
        jac.view_mut((0, 0), (3, 3)).copy_from(&Mat3::identity());
        jac.view_mut((0, 3), (3, 3))
            .copy_from(&(-f2e_geom::lie::hat(&pa)));
        assert_jacobian_numeric(f, &DVector::zeros(6), &jac, 1e-7);
    }
}
