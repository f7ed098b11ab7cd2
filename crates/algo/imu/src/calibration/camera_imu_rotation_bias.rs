//! The camera-to-IMU rotation jointly with the gyroscope bias.
//!
//! A gyro bias `b` adds about `b·Δt` to every integrated rotation vector, which
//! biases [`camera_imu_rotation`](super::camera_imu_rotation) (0.01 rad/s over
//! 0.1 s frame intervals is 1e-3 rad per pair). Here each pair carries its
//! [`PreintegratedImu`], so the IMU rotation can be corrected for a bias change
//! with `∂ΔR/∂b_g` (Forster eq. 44), and we alternate: `X` in closed form for
//! the current bias, then a Gauss-Newton step of the bias on the inlier pairs
//! of `r_k = Log(ΔR_k(b)ᵀ X R_cam,k Xᵀ)`.

use super::camera_imu_rotation::{
    CameraImuRotationConfig, CameraImuRotationReport, camera_imu_rotation_with,
};
use crate::{ImuError, PreintegratedImu};
use f2e_geom::lie::{so3_right_jacobian, so3_right_jacobian_inv};
use f2e_geom::{Mat3, So3, Vec3};

/// Outer iterations (closed-form rotation, bias step) at most.
const MAX_OUTER_ITERATIONS: usize = 10;
/// Stop when the bias step is below this, rad/s.
const BIAS_STEP_TOLERANCE_RADPS: f64 = 1e-9;

/// `(imu_from_camera, gyro_bias_radps, report)` from pairs
/// `(camera_i_from_camera_j, preintegration from i to j)`. The bias is the
/// absolute gyro bias (each pim's `bias_hat` plus the estimated change); its
/// accuracy needs pairs with varied rotation and is about the rotation noise
/// over the mean interval.
///
/// Accuracy is limited by the registration noise relative to each pair's
/// rotation: pair frames far enough apart (≈ 0.1 s, i.e. frame `k` with `k + 3`
/// at 30 Hz). Measured in `tests/self_calibration.rs` with 0.03° registration
/// noise per axis over 18 s of wobble: 0.03–0.15° and < 7e-4 rad/s of bias
/// error (ignoring the bias: 0.10–0.23°); with consecutive 30 Hz frames ≈ 0.23°.
///
/// Errors as [`camera_imu_rotation_with`].
pub fn camera_imu_rotation_and_gyro_bias(
    pairs: &[(So3, &PreintegratedImu)],
    config: &CameraImuRotationConfig,
) -> Result<(So3, Vec3, CameraImuRotationReport), ImuError> {
    let mut bias = pairs
        .first()
        .map_or_else(Vec3::zeros, |(_, pim)| pim.bias_hat().gyro_radps);
    let mut result = solve_rotation(pairs, &bias, config)?;
    for _ in 0..MAX_OUTER_ITERATIONS {
        let step = bias_step(pairs, &bias, &result.0, config.inlier_threshold_rad);
        bias += step;
        result = solve_rotation(pairs, &bias, config)?;
        if step.norm() < BIAS_STEP_TOLERANCE_RADPS {
            break;
        }
    }
    Ok((result.0, bias, result.1))
}

/// ΔR_k corrected to the gyro bias `bias`.
fn corrected_rotation(pim: &PreintegratedImu, bias: &Vec3) -> So3 {
    let db = bias - pim.bias_hat().gyro_radps;
    pim.delta_rotation() * So3::exp(&(pim.d_rotation_d_gyro_bias() * db))
}

fn solve_rotation(
    pairs: &[(So3, &PreintegratedImu)],
    bias: &Vec3,
    config: &CameraImuRotationConfig,
) -> Result<(So3, CameraImuRotationReport), ImuError> {
    let corrected: Vec<(So3, So3)> = pairs
        .iter()
        .map(|(cam, pim)| (*cam, corrected_rotation(pim, bias)))
        .collect();
    camera_imu_rotation_with(&corrected, config)
}

/// One Gauss-Newton step of the gyro bias over the inlier pairs.
fn bias_step(
    pairs: &[(So3, &PreintegratedImu)],
    bias: &Vec3,
    imu_from_camera: &So3,
    inlier_threshold_rad: f64,
) -> Vec3 {
    let mut normal = Mat3::zeros();
    let mut rhs = Vec3::zeros();
    for (cam, pim) in pairs {
        let imu_rot = corrected_rotation(pim, bias);
        let predicted = *imu_from_camera * *cam * imu_from_camera.inverse();
        let r = (imu_rot.inverse() * predicted).log();
        if r.norm() > inlier_threshold_rad {
            continue;
        }
        let j_rg = pim.d_rotation_d_gyro_bias();
        let db = bias - pim.bias_hat().gyro_radps;
        // ∂r/∂b_g as for the IMU factor's rotation residual.
        let jac = -so3_right_jacobian_inv(&r)
            * So3::exp(&r).inverse().matrix()
            * so3_right_jacobian(&(j_rg * db))
            * j_rg;
        normal += jac.transpose() * jac;
        rhs += jac.transpose() * r;
    }
    normal
        .try_inverse()
        .map_or_else(Vec3::zeros, |inv| -(inv * rhs))
}
