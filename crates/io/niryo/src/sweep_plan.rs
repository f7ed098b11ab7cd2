//! Plans the scanning sweep of domain-facts §6 for the Ned: the camera on an
//! arc around the ear (125–140° at 22–24 cm), always looking at the ear
//! centre, with the phone lying flat on the side of the flange (its optical
//! axis across the tool axis, the roll about it left free). Each pose on the
//! arc is solved by inverse kinematics warm-started from the previous one,
//! in steps of at most [`SweepPlanConfig::ik_step_deg`], so the joints follow
//! one continuous branch inside the limits; a jump, a miss or a limit is an
//! error, never a silently different sweep.
//!
//! The pointing IK could live in `f2e_robot` next to its full-pose IK; it is
//! here because only the sweep needs it.

use f2e_geom::{Mat6, Se3, So3, Vec3, Vec6};
use f2e_robot::RobotModel;

use crate::NiryoError;

/// The sweep's geometry. Frames: `base` is the robot's `base_link`; `tool`
/// is its `tool_link` (x along the approach axis, as `get_pose` reports it).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SweepPlanConfig {
    /// The arm: `ned` or `ned2`.
    pub robot_model: String,
    /// Angle swept around the ear, degrees (domain facts §6: 125–140 gives a
    /// continuous path on a Ned).
    pub arc_deg: f64,
    /// Camera distance from the ear centre, m (22–24 cm).
    pub distance_m: f64,
    /// The ear centre in the base frame, m. Default: 0.44 m in front of the
    /// base and 0.30 m above it (the base 0.44 m out along the ear's normal
    /// and 0.30 m below it).
    pub ear_centre_in_base_m: [f64; 3],
    /// The ear's outward normal in the base frame (towards the arm); the arc
    /// is centred on it. Default `-x`.
    pub ear_outward_in_base: [f64; 3],
    /// The axis the arc turns about, base frame; default up (`+z`): a
    /// horizontal arc. Its component along the outward normal is ignored.
    pub arc_axis_in_base: [f64; 3],
    /// The camera's origin in the tool frame, m: the phone on the side of the
    /// flange. Default 3 cm along the tool axis, 2 cm to the side.
    pub camera_in_tool_m: [f64; 3],
    /// The camera's orientation in the tool frame as a rotation vector, rad.
    /// Default zero: the optical axis along the tool's `z`, across its
    /// approach axis.
    pub camera_in_tool_rotvec_rad: [f64; 3],
    /// The largest arc step between two IK solves, degrees (waypoints are a
    /// subset of the solved poses).
    pub ik_step_deg: f64,
    /// The largest change of any joint between two solved poses, rad; more
    /// means the IK changed branch, and the plan fails.
    pub max_joint_jump_rad: f64,
    /// A solved pose counts as reached within this camera position error, m.
    pub position_tolerance_m: f64,
    /// ... and this optical-axis error, rad.
    pub axis_tolerance_rad: f64,
}

impl Default for SweepPlanConfig {
    fn default() -> Self {
        Self {
            robot_model: "ned".into(),
            arc_deg: 130.0,
            distance_m: 0.23,
            ear_centre_in_base_m: [0.44, 0.0, 0.30],
            ear_outward_in_base: [-1.0, 0.0, 0.0],
            arc_axis_in_base: [0.0, 0.0, 1.0],
            camera_in_tool_m: [0.03, 0.0, 0.02],
            camera_in_tool_rotvec_rad: [0.0, 0.0, 0.0],
            ik_step_deg: 1.0,
            max_joint_jump_rad: 0.25,
            position_tolerance_m: 1e-5,
            axis_tolerance_rad: 1e-4,
        }
    }
}

/// Where the camera should be at one waypoint.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CameraTarget {
    /// Angle along the arc from its middle, rad.
    pub arc_angle_rad: f64,
    /// Camera position in the base frame, m.
    pub position_in_base_m: [f64; 3],
    /// Optical axis (camera `+z`) in the base frame: towards the ear centre.
    pub axis_in_base: [f64; 3],
}

/// A planned sweep.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SweepPlan {
    /// Joints of each waypoint, rad.
    pub waypoints_rad: Vec<[f64; 6]>,
    /// The camera target of each waypoint.
    pub targets: Vec<CameraTarget>,
    /// Largest camera position error of any solved pose, m.
    pub max_position_error_m: f64,
    /// Largest optical-axis error of any solved pose, rad.
    pub max_axis_error_rad: f64,
    /// Largest change of any joint between consecutive solved poses, rad.
    pub max_joint_jump_rad: f64,
    /// Smallest distance of any joint to its limits, rad.
    pub min_limit_margin_rad: f64,
}

