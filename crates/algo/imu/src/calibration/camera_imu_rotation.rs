//! The camera-to-IMU rotation from paired relative rotations.
//!
//! For rigidly attached sensors `R_imu = X R_cam Xᵀ` with `X = imu_from_camera`,
//! so the rotation vectors satisfy `log(R_imu) = X log(R_cam)` (the rotation-axis
//! method of Park & Martin 1994 / Shiu & Ahmed). `X` is the closed-form
//! orthogonal Procrustes (Kabsch) solution over all pairs, re-weighted with a
//! Cauchy kernel to resist a few outlier pairs (failed registrations).

use crate::ImuError;
use f2e_geom::{Mat3, So3, Vec3};

/// A used pair: `(R_cam, log R_cam)`, `(R_imu, log R_imu)`.
type AxisPair = ((So3, Vec3), (So3, Vec3));

/// Settings of [`camera_imu_rotation_with`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraImuRotationConfig {
    /// Pairs whose camera and IMU rotations are both smaller than this carry no
    /// axis information and are skipped, rad.
    pub min_rotation_rad: f64,
    /// Scale of the Cauchy re-weighting of per-pair residuals, rad.
    pub robust_scale_rad: f64,
    /// Pairs whose final residual exceeds this count as outliers (and are
    /// excluded from the final solve), rad.
    pub inlier_threshold_rad: f64,
    /// Re-weighting iterations.
    pub max_iterations: usize,
    /// Error out as degenerate when the second singular value of the axis
    /// correlation matrix is below this fraction of the first (all rotation
    /// axes parallel).
    pub min_singular_ratio: f64,
}

impl Default for CameraImuRotationConfig {
    fn default() -> Self {
        Self {
            min_rotation_rad: 1e-3,
            robust_scale_rad: 0.01,
            inlier_threshold_rad: 0.03,
            max_iterations: 20,
            min_singular_ratio: 1e-3,
        }
    }
}

/// What [`camera_imu_rotation`] found.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraImuRotationReport {
    /// Pairs given.
    pub num_pairs: usize,
    /// Pairs with enough rotation to be used.
    pub num_used: usize,
    /// Used pairs within `inlier_threshold_rad` of the solution.
    pub num_inliers: usize,
    /// RMS of `angle(R_imu⁻¹ X R_cam Xᵀ)` over the inliers, rad.
    pub rms_residual_rad: f64,
    /// The largest residual over the used pairs, rad.
    pub max_residual_rad: f64,
    /// Singular values of the (inlier) axis correlation matrix, descending.
    pub singular_values: [f64; 3],
    /// `singular_values[1] / singular_values[0]`: near 0 means the rotation
    /// about the dominant axis is poorly observed.
    pub axis_spread_ratio: f64,
}

/// [`camera_imu_rotation_with`] with the default config.
pub fn camera_imu_rotation(
    pairs: &[(So3, So3)],
) -> Result<(So3, CameraImuRotationReport), ImuError> {
    camera_imu_rotation_with(pairs, &CameraImuRotationConfig::default())
}

/// `imu_from_camera` from pairs `(camera_i_from_camera_j, imu_i_from_imu_j)`
/// (registration and integrated gyro over the same interval).
///
/// Errors: fewer than 2 usable pairs; all axes parallel (degenerate); non-finite
/// rotations.
pub fn camera_imu_rotation_with(
    pairs: &[(So3, So3)],
    config: &CameraImuRotationConfig,
) -> Result<(So3, CameraImuRotationReport), ImuError> {
    let axes = rotation_vectors(pairs, config.min_rotation_rad)?;
    if axes.len() < 2 {
        return Err(ImuError::TooFew {
            what: "camera-IMU rotation pairs with non-zero rotation",
            needed: 2,
            got: axes.len(),
        });
    }
    let mut weights = vec![1.0; axes.len()];
    let (mut imu_from_camera, _) = weighted_procrustes(&axes, &weights);
    for _ in 0..config.max_iterations {
        for (w, (cam, imu)) in weights.iter_mut().zip(&axes) {
            let r = residual_rad(&imu_from_camera, cam, imu) / config.robust_scale_rad;
            *w = 1.0 / (1.0 + r * r);
        }
        imu_from_camera = weighted_procrustes(&axes, &weights).0;
    }
    // Final solve on the inliers only.
    for (w, (cam, imu)) in weights.iter_mut().zip(&axes) {
        let inlier = residual_rad(&imu_from_camera, cam, imu) <= config.inlier_threshold_rad;
        *w = if inlier { 1.0 } else { 0.0 };
    }
    let num_inliers = weights.iter().filter(|w| **w > 0.0).count();
    if num_inliers < 2 {
        weights.iter_mut().for_each(|w| *w = 1.0);
    }
    let (solution, singular_values) = weighted_procrustes(&axes, &weights);
    imu_from_camera = solution;
    let ratio = singular_values[1] / singular_values[0].max(f64::MIN_POSITIVE);
    if ratio < config.min_singular_ratio {
        return Err(ImuError::Degenerate(format!(
            "camera-IMU rotation: all rotation axes are parallel (singular value ratio {ratio:.2e})"
        )));
    }
    let residuals: Vec<f64> = axes
        .iter()
        .map(|(cam, imu)| residual_rad(&imu_from_camera, cam, imu))
        .collect();
    let inlier_sq: Vec<f64> = residuals
        .iter()
        .filter(|r| **r <= config.inlier_threshold_rad)
        .map(|r| r * r)
        .collect();
    let report = CameraImuRotationReport {
        num_pairs: pairs.len(),
        num_used: axes.len(),
        num_inliers: inlier_sq.len(),
        rms_residual_rad: (inlier_sq.iter().sum::<f64>() / inlier_sq.len().max(1) as f64).sqrt(),
        max_residual_rad: residuals.iter().copied().fold(0.0, f64::max),
        singular_values,
        axis_spread_ratio: ratio,
    };
    Ok((imu_from_camera, report))
}

/// The pairs as (camera, imu) rotations plus their rotation vectors, skipping
/// near-identity pairs.
fn rotation_vectors(
    pairs: &[(So3, So3)],
    min_rotation_rad: f64,
) -> Result<Vec<AxisPair>, ImuError> {
    let mut out = Vec::with_capacity(pairs.len());
    for (cam, imu) in pairs {
        let (a, b) = (cam.log(), imu.log());
        if !a.iter().chain(b.iter()).all(|x| x.is_finite()) {
            return Err(ImuError::NonFinite("camera-IMU rotation pair"));
        }
        if a.norm().max(b.norm()) >= min_rotation_rad {
            out.push(((*cam, a), (*imu, b)));
        }
    }
    Ok(out)
}

/// `angle(R_imu⁻¹ · X R_cam Xᵀ)`.
fn residual_rad(imu_from_camera: &So3, cam: &(So3, Vec3), imu: &(So3, Vec3)) -> f64 {
    (imu.0.inverse() * *imu_from_camera * cam.0 * imu_from_camera.inverse()).angle()
}

/// Kabsch: `argmin_X Σ w |α − X β|²` with `β = log R_cam`, `α = log R_imu`;
/// returns `X` and the singular values of `Σ w β αᵀ`.
fn weighted_procrustes(axes: &[AxisPair], weights: &[f64]) -> (So3, [f64; 3]) {
    let mut h = Mat3::zeros();
    for (w, ((_, beta), (_, alpha))) in weights.iter().zip(axes) {
        h += beta * alpha.transpose() * *w;
    }
    let (x, s) = f2e_geom::alignment::kabsch_rotation(&h);
    (x, s)
}
