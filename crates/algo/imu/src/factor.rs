//! The IMU factor residual (Forster et al. 2017, eq. 45) and its Jacobians.

use crate::{ImuBias, PreintegratedImu};
use f2e_geom::lie::{hat, so3_right_jacobian, so3_right_jacobian_inv};
use f2e_geom::{Mat3, Se3, So3, Vec3};
use nalgebra::{SMatrix, SVector};

/// The 9-vector IMU residual `r = [r_R, r_v, r_p]` in the IMU frame of `i`
/// (Forster's order and frame; GTSAM's `ImuFactor` uses `[rot, pos, vel]` in
/// frame `j`), with its Jacobians. Pose Jacobians are w.r.t. the workspace's
/// right perturbation `T ⊞ δ = T · Se3::exp(δ)`, `δ = [ρ; φ]`; velocities and
/// biases are additive, the bias ordered `[accel; gyro]`. Weight it with
/// [`PreintegratedImu::covariance`], which has the same order.
#[derive(Clone, Debug, PartialEq)]
pub struct ImuResidual {
    /// `[r_R, r_v, r_p]`: rad, m/s, m.
    pub residual: SVector<f64, 9>,
    /// ∂r/∂δ of `world_from_imu_i`.
    pub d_pose_i: SMatrix<f64, 9, 6>,
    /// ∂r/∂`velocity_i`.
    pub d_vel_i: SMatrix<f64, 9, 3>,
    /// ∂r/∂δ of `world_from_imu_j`.
    pub d_pose_j: SMatrix<f64, 9, 6>,
    /// ∂r/∂`velocity_j`.
    pub d_vel_j: SMatrix<f64, 9, 3>,
    /// ∂r/∂`bias_i` as `[accel, gyro]`.
    pub d_bias_i: SMatrix<f64, 9, 6>,
}

/// The name the sensor-fusion issue uses for [`ImuResidual`].
pub type ImuFactorResidual = ImuResidual;

/// Evaluates the IMU factor between states `i` and `j` (Forster eq. 45):
///
/// * `r_R = Log((ΔR·Exp(J^R δb_g))ᵀ R_iᵀ R_j)`
/// * `r_v = R_iᵀ (v_j − v_i − g Δt) − Δv(b)`
/// * `r_p = R_iᵀ (p_j − p_i − v_i Δt − ½ g Δt²) − Δp(b)`
///
/// with the bias-corrected first-order deltas of [`PreintegratedImu::corrected`].
/// Velocities are in the world frame, m/s.
pub fn imu_residual(
    pim: &PreintegratedImu,
    world_from_imu_i: &Se3,
    velocity_i: &Vec3,
    world_from_imu_j: &Se3,
    velocity_j: &Vec3,
    bias_i: &ImuBias,
) -> ImuResidual {
    let (d_rot, d_vel, d_pos) = pim.corrected(bias_i);
    let g = pim.params().gravity_in_world;
    let dt = pim.delta_t_s();
    let r_i = world_from_imu_i.rotation;
    let r_i_t = r_i.inverse().matrix();
    let imu_i_from_imu_j = r_i.inverse() * world_from_imu_j.rotation;

    // Residuals.
    let r_err = d_rot.inverse() * imu_i_from_imu_j;
    let r_rot = r_err.log();
    let vel_in_i = r_i_t * (velocity_j - velocity_i - g * dt);
    let pos_in_i = r_i_t
        * (world_from_imu_j.translation
            - world_from_imu_i.translation
            - velocity_i * dt
            - g * (0.5 * dt * dt));
    let r_vel = vel_in_i - d_vel;
    let r_pos = pos_in_i - d_pos;

    // Jacobians (Forster Appendix C), columns [ρ, φ] for poses.
    let jr_inv = so3_right_jacobian_inv(&r_rot);
    let mut out = ImuResidual {
        residual: SVector::<f64, 9>::zeros(),
        d_pose_i: SMatrix::zeros(),
        d_vel_i: SMatrix::zeros(),
        d_pose_j: SMatrix::zeros(),
        d_vel_j: SMatrix::zeros(),
        d_bias_i: SMatrix::zeros(),
    };
    out.residual.fixed_rows_mut::<3>(0).copy_from(&r_rot);
    out.residual.fixed_rows_mut::<3>(3).copy_from(&r_vel);
    out.residual.fixed_rows_mut::<3>(6).copy_from(&r_pos);

    let j_from_i = imu_i_from_imu_j.inverse().matrix();
    set(&mut out.d_pose_i, 0, 3, &(-jr_inv * j_from_i));
    set(&mut out.d_pose_i, 3, 3, &hat(&vel_in_i));
    set(&mut out.d_pose_i, 6, 0, &(-Mat3::identity()));
    set(&mut out.d_pose_i, 6, 3, &hat(&pos_in_i));

    set(&mut out.d_pose_j, 0, 3, &jr_inv);
    set(&mut out.d_pose_j, 6, 0, &imu_i_from_imu_j.matrix());

    set(&mut out.d_vel_i, 3, 0, &(-r_i_t));
    set(&mut out.d_vel_i, 6, 0, &(-r_i_t * dt));
    set(&mut out.d_vel_j, 3, 0, &r_i_t);

    let db_g = bias_i.gyro_radps - pim.bias_hat().gyro_radps;
    let j_rg = pim.d_rotation_d_gyro_bias();
    let d_rot_d_bg =
        -jr_inv * So3::exp(&r_rot).inverse().matrix() * so3_right_jacobian(&(j_rg * db_g)) * j_rg;
    set(&mut out.d_bias_i, 0, 3, &d_rot_d_bg);
    set(&mut out.d_bias_i, 3, 0, &(-pim.d_velocity_d_accel_bias()));
    set(&mut out.d_bias_i, 3, 3, &(-pim.d_velocity_d_gyro_bias()));
    set(&mut out.d_bias_i, 6, 0, &(-pim.d_position_d_accel_bias()));
    set(&mut out.d_bias_i, 6, 3, &(-pim.d_position_d_gyro_bias()));
    out
}

fn set<const C: usize>(m: &mut SMatrix<f64, 9, C>, row: usize, col: usize, block: &Mat3) {
    m.fixed_view_mut::<3, 3>(row, col).copy_from(block);
}
