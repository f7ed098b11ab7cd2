//! The robot factor: the camera pose predicted by forward kinematics,
//! `world_from_base · base_from_flange(q(t + τ)) · flange_from_camera`,
//! against the camera pose variable, with the arm's clock offset `τ` (s) as a
//! variable.
//!
//! With `P = B F X` the predicted pose, `E = P⁻¹ T`, `r = log(E)` and right
//! perturbations: `∂r/∂δ_T = J_r⁻¹(r)`, `∂r/∂δ_X = −J_r⁻¹ Ad(E⁻¹)`,
//! `∂r/∂δ_B = −J_r⁻¹ Ad(E⁻¹) Ad((F X)⁻¹)`, and, since `F(t + dτ) ≈ F exp(V dτ)`
//! with `V` the flange's body twist, `∂r/∂τ = −J_r⁻¹ Ad(E⁻¹) Ad(X⁻¹) V`.

use super::to_dmatrix;
use crate::joint_track::JointTrack;
use f2e_geom::Se3;
use f2e_geom::lie::se3_right_jacobian_inv;
use f2e_solver::{Factor, Linearization, SolverError, Values, VarId, VarKey};
use nalgebra::{DMatrix, DVector};
use std::sync::Arc;

/// Where a frame sits on the arm's clock.
#[derive(Clone, Debug)]
pub struct RobotSample {
    /// The joint log.
    pub track: Arc<JointTrack>,
    /// The frame's time relative to the log's origin, before the clock
    /// offset, s (`t_arm = frame_time_s + τ`).
    pub frame_time_s: f64,
}

/// Camera pose from the arm's kinematics.
#[derive(Clone, Debug)]
pub struct RobotPoseFactor {
    /// `world_from_camera` of the frame.
    pub pose: VarId<Se3>,
    /// `world_from_base`.
    pub world_from_base: VarId<Se3>,
    /// `flange_from_camera` (hand-eye).
    pub flange_from_camera: VarId<Se3>,
    /// Arm clock minus frame clock, s.
    pub clock_offset_s: VarId<f64>,
    /// The frame's place on the arm clock.
    pub sample: RobotSample,
}

impl RobotPoseFactor {
    /// The predicted `world_from_camera` at the given values.
    pub fn predicted(&self, values: &Values) -> Result<Se3, SolverError> {
        let t = self.sample.frame_time_s + values.get(self.clock_offset_s)?;
        Ok(*values.get(self.world_from_base)?
            * self.sample.track.base_from_flange(t)
            * *values.get(self.flange_from_camera)?)
    }
}

impl Factor for RobotPoseFactor {
    fn kind(&self) -> &'static str {
        "robot"
    }
    fn keys(&self) -> Vec<VarKey> {
        vec![
            self.pose.key(),
            self.world_from_base.key(),
            self.flange_from_camera.key(),
            self.clock_offset_s.key(),
        ]
    }
    fn residual_dim(&self) -> usize {
        6
    }
    fn linearize(&self, values: &Values) -> Result<Linearization, SolverError> {
        let t = self.sample.frame_time_s + values.get(self.clock_offset_s)?;
        let b = *values.get(self.world_from_base)?;
        let x = *values.get(self.flange_from_camera)?;
        let f = self.sample.track.base_from_flange(t);
        let p = b * f * x;
        let e = p.inverse() * *values.get(self.pose)?;
        let r = e.log();
        let jr_inv = se3_right_jacobian_inv(&r);
        let ad_e_inv = e.inverse().adjoint();
        let d_x = -jr_inv * ad_e_inv;
        let d_b = d_x * (f * x).inverse().adjoint();
        let twist = self.sample.track.body_twist(t);
        let d_tau = d_x * x.inverse().adjoint() * twist;
        Ok(Linearization {
            residual: DVector::from_column_slice(r.as_slice()),
            jacobians: vec![
                to_dmatrix(&jr_inv),
                to_dmatrix(&d_b),
                to_dmatrix(&d_x),
                DMatrix::from_column_slice(6, 1, d_tau.as_slice()),
            ],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joint_track::JointMeasurement;
    use f2e_geom::Vec6;
    use f2e_robot::RobotModel;
    use f2e_solver::Problem;
    use f2e_solver::testing::assert_factor_jacobians;

    #[test]
    fn jacobians_match_numeric() {
        let samples: Vec<JointMeasurement> = (0..40)
            .map(|k| {
                let t = k as f64 * 0.1;
                JointMeasurement {
                    timestamp_ns: (t * 1e9) as i64,
                    joints_rad: [
                        0.3 * t.sin(),
                        0.2 + 0.1 * t,
                        -0.8 + 0.05 * t,
                        0.2 * t.cos(),
                        -0.5,
                        0.1 * t,
                    ],
                }
            })
            .collect();
        let track = Arc::new(JointTrack::new(RobotModel::Ned, &samples).unwrap());
        let mut problem = Problem::new();
        let factor = RobotPoseFactor {
            pose: problem.add_variable(Se3::exp(&Vec6::new(0.3, 0.1, 0.3, 0.4, -0.2, 0.1))),
            world_from_base: problem
                .add_variable(Se3::exp(&Vec6::new(0.1, -0.2, 0.05, 0.0, 0.1, 0.3))),
            flange_from_camera: problem
                .add_variable(Se3::exp(&Vec6::new(0.03, 0.0, 0.02, 0.01, -0.015, 0.02))),
            clock_offset_s: problem.add_variable(0.013),
            sample: RobotSample {
                track,
                frame_time_s: 1.234,
            },
        };
        // The twist is a central difference of the kinematics, so allow its
        // O(h²) error.
        assert_factor_jacobians(&factor, problem.values(), 1e-4);
    }
}
