//! Generalized ICP (Segal, Haehnel & Thrun 2009), plane-to-plane form:
//! residual `e = T p − q` with cost `eᵀ (C_q + R C_p Rᵀ)⁻¹ e`, each covariance
//! regularised to a flat disc.

use super::config::{GicpCovariance, IcpConfig, IcpResult};
use super::engine::{Objective, System, check_inputs, run};
use crate::error::RegisterError;
use f2e_geom::{KdTree, LazyKdTree, Mat3, NearestNeighbors, PointCloud, Se3, Vec3};
use rayon::prelude::*;
use std::sync::OnceLock;

/// The covariances of a cloud's points for generalized ICP, m².
#[derive(Clone, Debug, PartialEq)]
pub enum Covariances {
    /// Any symmetric positive-definite covariance per point.
    Full(Vec<Mat3>),
    /// Flat discs `(I − (1 − ε) n nᵀ) · 1e-6` (eigenvalues `(ε, 1, 1)` mm²)
    /// given by their unit thin axes `n`: what both estimators here give.
    /// Two discs' combined covariance is inverted in closed form, a third
    /// of the work of a general 3x3 inverse of `C_q + R C_p Rᵀ`.
    Discs {
        /// Unit thin axis per point.
        normals: Vec<Vec3>,
        /// Thin-axis variance relative to the disc's (ε).
        epsilon: f64,
    },
}

/// The metric scale of a disc covariance: 1 mm²; only ratios matter in the cost.
const DISC_SCALE_M2: f64 = 1e-6;

impl Covariances {
    /// Number of points covered.
    pub fn len(&self) -> usize {
        match self {
            Self::Full(c) => c.len(),
            Self::Discs { normals, .. } => normals.len(),
        }
    }

    /// Whether no point is covered.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The covariance of point `i` as a matrix, m².
    pub fn matrix(&self, i: usize) -> Mat3 {
        match self {
            Self::Full(c) => c[i],
            Self::Discs { normals, epsilon } => disc(&normals[i], *epsilon),
        }
    }

    /// Every point's covariance as a matrix, m².
    pub fn to_matrices(&self) -> Vec<Mat3> {
        (0..self.len()).map(|i| self.matrix(i)).collect()
    }
}

fn disc(n: &Vec3, epsilon: f64) -> Mat3 {
    (Mat3::identity() - n * n.transpose() * (1.0 - epsilon)) * DISC_SCALE_M2
}

/// Per-point covariances from the `k` nearest neighbours in `index` (which
/// indexes `cloud.points`), regularised to eigenvalues `(ε, 1, 1)`: the
/// surface is a thin disc whose thin axis is the local normal.
pub fn estimate_covariances(
    cloud: &PointCloud,
    index: &impl NearestNeighbors,
    k: usize,
    epsilon: f64,
) -> Vec<Mat3> {
    match estimate_discs(cloud, index, k, epsilon) {
        Covariances::Discs { normals, epsilon } => covariances_from_normals(&normals, epsilon),
        full => full.to_matrices(),
    }
}

/// [`estimate_covariances`] as discs. A point with fewer than 3 neighbours
/// has no plane; it gets `ε I` (the whole set is then [`Covariances::Full`]).
fn estimate_discs(
    cloud: &PointCloud,
    index: &impl NearestNeighbors,
    k: usize,
    epsilon: f64,
) -> Covariances {
    let axes: Vec<Option<Vec3>> = cloud
        .points
        .par_iter()
        .map_init(Vec::new, |nbrs, p| {
            index.knn(p, k, nbrs);
            if nbrs.len() < 3 {
                return None;
            }
            let n = nbrs.len() as f64;
            let mean = nbrs.iter().map(|nb| cloud.points[nb.index]).sum::<Vec3>() / n;
            let mut cov = Mat3::zeros();
            for nb in nbrs.iter() {
                let d = cloud.points[nb.index] - mean;
                cov += d * d.transpose();
            }
            // The closed-form eigenvector of the normal fit (an iterative
            // eigensolver made the whole estimate 4x slower).
            Some(f2e_geom::normals::smallest_eigenvector(&(cov / n)).0)
        })
        .collect();
    if axes.iter().all(Option::is_some) {
        Covariances::Discs {
            normals: axes.into_iter().flatten().collect(),
            epsilon,
        }
    } else {
        Covariances::Full(
            axes.iter()
                .map(|a| a.map_or(Mat3::identity() * epsilon, |n| disc(&n, epsilon)))
                .collect(),
        )
    }
}

