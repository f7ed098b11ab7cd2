//! The IMU preintegration factor on CAMERA poses with the camera-to-IMU
//! extrinsic as a variable.
//!
//! `world_from_imu = world_from_camera · imu_from_camera⁻¹`. With right
//! perturbations and `Y = imu_from_camera`:
//! `T ⊞ δ` moves `world_from_imu` by `exp(Ad_Y δ)` on the right, so
//! `∂r/∂δ_T = ∂r/∂δ_W · Ad_Y`; `Y ⊞ δ` moves it by `exp(−Ad_Y δ)`, so
//! `∂r/∂δ_Y = −(∂r/∂δ_Wi + ∂r/∂δ_Wj) · Ad_Y`.
//!
//! Gravity may be a variable too: the preintegration used `g₀` (its
//! parameters'); with `g = g₀ + Δg`, `r_v` gains `−R_iᵀ Δg Δt` and `r_p`
//! gains `−½ R_iᵀ Δg Δt²` (exactly: gravity enters linearly), whose rotation
//! derivatives join `∂r/∂δ_Wi`.

use super::to_dmatrix;
use f2e_geom::{Se3, Vec3, Vec6};
use f2e_imu::{ImuBias, PreintegratedImu, imu_residual};
use f2e_solver::{Factor, Linearization, SolverError, Values, VarId, VarKey};
use nalgebra::DVector;

/// Forster's IMU factor between frames `i` and `j` (residual `[r_R, r_v, r_p]`).
#[derive(Clone, Debug)]
pub struct ImuFactor {
    /// `world_from_camera` at `i`.
    pub pose_i: VarId<Se3>,
    /// IMU velocity in the world at `i`, m/s.
    pub vel_i: VarId<Vec3>,
    /// `world_from_camera` at `j`.
    pub pose_j: VarId<Se3>,
    /// IMU velocity in the world at `j`, m/s.
    pub vel_j: VarId<Vec3>,
    /// The bias `[accel; gyro]` over the interval.
    pub bias: VarId<Vec6>,
    /// `imu_from_camera`.
    pub imu_from_camera: VarId<Se3>,
    /// Gravity in the world frame, m/s², when it is estimated; `None` uses
    /// the preintegration's.
    pub gravity_in_world: Option<VarId<Vec3>>,
    /// The preintegrated measurement.
    pub pim: PreintegratedImu,
}

