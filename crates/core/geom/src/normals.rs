//! PCA normals (Open3D's `estimate_normals` with a hybrid search), oriented
//! towards a viewpoint.

use crate::nn::NearestNeighbors;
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
pub fn smallest_eigenvector(cov: &Mat3) -> (Vec3, f64) {
    let eig = nalgebra::SymmetricEigen::new(*cov);
    let (mut imin, mut sum) = (0, 0.0);
    for i in 0..3 {
        sum += eig.eigenvalues[i].max(0.0);
        if eig.eigenvalues[i] < eig.eigenvalues[imin] {
            imin = i;
        }
    }
    let v = eig.eigenvectors.column(imin).into_owned();
    let curvature = if sum > 0.0 {
        eig.eigenvalues[imin].max(0.0) / sum
    } else {
        0.0
    };
    let len = v.norm();
    (if len > 0.0 { v / len } else { Vec3::z() }, curvature)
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
    cloud
        .points
        .par_iter()
        .map_init(Vec::new, |nbrs, p| {
            index.knn_within(p, config.max_neighbors, config.radius_m, nbrs);
            if nbrs.len() < 3 {
                return Vec3::z();
            }
            let n = nbrs.len() as f64;
            let mean = nbrs.iter().map(|nb| cloud.points[nb.index]).sum::<Vec3>() / n;
            let mut cov = Mat3::zeros();
            for nb in nbrs.iter() {
                let d = cloud.points[nb.index] - mean;
                cov += d * d.transpose();
            }
            smallest_eigenvector(&(cov / n)).0
        })
        .collect()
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
}