/// The covariances [`estimate_covariances`] gives, with the disc's thin axis
/// along each given unit normal instead of a fitted one:
/// `(I − (1 − ε) n nᵀ) · 1e-6`.
pub fn covariances_from_normals(normals: &[Vec3], epsilon: f64) -> Vec<Mat3> {
    normals.iter().map(|n| disc(n, epsilon)).collect()
}

/// The covariances of `cloud` as `config.gicp_covariance` says: from its
/// normals ([`covariances_from_normals`]) when it has them and that is
/// chosen, otherwise fitted to neighbours in `index` ([`estimate_covariances`]).
pub fn covariances_for(
    cloud: &PointCloud,
    index: &impl NearestNeighbors,
    config: &IcpConfig,
) -> Covariances {
    match (&cloud.normals, config.gicp_covariance) {
        (Some(normals), GicpCovariance::Normals) => Covariances::Discs {
            normals: normals.clone(),
            epsilon: config.gicp_epsilon,
        },
        _ => estimate_discs(cloud, index, config.gicp_num_neighbors, config.gicp_epsilon),
    }
}

/// The inverse of the combined covariance of two discs with unit thin axes
/// `a` and `b` and thin-axis ratio `epsilon`, times `weight`:
/// `C = s (2I − k (a aᵀ + b bᵀ))`, `k = 1 − ε`, `s` = [`DISC_SCALE_M2`].
/// By Woodbury with `U = [a b]`:
/// `C⁻¹ = (½ I − ¼ U G⁻¹ Uᵀ) / s`, `G = −I/k + ½ UᵀU`, written out entry by
/// entry (symmetric: six of them) with the weight folded into the three
/// coefficients; the pose graph's registration edges make this the inner
/// loop of a trajectory. `None` when `C` is singular (ε = 0 and parallel
/// axes).
fn disc_pair_information(a: &Vec3, b: &Vec3, epsilon: f64, weight: f64) -> Option<Mat3> {
    let k = 1.0 - epsilon;
    if k <= 0.0 {
        // Round discs: C = 2 s I... or worse; a general inverse handles it.
        return (disc(a, epsilon) + disc(b, epsilon))
            .try_inverse()
            .map(|m| m * weight);
    }
    let c = a.dot(b);
    let (d, e) = (0.5 - 1.0 / k, 0.5 * c);
    let det = d * d - e * e;
    if !(det > 1e-12) {
        return None;
    }
    // U G⁻¹ Uᵀ = (d (a aᵀ + b bᵀ) − e (a bᵀ + b aᵀ)) / det, so entry (r, c)
    // of the result is `half δ_rc − along (a_r a_c + b_r b_c) + across
    // (a_r b_c + b_r a_c)`.
    let scale = weight / DISC_SCALE_M2;
    let f = 0.25 / det * scale;
    let (half, along, across) = (0.5 * scale, d * f, e * f);
    let entry = |r: usize, c: usize| {
        across * (a[r] * b[c] + b[r] * a[c]) - along * (a[r] * a[c] + b[r] * b[c])
    };
    let (m00, m11, m22) = (half + entry(0, 0), half + entry(1, 1), half + entry(2, 2));
    let (m10, m20, m21) = (entry(1, 0), entry(2, 0), entry(2, 1));
    Some(Mat3::new(m00, m10, m20, m10, m11, m21, m20, m21, m22))
}