impl Factor for ImuFactor {
    fn kind(&self) -> &'static str {
        "imu"
    }
    fn keys(&self) -> Vec<VarKey> {
        let mut keys = vec![
            self.pose_i.key(),
            self.vel_i.key(),
            self.pose_j.key(),
            self.vel_j.key(),
            self.bias.key(),
            self.imu_from_camera.key(),
        ];
        keys.extend(self.gravity_in_world.map(|g| g.key()));
        keys
    }
    fn residual_dim(&self) -> usize {
        9
    }
    fn linearize(&self, values: &Values) -> Result<Linearization, SolverError> {
        let y = *values.get(self.imu_from_camera)?;
        let camera_from_imu = y.inverse();
        let wi = *values.get(self.pose_i)? * camera_from_imu;
        let wj = *values.get(self.pose_j)? * camera_from_imu;
        let bias = ImuBias::from_vector(values.get(self.bias)?);
        let mut r = imu_residual(
            &self.pim,
            &wi,
            values.get(self.vel_i)?,
            &wj,
            values.get(self.vel_j)?,
            &bias,
        );
        let mut d_gravity = None;
        if let Some(g) = self.gravity_in_world {
            let dg = values.get(g)? - self.pim.params().gravity_in_world;
            let dt = self.pim.delta_t_s();
            let r_i_t = wi.rotation.inverse().matrix();
            let dv = -(r_i_t * dg) * dt;
            let dp = dv * (0.5 * dt);
            for (row, d) in [(3, dv), (6, dp)] {
                let mut block = r.residual.fixed_rows_mut::<3>(row);
                block += d;
                // (R_i Exp(φ))ᵀ x = R_iᵀ x + [R_iᵀ x]× φ.
                let mut rot = r.d_pose_i.fixed_view_mut::<3, 3>(row, 3);
                rot += f2e_geom::lie::hat(&d);
            }
            let mut jg = nalgebra::SMatrix::<f64, 9, 3>::zeros();
            jg.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-r_i_t * dt));
            jg.fixed_view_mut::<3, 3>(6, 0)
                .copy_from(&(-r_i_t * (0.5 * dt * dt)));
            d_gravity = Some(to_dmatrix(&jg));
        }
        let ad_y = y.adjoint();
        let d_ti = r.d_pose_i * ad_y;
        let d_tj = r.d_pose_j * ad_y;
        let d_y = -(r.d_pose_i + r.d_pose_j) * ad_y;
        let mut jacobians = vec![
            to_dmatrix(&d_ti),
            to_dmatrix(&r.d_vel_i),
            to_dmatrix(&d_tj),
            to_dmatrix(&r.d_vel_j),
            to_dmatrix(&r.d_bias_i),
            to_dmatrix(&d_y),
        ];
        jacobians.extend(d_gravity);
        Ok(Linearization {
            residual: DVector::from_column_slice(r.residual.as_slice()),
            jacobians,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use f2e_imu::PreintegrationParams;
    use f2e_solver::Problem;
    use f2e_solver::testing::assert_factor_jacobians;

    #[test]
    fn jacobians_match_numeric() {
        let params = PreintegrationParams::z_up(9.81);
        let mut pim = PreintegratedImu::new(params, ImuBias::zero());
        for k in 0..20 {
            let t = k as f64 * 0.01;
            pim.integrate(
                &Vec3::new(0.3 * t, 9.7, 0.2),
                &Vec3::new(0.2, -0.1 + t, 0.3),
                0.01,
            );
        }
        let mut problem = Problem::new();
        let factor = ImuFactor {
            pose_i: problem.add_variable(Se3::exp(&Vec6::new(0.1, 0.2, 0.3, 0.4, -0.2, 0.1))),
            vel_i: problem.add_variable(Vec3::new(0.1, -0.2, 0.05)),
            pose_j: problem.add_variable(Se3::exp(&Vec6::new(0.12, 0.25, 0.28, 0.45, -0.15, 0.2))),
            vel_j: problem.add_variable(Vec3::new(0.12, -0.1, 0.0)),
            bias: problem.add_variable(Vec6::new(0.01, -0.02, 0.03, 0.001, 0.002, -0.003)),
            imu_from_camera: problem
                .add_variable(Se3::exp(&Vec6::new(0.01, 0.008, -0.003, 0.1, -1.5, 0.05))),
            gravity_in_world: None,
            pim,
        };
        assert_factor_jacobians(&factor, problem.values(), 1e-5);
        // With gravity as a variable, away from the preintegration's.
        let with_gravity = ImuFactor {
            gravity_in_world: Some(problem.add_variable(Vec3::new(0.3, -0.2, -9.78))),
            ..factor
        };
        assert_factor_jacobians(&with_gravity, problem.values(), 1e-5);
        // The gravity variable acts exactly as preintegrating with that gravity.
        let g1 = Vec3::new(0.3, -0.2, -9.78);
        let mut pim1 =
            PreintegratedImu::new(PreintegrationParams::with_gravity(g1), ImuBias::zero());
        for k in 0..20 {
            let t = k as f64 * 0.01;
            pim1.integrate(
                &Vec3::new(0.3 * t, 9.7, 0.2),
                &Vec3::new(0.2, -0.1 + t, 0.3),
                0.01,
            );
        }
        let fixed = ImuFactor {
            gravity_in_world: None,
            pim: pim1,
            ..with_gravity.clone()
        };
        let (a, b) = (
            with_gravity.linearize(problem.values()).unwrap().residual,
            fixed.linearize(problem.values()).unwrap().residual,
        );
        assert!((&a - &b).norm() < 1e-12, "{a} vs {b}");
    }
}
