//! On-manifold preintegration of IMU samples (Forster et al., TRO 2017, §V-VI).
//!
//! The state is `(ΔR, Δv, Δp)` from keyframe `i` to the latest sample, in the
//! IMU frame of `i`, computed with the bias estimate `bias_hat` fixed at
//! construction. For another bias the values are corrected to first order with
//! the bias Jacobians (Forster eq. 44), without re-integrating.

use crate::{ImuBias, ImuError, PreintegrationParams};
use f2e_geom::lie::{hat, so3_right_jacobian};
use f2e_geom::{Mat3, Se3, So3, Vec3};
use nalgebra::SMatrix;

/// A 9x9 covariance over `[δφ, δv, δp]` (Forster's order).
pub type Covariance9 = SMatrix<f64, 9, 9>;

/// Preintegrated IMU measurements between two keyframes.
#[derive(Clone, Debug, PartialEq)]
pub struct PreintegratedImu {
    params: PreintegrationParams,
    bias_hat: ImuBias,
    delta_t_s: f64,
    delta_rotation: So3,
    delta_velocity: Vec3,
    delta_position: Vec3,
    covariance: Covariance9,
    d_rotation_d_gyro_bias: Mat3,
    d_velocity_d_accel_bias: Mat3,
    d_velocity_d_gyro_bias: Mat3,
    d_position_d_accel_bias: Mat3,
    d_position_d_gyro_bias: Mat3,
    num_samples: usize,
    num_rejected_samples: usize,
}

impl PreintegratedImu {
    /// Empty preintegration (identity deltas, zero covariance) with the bias
    /// estimate `bias_hat` that every sample is corrected by.
    pub fn new(params: PreintegrationParams, bias_hat: ImuBias) -> Self {
        Self {
            params,
            bias_hat,
            delta_t_s: 0.0,
            delta_rotation: So3::identity(),
            delta_velocity: Vec3::zeros(),
            delta_position: Vec3::zeros(),
            covariance: Covariance9::zeros(),
            d_rotation_d_gyro_bias: Mat3::zeros(),
            d_velocity_d_accel_bias: Mat3::zeros(),
            d_velocity_d_gyro_bias: Mat3::zeros(),
            d_position_d_accel_bias: Mat3::zeros(),
            d_position_d_gyro_bias: Mat3::zeros(),
            num_samples: 0,
            num_rejected_samples: 0,
        }
    }

    /// Adds one sample held for `dt_s` seconds: specific force `accel_mps2`
    /// and angular rate `gyro_radps`, both in the IMU frame. A sample with a
    /// non-finite value or `dt_s <= 0` is skipped and counted in
    /// [`PreintegratedImu::num_rejected_samples`]; use
    /// [`PreintegratedImu::try_integrate`] to get an error instead.
    pub fn integrate(&mut self, accel_mps2: &Vec3, gyro_radps: &Vec3, dt_s: f64) {
        if self.try_integrate(accel_mps2, gyro_radps, dt_s).is_err() {
            self.num_rejected_samples += 1;
        }
    }

