//! Inverse kinematics by damped least squares (Levenberg-Marquardt) within the
//! joint limits.

use crate::{RobotError, RobotModel};
use f2e_geom::{Se3, Vec6};
use nalgebra::{SMatrix, SVector};

/// Settings of [`RobotModel::inverse_kinematics`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IkConfig {
    /// Iteration limit.
    pub max_iterations: usize,
    /// Converged when the tool position is within this of the target, m.
    pub position_tolerance_m: f64,
    /// ... and the tool orientation within this, rad.
    pub rotation_tolerance_rad: f64,
    /// Length that weighs rotation against translation in the cost
    /// `|Δp|² + (L·|Δφ|)²`, m.
    pub rotation_weight_m: f64,
    /// Initial Levenberg-Marquardt damping (relative to the weighted `JᵀJ`).
    pub initial_damping: f64,
    /// Largest change of any joint per iteration, rad.
    pub max_step_rad: f64,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            position_tolerance_m: 1e-6,
            rotation_tolerance_rad: 1e-6,
            rotation_weight_m: 0.1,
            initial_damping: 1e-3,
            max_step_rad: 0.3,
        }
    }
}

/// What [`RobotModel::inverse_kinematics`] found.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IkResult {
    /// The joints (always within the limits).
    pub q: [f64; 6],
    /// Whether both tolerances were met.
    pub converged: bool,
    /// Iterations run.
    pub iterations: usize,
    /// Distance between the reached and the target tool position, m.
    pub position_error_m: f64,
    /// Angle between the reached and the target tool orientation, rad.
    pub rotation_error_rad: f64,
}

impl RobotModel {
    /// Joints `q` with `base_from_tool(q) ≈ base_from_tool_target`, starting at
    /// `seed_q` (clamped into the limits) and staying within the limits. A
    /// target out of reach gives `converged = false` with the closest joints
    /// found; the solution is the one nearest the seed's branch.
    ///
    /// Errors on a non-finite target or seed or an invalid config.
    pub fn inverse_kinematics(
        &self,
        base_from_tool_target: &Se3,
        seed_q: &[f64; 6],
        config: &IkConfig,
    ) -> Result<IkResult, RobotError> {
        if !base_from_tool_target.is_finite() {
            return Err(RobotError::NonFinite("IK target"));
        }
        if !seed_q.iter().all(|x| x.is_finite()) {
            return Err(RobotError::NonFinite("IK seed"));
        }
        if !(config.rotation_weight_m > 0.0 && config.max_step_rad > 0.0) {
            return Err(RobotError::InvalidParameter(
                "IK rotation_weight_m and max_step_rad must be positive".into(),
            ));
        }
        let weight = weights(config.rotation_weight_m);
        let mut q = self.clamp_to_limits(seed_q);
        let mut err = self.tool_error(&q, base_from_tool_target);
        let mut cost = weighted_cost(&err, &weight);
        let mut damping = config.initial_damping;
        let mut iterations = 0;
        while iterations < config.max_iterations {
            if self.converged(&q, base_from_tool_target, config) {
                break;
            }
            iterations += 1;
            let jac = self.jacobian(&q);
            let jtw = jac.transpose() * SMatrix::<f64, 6, 6>::from_diagonal(&weight);
            let jtj = jtw * jac;
            let mut lhs = jtj;
            for k in 0..6 {
                lhs[(k, k)] += damping * (jtj[(k, k)] + 1e-9);
            }
            let Some(step) = lhs.cholesky().map(|c| c.solve(&(jtw * err))) else {
                damping *= 10.0;
                continue;
            };
            let candidate = self.take_step(&q, &step, config.max_step_rad);
            let cand_err = self.tool_error(&candidate, base_from_tool_target);
            let cand_cost = weighted_cost(&cand_err, &weight);
            if cand_cost < cost {
                q = candidate;
                err = cand_err;
                cost = cand_cost;
                damping = (damping / 3.0).max(1e-12);
            } else {
                damping *= 4.0;
                if damping > 1e12 {
                    break; // stuck at a limit or a local minimum
                }
            }
        }
        let reached = self.base_from_tool(&q);
        let position_error_m = (reached.translation - base_from_tool_target.translation).norm();
        let rotation_error_rad =
            (reached.rotation.inverse() * base_from_tool_target.rotation).angle();
        Ok(IkResult {
            q,
            converged: position_error_m <= config.position_tolerance_m
                && rotation_error_rad <= config.rotation_tolerance_rad,
            iterations,
            position_error_m,
            rotation_error_rad,
        })
    }

    /// The body-frame error `log(base_from_tool(q)⁻¹ · target)`.
    fn tool_error(&self, q: &[f64; 6], target: &Se3) -> Vec6 {
        (self.base_from_tool(q).inverse() * *target).log()
    }

    fn converged(&self, q: &[f64; 6], target: &Se3, config: &IkConfig) -> bool {
        let reached = self.base_from_tool(q);
        (reached.translation - target.translation).norm() <= config.position_tolerance_m
            && (reached.rotation.inverse() * target.rotation).angle()
                <= config.rotation_tolerance_rad
    }

    /// `q + step`, the step scaled so no joint moves more than `max_step_rad`,
    /// then clamped into the limits.
    fn take_step(&self, q: &[f64; 6], step: &SVector<f64, 6>, max_step_rad: f64) -> [f64; 6] {
        let largest = step.amax();
        let scale = if largest > max_step_rad {
            max_step_rad / largest
        } else {
            1.0
        };
        self.clamp_to_limits(&std::array::from_fn(|k| q[k] + step[k] * scale))
    }
}

fn weights(rotation_weight_m: f64) -> Vec6 {
    let r2 = rotation_weight_m * rotation_weight_m;
    Vec6::new(1.0, 1.0, 1.0, r2, r2, r2)
}

fn weighted_cost(err: &Vec6, weight: &Vec6) -> f64 {
    err.component_mul(err).dot(weight)
}