struct Gicp<'a> {
    target_points: &'a [Vec3],
    source_covs: &'a Covariances,
    target_covs: &'a Covariances,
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
        let w = config.kernel.weight(e.norm());
        let m = match (self.source_covs, self.target_covs) {
            (
                Covariances::Discs {
                    normals: ns,
                    epsilon,
                },
                Covariances::Discs {
                    normals: nt,
                    epsilon: et,
                },
            ) if epsilon == et => disc_pair_information(&nt[j], &(rotation * ns[i]), *epsilon, w),
            (source, target) => (target.matrix(j)
                + rotation * source.matrix(i) * rotation.transpose())
            .try_inverse()
            .map(|m| m * w),
        };
        let Some(m) = m else { return };
        // d(exp(δ) p')/dδ = [I, −p'^].
        s.add_point_block(&m, pa, &e);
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
    source_covs: &Covariances,
    target: &PointCloud,
    target_covs: &Covariances,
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
    fn the_closed_form_disc_pair_information_is_the_inverse() {
        let mut rand = f2e_geom::testing::lcg(7);
        let mut unit = || {
            Vec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5)
                .try_normalize(1e-9)
                .unwrap_or(Vec3::z())
        };
        for epsilon in [1e-3, 0.05, 0.5] {
            for _ in 0..200 {
                let (a, b) = (unit(), unit());
                let m = disc_pair_information(&a, &b, epsilon, 1.0).unwrap();
                let c = disc(&a, epsilon) + disc(&b, epsilon);
                let err = (c * m - Mat3::identity()).abs().max();
                assert!(err < 1e-9, "eps {epsilon}: |CM - I| = {err}");
            }
            // Parallel and anti-parallel axes: the thinnest combined disc.
            let a = unit();
            for b in [a, -a] {
                let m = disc_pair_information(&a, &b, epsilon, 1.0).unwrap();
                let c = disc(&a, epsilon) + disc(&b, epsilon);
                assert!((c * m - Mat3::identity()).abs().max() < 1e-9);
            }
        }
        // Flat discs with one axis: C is singular, and said to be.
        let a = unit();
        assert!(disc_pair_information(&a, &a, 0.0, 1.0).is_none());
        // The weight scales the whole matrix.
        let (a, b) = (unit(), unit());
        let m1 = disc_pair_information(&a, &b, 1e-3, 1.0).unwrap();
        let m3 = disc_pair_information(&a, &b, 1e-3, 0.3).unwrap();
        assert!((m1 * 0.3 - m3).abs().max() < 1e-9 * m1.abs().max());
    }

    #[test]
    fn discs_and_their_matrices_give_the_same_registration() {
        // The closed form and the general inverse are the same cost (on a
        // bumpy 40 mm patch, which pins every degree of freedom).
        let mut points = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let (x, y) = (i as f64 * 1e-3, j as f64 * 1e-3);
                points.push(Vec3::new(
                    x,
                    y,
                    0.2 + 0.003 * (x / 0.004).sin() * (y / 0.005).cos(),
                ));
            }
        }
        let cloud = PointCloud::from_points(points);
        let tree = KdTree::new(&cloud.points);
        let Covariances::Discs { normals, epsilon } = estimate_discs(&cloud, &tree, 12, 1e-3)
        else {
            panic!("a smooth surface has a disc everywhere");
        };
        let discs = Covariances::Discs {
            normals: normals.clone(),
            epsilon,
        };
        let full = Covariances::Full(covariances_from_normals(&normals, epsilon));
        let mut cloud = cloud;
        cloud.normals = Some(normals.clone());
        let source_from_target =
            Se3::exp(&Vec6::new(0.0005, -0.0003, 0.0004, 0.004, -0.003, 0.002));
        let source = PointCloud::from_points(
            cloud
                .points
                .iter()
                .map(|p| source_from_target.transform_point(p))
                .collect(),
        );
        let source_discs = Covariances::Discs {
            normals: normals
                .iter()
                .map(|n| source_from_target.rotation.matrix() * n)
                .collect(),
            epsilon,
        };
        let source_full = Covariances::Full(source_discs.to_matrices());
        let config = IcpConfig {
            max_correspondence_distance_m: 0.005,
            max_iterations: 100,
            ..IcpConfig::default()
        };
        let a = gicp_with(
            &source,
            &source_discs,
            &cloud,
            &discs,
            &tree,
            &Se3::identity(),
            &config,
        )
        .unwrap();
        let b = gicp_with(
            &source,
            &source_full,
            &cloud,
            &full,
            &tree,
            &Se3::identity(),
            &config,
        )
        .unwrap();
        let diff = (a.target_from_source.inverse() * b.target_from_source)
            .log()
            .norm();
        assert!(diff < 1e-9, "{diff}");
        assert_eq!(a.iterations, b.iterations);
        let err = (a.target_from_source * source_from_target).log().norm();
        assert!(err < 1e-6, "recovered to {err}: {a:?}");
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