/// Starting joints tried for the first pose (the best-placed path wins).
const SEEDS: [[f64; 6]; 8] = [
    [0.0, 0.5, -1.25, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.5, -0.3, 0.3, 1.0, -0.8, 0.5],
    [-0.5, -0.3, 0.3, -1.0, -0.8, -0.5],
    [0.8, 0.2, -0.5, 1.5, -1.2, 0.0],
    [-0.8, 0.2, -0.5, -1.5, -1.2, 0.0],
    [0.3, -0.6, 0.6, 0.0, -1.5, 1.5],
    [-0.3, -0.6, 0.6, 0.0, -1.5, -1.5],
];

/// The checked geometry of a config.
struct Geometry {
    model: RobotModel,
    ear: Vec3,
    outward: Vec3,
    forward: Vec3,
    tool_from_camera: Se3,
}

impl SweepPlanConfig {
    /// Checks the fields (no silent fixing).
    pub fn validate(&self) -> Result<(), NiryoError> {
        self.geometry().map(|_| ())
    }

    fn geometry(&self) -> Result<Geometry, NiryoError> {
        let bad = |m: String| Err(NiryoError::InvalidArgument(format!("sweep: {m}")));
        let Some(model) = RobotModel::from_name(&self.robot_model) else {
            return bad(format!(
                "unknown robot_model {:?} (use \"ned\" or \"ned2\")",
                self.robot_model
            ));
        };
        if !(self.arc_deg.is_finite() && self.arc_deg > 0.0 && self.arc_deg < 360.0) {
            return bad(format!("arc_deg must be in (0, 360), got {}", self.arc_deg));
        }
        if !(self.distance_m.is_finite() && self.distance_m > 0.05) {
            return bad(format!(
                "distance_m must be > 0.05 m, got {}",
                self.distance_m
            ));
        }
        let positive = [
            ("ik_step_deg", self.ik_step_deg),
            ("max_joint_jump_rad", self.max_joint_jump_rad),
            ("position_tolerance_m", self.position_tolerance_m),
            ("axis_tolerance_rad", self.axis_tolerance_rad),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} must be > 0, got {v}"));
            }
        }
        let vec = |name: &str, v: [f64; 3]| -> Result<Vec3, NiryoError> {
            let v = Vec3::from(v);
            if v.iter().all(|x| x.is_finite()) {
                Ok(v)
            } else {
                Err(NiryoError::InvalidArgument(format!(
                    "sweep: {name} has a non-finite value"
                )))
            }
        };
        let ear = vec("ear_centre_in_base_m", self.ear_centre_in_base_m)?;
        let outward = vec("ear_outward_in_base", self.ear_outward_in_base)?;
        let axis = vec("arc_axis_in_base", self.arc_axis_in_base)?;
        if outward.norm() < 1e-9 {
            return bad("ear_outward_in_base is zero".into());
        }
        let outward = outward.normalize();
        let axis = axis - outward * axis.dot(&outward);
        if axis.norm() < 1e-6 {
            return bad("arc_axis_in_base is parallel to ear_outward_in_base".into());
        }
        let forward = axis.normalize().cross(&outward);
        let tool_from_camera = Se3::new(
            So3::exp(&vec(
                "camera_in_tool_rotvec_rad",
                self.camera_in_tool_rotvec_rad,
            )?),
            vec("camera_in_tool_m", self.camera_in_tool_m)?,
        );
        Ok(Geometry {
            model,
            ear,
            outward,
            forward,
            tool_from_camera,
        })
    }

    /// `tool_link → camera`, the phone's mount.
    pub fn tool_from_camera(&self) -> Result<Se3, NiryoError> {
        self.geometry().map(|g| g.tool_from_camera)
    }

    /// The robot model named by [`Self::robot_model`].
    pub fn model(&self) -> Result<RobotModel, NiryoError> {
        self.geometry().map(|g| g.model)
    }
}

impl Geometry {
    /// The camera target at `angle` from the arc's middle.
    fn target(&self, config: &SweepPlanConfig, angle: f64) -> CameraTarget {
        let dir = self.outward * angle.cos() + self.forward * angle.sin();
        let eye = self.ear + dir * config.distance_m;
        CameraTarget {
            arc_angle_rad: angle,
            position_in_base_m: eye.into(),
            axis_in_base: (-dir).into(),
        }
    }
}

