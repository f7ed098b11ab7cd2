//! Where the ear is, from the camera poses alone: the cameras of a scan all
//! aim at the ear, so the point their optical axes converge on (least
//! squares) is its centre and the mean direction to the cameras points out
//! of the head. Works without ground truth and before any meshing.

use crate::error::SurfaceError;
use f2e_geom::{Mat3, Se3, Vec3};

/// A ball around the ear and the direction out of the head.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EarRegion {
    /// Centre of the ear, world frame, m.
    pub center_in_world: Vec3,
    /// Unit direction from the ear towards the cameras (out of the head).
    pub outward_in_world: Vec3,
    /// Radius of the ball that holds the ear, m.
    pub radius_m: f64,
}

/// The smallest eigenvalue of the normal matrix, per camera, below which the
/// optical axes are too close to parallel to intersect.
const MIN_AXIS_SPREAD: f64 = 1e-4;

/// The least-squares convergence point of the cameras' optical axes (+z) and
/// the mean unit direction from it to the cameras.
///
/// Errors when there are fewer than two cameras, a pose is not finite, or the
/// axes are (nearly) parallel so they have no convergence point.
pub fn estimate_ear_region(
    world_from_camera: &[Se3],
    radius_m: f64,
) -> Result<EarRegion, SurfaceError> {
    if world_from_camera.len() < 2 {
        return Err(SurfaceError::NotEnoughInput(format!(
            "the ear region needs at least 2 camera poses, got {}",
            world_from_camera.len()
        )));
    }
    if !(radius_m.is_finite() && radius_m > 0.0) {
        return Err(SurfaceError::InvalidConfig(format!(
            "radius_m must be positive, got {radius_m}"
        )));
    }
    if !world_from_camera.iter().all(Se3::is_finite) {
        return Err(SurfaceError::NonFinite("camera poses"));
    }
    // Minimise Σ |(I - d dᵀ)(p - c)|²: Σ (I - d dᵀ) p = Σ (I - d dᵀ) c.
    let mut a = Mat3::zeros();
    let mut b = Vec3::zeros();
    for pose in world_from_camera {
        let d = pose.rotation.matrix().column(2).into_owned();
        let proj = Mat3::identity() - d * d.transpose();
        a += proj;
        b += proj * pose.translation;
    }
    let smallest = a.symmetric_eigenvalues().min();
    if smallest < MIN_AXIS_SPREAD * world_from_camera.len() as f64 {
        return Err(SurfaceError::NotEnoughInput(
            "the cameras' optical axes are nearly parallel, so they do not converge on an ear"
                .into(),
        ));
    }
    let center = a
        .cholesky()
        .map(|c| c.solve(&b))
        .ok_or_else(|| SurfaceError::NotEnoughInput("singular camera-axis system".into()))?;
    let outward: Vec3 = world_from_camera
        .iter()
        .filter_map(|p| (p.translation - center).try_normalize(0.0))
        .sum();
    let outward = outward.try_normalize(1e-12).ok_or_else(|| {
        SurfaceError::NotEnoughInput(
            "the cameras surround the ear evenly; no outward direction".into(),
        )
    })?;
    Ok(EarRegion {
        center_in_world: center,
        outward_in_world: outward,
        radius_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scenes::cap_cameras;

    #[test]
    fn recovers_the_aim_point_and_outward_axis() {
        let target = Vec3::new(0.1, -0.2, 0.05);
        let axis = Vec3::new(1.0, 0.2, -0.1).normalize();
        let poses = cap_cameras(target, axis, 0.25, 0.5, 30);
        let region = estimate_ear_region(&poses, 0.025).unwrap();
        assert!((region.center_in_world - target).norm() < 1e-9);
        assert!(region.outward_in_world.dot(&axis) > 0.95);
        assert_eq!(region.radius_m, 0.025);
    }

    #[test]
    fn parallel_axes_and_too_few_cameras_are_errors() {
        let poses: Vec<Se3> = (0..5)
            .map(|i| Se3::from_translation(Vec3::new(i as f64 * 0.01, 0.0, 0.0)))
            .collect();
        assert!(estimate_ear_region(&poses, 0.025).is_err());
        assert!(estimate_ear_region(&poses[..1], 0.025).is_err());
        let target = Vec3::zeros();
        let good = cap_cameras(target, Vec3::z(), 0.25, 0.5, 5);
        assert!(estimate_ear_region(&good, -1.0).is_err());
    }
}