    /// Like [`PreintegratedImu::integrate`] but returns an error for a
    /// non-finite sample or a non-positive `dt_s` (the state is unchanged then).
    pub fn try_integrate(
        &mut self,
        accel_mps2: &Vec3,
        gyro_radps: &Vec3,
        dt_s: f64,
    ) -> Result<(), ImuError> {
        if !accel_mps2
            .iter()
            .chain(gyro_radps.iter())
            .all(|x| x.is_finite())
        {
            return Err(ImuError::NonFinite("IMU sample"));
        }
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(ImuError::InvalidParameter(format!(
                "dt_s must be positive, got {dt_s}"
            )));
        }
        let accel = accel_mps2 - self.bias_hat.accel_mps2;
        let omega_dt = (gyro_radps - self.bias_hat.gyro_radps) * dt_s;
        let step = So3::exp(&omega_dt);
        let step_jr = so3_right_jacobian(&omega_dt);
        let rot = self.delta_rotation.matrix();
        let accel_hat = hat(&accel);
        self.propagate_covariance(&rot, &accel_hat, &step.matrix(), &step_jr, dt_s);
        self.update_bias_jacobians(&rot, &accel_hat, &step.matrix(), &step_jr, dt_s);
        // Forster eq. 35, position first since it uses the old Δv and ΔR.
        self.delta_position += self.delta_velocity * dt_s + rot * accel * (0.5 * dt_s * dt_s);
        self.delta_velocity += rot * accel * dt_s;
        self.delta_rotation = (self.delta_rotation * step).normalized();
        self.delta_t_s += dt_s;
        self.num_samples += 1;
        Ok(())
    }

    /// Σ ← A Σ Aᵀ + B Σ_η Bᵀ (Forster eq. 63), Σ_η = diag(σ_g², σ_a²)/Δt.
    fn propagate_covariance(
        &mut self,
        rot: &Mat3,
        accel_hat: &Mat3,
        step: &Mat3,
        step_jr: &Mat3,
        dt_s: f64,
    ) {
        let eye = Mat3::identity();
        let mut a = Covariance9::zeros();
        a.fixed_view_mut::<3, 3>(0, 0).copy_from(&step.transpose());
        a.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(-rot * accel_hat * dt_s));
        a.fixed_view_mut::<3, 3>(3, 3).copy_from(&eye);
        a.fixed_view_mut::<3, 3>(6, 0)
            .copy_from(&(-rot * accel_hat * (0.5 * dt_s * dt_s)));
        a.fixed_view_mut::<3, 3>(6, 3).copy_from(&(eye * dt_s));
        a.fixed_view_mut::<3, 3>(6, 6).copy_from(&eye);
        let mut b = SMatrix::<f64, 9, 6>::zeros();
        b.fixed_view_mut::<3, 3>(0, 0).copy_from(&(step_jr * dt_s));
        b.fixed_view_mut::<3, 3>(3, 3).copy_from(&(rot * dt_s));
        b.fixed_view_mut::<3, 3>(6, 3)
            .copy_from(&(rot * (0.5 * dt_s * dt_s)));
        let gyro_var = self.params.gyro_noise_density.powi(2) / dt_s;
        let accel_var = self.params.accel_noise_density.powi(2) / dt_s;
        let noise = SMatrix::<f64, 6, 6>::from_diagonal(&nalgebra::Vector6::new(
            gyro_var, gyro_var, gyro_var, accel_var, accel_var, accel_var,
        ));
        let mut cov = a * self.covariance * a.transpose() + b * noise * b.transpose();
        let integration_var = self.params.integration_sigma.powi(2) * dt_s;
        for k in 6..9 {
            cov[(k, k)] += integration_var;
        }
        // Keep it exactly symmetric.
        self.covariance = (cov + cov.transpose()) * 0.5;
    }

    /// The bias Jacobian recursions (Forster Appendix B), from the old values.
    fn update_bias_jacobians(
        &mut self,
        rot: &Mat3,
        accel_hat: &Mat3,
        step: &Mat3,
        step_jr: &Mat3,
        dt_s: f64,
    ) {
        let dt2_half = 0.5 * dt_s * dt_s;
        let rot_accel_hat_jr = rot * accel_hat * self.d_rotation_d_gyro_bias;
        self.d_position_d_accel_bias += self.d_velocity_d_accel_bias * dt_s - rot * dt2_half;
        self.d_position_d_gyro_bias +=
            self.d_velocity_d_gyro_bias * dt_s - rot_accel_hat_jr * dt2_half;
        self.d_velocity_d_accel_bias -= rot * dt_s;
        self.d_velocity_d_gyro_bias -= rot_accel_hat_jr * dt_s;
        self.d_rotation_d_gyro_bias =
            step.transpose() * self.d_rotation_d_gyro_bias - step_jr * dt_s;
    }

    /// ΔR_ij, computed with `bias_hat`.
    pub fn delta_rotation(&self) -> So3 {
        self.delta_rotation
    }

    /// Δv_ij in the IMU frame of `i`, m/s, computed with `bias_hat`.
    pub fn delta_velocity(&self) -> Vec3 {
        self.delta_velocity
    }

    /// Δp_ij in the IMU frame of `i`, m, computed with `bias_hat`.
    pub fn delta_position(&self) -> Vec3 {
        self.delta_position
    }

    /// Integrated time Δt_ij, s.
    pub fn delta_t_s(&self) -> f64 {
        self.delta_t_s
    }

    /// Covariance of `[δφ, δv, δp]` (Forster's order; GTSAM's
    /// `preintMeasCov` is ordered `[rot, pos, vel]`).
    pub fn covariance(&self) -> Covariance9 {
        self.covariance
    }

    /// The bias estimate the samples were integrated with.
    pub fn bias_hat(&self) -> &ImuBias {
        &self.bias_hat
    }

    /// The parameters.
    pub fn params(&self) -> &PreintegrationParams {
        &self.params
    }

    /// Number of samples integrated.
    pub fn num_samples(&self) -> usize {
        self.num_samples
    }

    /// Number of samples [`PreintegratedImu::integrate`] skipped as invalid.
    pub fn num_rejected_samples(&self) -> usize {
        self.num_rejected_samples
    }

    /// ∂ΔR/∂b_g (right perturbation of ΔR), rad per rad/s.
    pub fn d_rotation_d_gyro_bias(&self) -> Mat3 {
        self.d_rotation_d_gyro_bias
    }

    /// ∂Δv/∂b_a, s.
    pub fn d_velocity_d_accel_bias(&self) -> Mat3 {
        self.d_velocity_d_accel_bias
    }

    /// ∂Δv/∂b_g.
    pub fn d_velocity_d_gyro_bias(&self) -> Mat3 {
        self.d_velocity_d_gyro_bias
    }

    /// ∂Δp/∂b_a, s².
    pub fn d_position_d_accel_bias(&self) -> Mat3 {
        self.d_position_d_accel_bias
    }

    /// ∂Δp/∂b_g.
    pub fn d_position_d_gyro_bias(&self) -> Mat3 {
        self.d_position_d_gyro_bias
    }

    /// `(ΔR, Δv, Δp)` corrected to first order for `bias` (Forster eq. 44):
    /// `ΔR·Exp(J^R δb_g)`, `Δv + J^{va} δb_a + J^{vg} δb_g`, and the same for Δp,
    /// with `δb = bias − bias_hat`.
    pub fn corrected(&self, bias: &ImuBias) -> (So3, Vec3, Vec3) {
        let db = *bias - self.bias_hat;
        let rotation =
            self.delta_rotation * So3::exp(&(self.d_rotation_d_gyro_bias * db.gyro_radps));
        let velocity = self.delta_velocity
            + self.d_velocity_d_accel_bias * db.accel_mps2
            + self.d_velocity_d_gyro_bias * db.gyro_radps;
        let position = self.delta_position
            + self.d_position_d_accel_bias * db.accel_mps2
            + self.d_position_d_gyro_bias * db.gyro_radps;
        (rotation, velocity, position)
    }

    /// Predicts the IMU pose and world velocity at `j` from those at `i` with
    /// the bias-corrected deltas (Forster eq. 33; no Coriolis term):
    /// `R_j = R_i ΔR`, `v_j = v_i + g Δt + R_i Δv`, `p_j = p_i + v_i Δt + ½ g Δt² + R_i Δp`.
    pub fn predict(
        &self,
        world_from_imu_i: &Se3,
        velocity_i: &Vec3,
        bias: &ImuBias,
    ) -> (Se3, Vec3) {
        let (d_rot, d_vel, d_pos) = self.corrected(bias);
        let g = self.params.gravity_in_world;
        let dt = self.delta_t_s;
        let r_i = world_from_imu_i.rotation;
        let rotation = r_i * d_rot;
        let velocity = velocity_i + g * dt + r_i * d_vel;
        let translation =
            world_from_imu_i.translation + velocity_i * dt + g * (0.5 * dt * dt) + r_i * d_pos;
        (Se3::new(rotation, translation), velocity)
    }
}
