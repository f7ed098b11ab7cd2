//! Plans the Ned's sweep around the ear: camera targets on the arc, IK from
//! knot to knot (staying on one branch), a joint-space spline through them.
//! The phone lies flat on the side of the flange, so the optical axis is
//! across the tool axis and the roll about it is left to the IK
//! (domain-facts §6).

use crate::config::{RobotConfig, TrajectoryConfig};
use crate::error::SimError;
use crate::ned_kinematics::{IkTarget, ned_joint_limits_rad, solve_ik_pointing};
use crate::scene::Landmarks;
use crate::trajectory::{RobotSweep, UniformCubicSpline, arc_direction};
use f2e_geom::{Mat3, Se3, So3, Vec3};

/// The robot base in the world: `base_out_m` along the ear's outward normal,
/// `base_below_m` below, `base_forward_m` forward, its x axis pointing back
/// at the ear horizontally, z up.
pub fn world_from_base(lm: &Landmarks, cfg: &RobotConfig) -> Se3 {
    let p = lm.ear_center + lm.ear_outward * cfg.base_out_m - Vec3::z() * cfg.base_below_m
        + lm.ear_forward * cfg.base_forward_m;
    let x0 = lm.ear_center - p;
    let x = Vec3::new(x0.x, x0.y, 0.0).normalize();
    let z = Vec3::z();
    let y = z.cross(&x);
    Se3::new(
        So3::from_matrix_orthonormalized(&Mat3::from_columns(&[x, y, z])),
        p,
    )
}

/// The phone camera on the flange.
pub fn flange_from_camera(cfg: &RobotConfig) -> Se3 {
    Se3::new(
        So3::exp(&Vec3::from(cfg.camera_in_flange_rotvec_rad)),
        Vec3::from(cfg.p_camera_in_flange_m),
    )
}

/// Plans the sweep over `duration_s`.
pub fn plan_robot_sweep(
    lm: &Landmarks,
    robot: &RobotConfig,
    traj: &TrajectoryConfig,
    duration_s: f64,
) -> Result<RobotSweep, SimError> {
    let world_from_base = world_from_base(lm, robot);
    let base_from_world = world_from_base.inverse();
    let flange_from_camera = flange_from_camera(robot);
    let arc = traj.arc_deg.to_radians();
    let knots = ((traj.arc_deg / 5.0).ceil() as usize).max(4) + 1;
    let target_at = |k: usize| {
        let a = -arc / 2.0 + arc * k as f64 / (knots - 1) as f64;
        let dir = arc_direction(lm, a, traj.arc_tilt_deg.to_radians());
        let eye = lm.ear_center + dir * traj.distance_m;
        IkTarget {
            p_camera_in_base: base_from_world.transform_point(&eye),
            axis_in_base: base_from_world.transform_vector(&(-dir)),
        }
    };
    // First knot: the best of a few starts; then warm-started knot to knot.
    let limits = ned_joint_limits_rad();
    let starts: Vec<[f64; 6]> = [
        [0.0, 0.5, -1.25, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.5, -0.3, 0.3, 1.0, -0.8, 0.5],
        [-0.5, -0.3, 0.3, -1.0, -0.8, -0.5],
        [0.8, 0.2, -0.5, 1.5, -1.2, 0.0],
        [-0.8, 0.2, -0.5, -1.5, -1.2, 0.0],
        [0.3, -0.6, 0.6, 0.0, -1.5, 1.5],
        [-0.3, -0.6, 0.6, 0.0, -1.5, -1.5],
    ]
    .to_vec();
    let first = target_at(0);
    let mut best: Option<crate::ned_kinematics::IkSolution> = None;
    for s in &starts {
        let sol = solve_ik_pointing(s, &flange_from_camera, &first, 300);
        let margin = sol
            .q_rad
            .iter()
            .zip(&limits)
            .map(|(q, (lo, hi))| (q - lo).min(hi - q))
            .fold(f64::INFINITY, f64::min);
        let score = sol.position_error_m + 0.05 * sol.axis_error_rad - 1e-4 * margin;
        if best.is_none_or(|b| {
            let bm = b
                .q_rad
                .iter()
                .zip(&limits)
                .map(|(q, (lo, hi))| (q - lo).min(hi - q))
                .fold(f64::INFINITY, f64::min);
            score < b.position_error_m + 0.05 * b.axis_error_rad - 1e-4 * bm
        }) {
            best = Some(sol);
        }
    }
    let mut q = best.map(|b| b.q_rad).unwrap_or([0.0; 6]);
    let mut per_joint: Vec<Vec<f64>> = (0..6).map(|_| Vec::with_capacity(knots)).collect();
    for k in 0..knots {
        let sol = solve_ik_pointing(&q, &flange_from_camera, &target_at(k), 300);
        let jump = sol
            .q_rad
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if sol.position_error_m > 1e-4 || sol.axis_error_rad > 1e-3 || (k > 0 && jump > 0.6) {
            return Err(SimError::Unreachable(format!(
                "knot {k} of {knots} ({:.0}° along the {:.0}° arc at {:.2} m): position error {:.1} mm, axis error {:.2}°, joint jump {:.2} rad",
                traj.arc_deg * k as f64 / (knots - 1) as f64,
                traj.arc_deg,
                traj.distance_m,
                sol.position_error_m * 1e3,
                sol.axis_error_rad.to_degrees(),
                jump
            )));
        }
        q = sol.q_rad;
        for j in 0..6 {
            per_joint[j].push(q[j]);
        }
    }
    Ok(RobotSweep {
        world_from_base,
        flange_from_camera,
        joint_splines: per_joint
            .iter()
            .map(|v| UniformCubicSpline::new(v))
            .collect(),
        duration_s,
    })
}