/// Plans `waypoints` (≥ 2) poses evenly spread along the arc, from one end
/// to the other.
pub fn plan_sweep(config: &SweepPlanConfig, waypoints: usize) -> Result<SweepPlan, NiryoError> {
    let g = config.geometry()?;
    if waypoints < 2 {
        return Err(NiryoError::InvalidArgument(format!(
            "sweep: need at least 2 waypoints, got {waypoints}"
        )));
    }
    let intervals = waypoints - 1;
    let per_interval = ((config.arc_deg / intervals as f64) / config.ik_step_deg)
        .ceil()
        .max(1.0) as usize;
    let steps = intervals * per_interval;
    let arc = config.arc_deg.to_radians();
    let targets: Vec<CameraTarget> = (0..=steps)
        .map(|k| g.target(config, -arc / 2.0 + arc * k as f64 / steps as f64))
        .collect();
    // Track the arc from every seed that reaches its first pose; keep the
    // path that stays furthest from the limits.
    let mut best: Option<SweepPlan> = None;
    let mut first_error = None;
    for seed in SEEDS {
        match track(&g, config, &targets, seed) {
            Ok(plan) => {
                if best
                    .as_ref()
                    .is_none_or(|b| plan.min_limit_margin_rad > b.min_limit_margin_rad)
                {
                    best = Some(plan);
                }
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    let mut plan = best.ok_or_else(|| {
        NiryoError::InvalidArgument(format!(
            "sweep: no continuous joint path for a {:.0}° arc at {:.3} m around the ear at {:?} m: {}",
            config.arc_deg,
            config.distance_m,
            config.ear_centre_in_base_m,
            first_error.unwrap_or_default()
        ))
    })?;
    plan.waypoints_rad = plan
        .waypoints_rad
        .into_iter()
        .step_by(per_interval)
        .collect();
    plan.targets = plan.targets.into_iter().step_by(per_interval).collect();
    Ok(plan)
}

/// Solves every target in order, warm-started from the previous pose.
fn track(
    g: &Geometry,
    config: &SweepPlanConfig,
    targets: &[CameraTarget],
    seed: [f64; 6],
) -> Result<SweepPlan, String> {
    let limits = g.model.joint_limits_rad();
    let mut q = seed;
    let mut plan = SweepPlan {
        waypoints_rad: Vec::with_capacity(targets.len()),
        targets: targets.to_vec(),
        max_position_error_m: 0.0,
        max_axis_error_rad: 0.0,
        max_joint_jump_rad: 0.0,
        min_limit_margin_rad: f64::INFINITY,
    };
    for (k, t) in targets.iter().enumerate() {
        let iterations = if k == 0 { 400 } else { 100 };
        let sol = solve_pointing(g, t, &q, iterations);
        let jump = sol
            .q
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let at = || {
            format!(
                "pose {k} of {} ({:.1}° from the arc's middle)",
                targets.len(),
                t.arc_angle_rad.to_degrees()
            )
        };
        if sol.position_error_m > config.position_tolerance_m
            || sol.axis_error_rad > config.axis_tolerance_rad
        {
            return Err(format!(
                "{} not reached: camera {:.2} mm and {:.3}° off (out of reach or against a joint limit)",
                at(),
                sol.position_error_m * 1e3,
                sol.axis_error_rad.to_degrees()
            ));
        }
        if k > 0 && jump > config.max_joint_jump_rad {
            return Err(format!(
                "{}: a joint jumps {jump:.2} rad (the IK changed branch)",
                at()
            ));
        }
        if k > 0 {
            plan.max_joint_jump_rad = plan.max_joint_jump_rad.max(jump);
        }
        plan.max_position_error_m = plan.max_position_error_m.max(sol.position_error_m);
        plan.max_axis_error_rad = plan.max_axis_error_rad.max(sol.axis_error_rad);
        let margin = sol
            .q
            .iter()
            .zip(&limits)
            .map(|(x, (lo, hi))| (x - lo).min(hi - x))
            .fold(f64::INFINITY, f64::min);
        plan.min_limit_margin_rad = plan.min_limit_margin_rad.min(margin);
        q = sol.q;
        plan.waypoints_rad.push(q);
    }
    Ok(plan)
}

struct Pointing {
    q: [f64; 6],
    position_error_m: f64,
    axis_error_rad: f64,
}

/// Length weighing the axis residual against the position residual, m.
const AXIS_WEIGHT_M: f64 = 0.1;

/// The camera pose at joints `q`.
fn base_from_camera(g: &Geometry, q: &[f64; 6]) -> Se3 {
    g.model.base_from_tool(q) * g.tool_from_camera
}

/// Residual `[p_camera − p_target; w (axis − axis_target)]`.
fn residual(g: &Geometry, t: &CameraTarget, q: &[f64; 6]) -> Vec6 {
    let c = base_from_camera(g, q);
    let dp = c.translation - Vec3::from(t.position_in_base_m);
    let da = (c.rotation * Vec3::z() - Vec3::from(t.axis_in_base)) * AXIS_WEIGHT_M;
    Vec6::new(dp.x, dp.y, dp.z, da.x, da.y, da.z)
}

/// The residual's Jacobian from the arm's body Jacobian `B` (rows `[ρ; φ]`
/// in the tool frame, right perturbation): with the camera at `c` and its
/// axis `u` in the tool frame, `dp = R (B_ρ − [c]× B_φ) dq` and
/// `da = −R [u]× B_φ dq`.
fn residual_jacobian(g: &Geometry, q: &[f64; 6]) -> Mat6 {
    let body = g.model.jacobian(q);
    let r = g.model.base_from_tool(q).rotation.matrix();
    let c = g.tool_from_camera.translation;
    let u = g.tool_from_camera.rotation * Vec3::z();
    let b_rho = body.fixed_rows::<3>(0).into_owned();
    let b_phi = body.fixed_rows::<3>(3).into_owned();
    let dp = r * (b_rho - f2e_geom::lie::hat(&c) * b_phi);
    let da = -(r * f2e_geom::lie::hat(&u) * b_phi) * AXIS_WEIGHT_M;
    let mut j = Mat6::zeros();
    j.fixed_rows_mut::<3>(0).copy_from(&dp);
    j.fixed_rows_mut::<3>(3).copy_from(&da);
    j
}

/// Levenberg-Marquardt on [`residual`], inside the joint limits; the roll
/// about the optical axis is free, and the damping keeps the solution on
/// the branch of `q0`.
fn solve_pointing(g: &Geometry, t: &CameraTarget, q0: &[f64; 6], iterations: usize) -> Pointing {
    let limits = g.model.joint_limits_rad();
    let clamp =
        |q: [f64; 6]| -> [f64; 6] { std::array::from_fn(|k| q[k].clamp(limits[k].0, limits[k].1)) };
    let mut q = clamp(*q0);
    let mut r = residual(g, t, &q);
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    for _ in 0..iterations {
        if cost < 1e-20 {
            break;
        }
        let j = residual_jacobian(g, &q);
        let jtj = j.transpose() * j;
        let mut lhs = jtj;
        for k in 0..6 {
            lhs[(k, k)] += lambda * (jtj[(k, k)] + 1e-6);
        }
        let Some(step) = lhs.cholesky().map(|c| c.solve(&(j.transpose() * r))) else {
            lambda *= 10.0;
            continue;
        };
        let largest = step.amax();
        let scale = if largest > 0.2 { 0.2 / largest } else { 1.0 };
        let cand = clamp(std::array::from_fn(|k| q[k] - step[k] * scale));
        let cand_r = residual(g, t, &cand);
        let cand_cost = cand_r.norm_squared();
        if cand_cost < cost {
            q = cand;
            r = cand_r;
            cost = cand_cost;
            lambda = (lambda / 3.0).max(1e-9);
        } else {
            lambda *= 4.0;
            if lambda > 1e9 {
                break;
            }
        }
    }
    let c = base_from_camera(g, &q);
    let axis = c.rotation * Vec3::z();
    Pointing {
        q,
        position_error_m: (c.translation - Vec3::from(t.position_in_base_m)).norm(),
        axis_error_rad: axis
            .dot(&Vec3::from(t.axis_in_base))
            .clamp(-1.0, 1.0)
            .acos(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_residual_jacobian_matches_central_differences() {
        let config = SweepPlanConfig {
            camera_in_tool_m: [0.03, -0.01, 0.02],
            camera_in_tool_rotvec_rad: [0.1, -0.2, 0.3],
            ..Default::default()
        };
        let g = config.geometry().expect("valid");
        let t = g.target(&config, 0.4);
        for q in [
            [0.3, -0.2, 0.4, 0.5, -0.6, 0.7],
            [-0.8, 0.2, -0.5, -1.5, -1.2, 0.0],
            [0.0, 0.5, -1.25, 0.0, 0.0, 0.0],
        ] {
            let analytic = residual_jacobian(&g, &q);
            let h = 1e-6;
            for k in 0..6 {
                let (mut qp, mut qm) = (q, q);
                qp[k] += h;
                qm[k] -= h;
                let numeric = (residual(&g, &t, &qp) - residual(&g, &t, &qm)) / (2.0 * h);
                let diff = (analytic.column(k) - numeric).amax();
                assert!(diff < 1e-7, "q {q:?} joint {k}: off by {diff}");
            }
        }
    }
}
