//! Point-to-plane ICP (Chen & Medioni 1992; Open3D's
//! `TransformationEstimationPointToPlane`): residual `r = n_q · (T p − q)`.

use super::config::{IcpConfig, IcpResult};
use super::engine::{Objective, System, check_inputs, run};
use crate::error::RegisterError;
use crate::information::point_to_plane_jacobian;
use f2e_geom::{LazyKdTree, Mat3, NearestNeighbors, PointCloud, Se3, Vec3};
use std::sync::OnceLock;

struct PointToPlane<'a> {
    target_points: &'a [Vec3],
    target_normals: &'a [Vec3],
}

impl Objective for PointToPlane<'_> {
    #[inline(always)]
    fn linearize(
        &self,
        _i: usize,
        pa: &Vec3,
        j: usize,
        _r: &Mat3,
        config: &IcpConfig,
        s: &mut System,
    ) {
        let n = &self.target_normals[j];
        let r = n.dot(&(pa - self.target_points[j]));
        s.add_row(&point_to_plane_jacobian(pa, n), r, config.kernel.weight(r));
    }
}

/// Point-to-plane ICP of `source` onto `target` (which needs normals) from
/// `guess_target_from_source`.
pub fn icp_point_to_plane(
    source: &PointCloud,
    target: &PointCloud,
    guess_target_from_source: &Se3,
    config: &IcpConfig,
) -> Result<IcpResult, RegisterError> {
    // The loop searches a grid it builds itself; the tree is its fallback
    // (the inputs are checked once, by the call below).
    let tree = OnceLock::new();
    let index = LazyKdTree::new(&target.points, &tree);
    icp_point_to_plane_with_index(source, target, &index, guess_target_from_source, config)
}

/// [`icp_point_to_plane`] with a prebuilt index over `target.points`.
pub fn icp_point_to_plane_with_index(
    source: &PointCloud,
    target: &PointCloud,
    target_index: &impl NearestNeighbors,
    guess_target_from_source: &Se3,
    config: &IcpConfig,
) -> Result<IcpResult, RegisterError> {
    check_inputs(source, target, guess_target_from_source, config)?;
    let objective = PointToPlane {
        target_points: &target.points,
        target_normals: target.normals.as_deref().unwrap_or(&[]),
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

/// The point-to-plane objective on `target`, for the engine's tests.
#[cfg(test)]
pub(super) fn objective_for_tests(target: &PointCloud) -> impl Objective + '_ {
    PointToPlane {
        target_points: &target.points,
        target_normals: target.normals.as_deref().unwrap_or(&[]),
    }
}
