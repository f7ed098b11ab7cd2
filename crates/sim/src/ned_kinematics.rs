//! The simulator's own Niryo Ned kinematics: forward kinematics from the URDF
//! table (domain-facts §3) and a damped-least-squares inverse kinematics used
//! only to plan sweeps. Deliberately independent of `f2e_robot`, which it is
//! used to test.

use f2e_geom::{Se3, So3, Vec3};

/// One revolute joint of the URDF chain: `T_parent_child = Trans(xyz) Rz(y) Ry(p) Rx(r) Rot(z, q)`.
#[derive(Clone, Copy, Debug)]
struct UrdfJoint {
    xyz: [f64; 3],
    rpy: [f64; 3],
    lower_rad: f64,
    upper_rad: f64,
}

/// The URDF's value of π (`PI = 3.14159265359` in the xacro), kept to match its numbers.
#[allow(clippy::approx_constant)]
const URDF_PI: f64 = 3.14159265359;
const HALF_PI: f64 = URDF_PI / 2.0;

const fn deg(d: f64) -> f64 {
    d * URDF_PI / 180.0
}

/// Niryo Ned joints 1..6 (`urdf/ned/niryo_ned.urdf.xacro`).
const NED_JOINTS: [UrdfJoint; 6] = [
    UrdfJoint {
        xyz: [0.0, 0.0, 0.1065],
        rpy: [0.0, 0.0, 0.0],
        lower_rad: deg(-170.0),
        upper_rad: deg(170.0),
    },
    UrdfJoint {
        xyz: [0.0, 0.0, 0.065],
        rpy: [HALF_PI, -HALF_PI, 0.0],
        lower_rad: deg(-109.44),
        upper_rad: deg(34.96),
    },
    UrdfJoint {
        xyz: [0.221, -0.012, 0.0],
        rpy: [0.0, 0.0, -HALF_PI],
        lower_rad: deg(-76.78),
        upper_rad: deg(89.96),
    },
    UrdfJoint {
        xyz: [0.047, 0.0325, 0.0],
        rpy: [0.0, HALF_PI, 0.0],
        lower_rad: deg(-119.75),
        upper_rad: deg(119.75),
    },
    UrdfJoint {
        xyz: [0.0, 0.0, 0.188],
        rpy: [URDF_PI, -HALF_PI, URDF_PI],
        lower_rad: deg(-110.01),
        upper_rad: deg(60.17),
    },
    UrdfJoint {
        xyz: [0.0197, 0.00925, 0.0],
        rpy: [0.0, HALF_PI, 0.0],
        lower_rad: deg(-144.96),
        upper_rad: deg(144.96),
    },
];

/// The fixed `hand_tool_joint`: hand_link to tool_link.
const NED_TOOL: UrdfJoint = UrdfJoint {
    xyz: [0.0, 0.0, 0.0215],
    rpy: [-HALF_PI, -HALF_PI, 0.0],
    lower_rad: 0.0,
    upper_rad: 0.0,
};

fn origin(j: &UrdfJoint) -> Se3 {
    Se3::new(
        So3::from_rpy(j.rpy[0], j.rpy[1], j.rpy[2]),
        Vec3::new(j.xyz[0], j.xyz[1], j.xyz[2]),
    )
}

/// Joint limits of the Ned, `(lower, upper)` radians per joint.
pub fn ned_joint_limits_rad() -> [(f64, f64); 6] {
    NED_JOINTS.map(|j| (j.lower_rad, j.upper_rad))
}

/// `base_from_hand`: base_link to hand_link for joints `q` (radians).
pub fn ned_base_from_hand(q: &[f64; 6]) -> Se3 {
    let mut base_from_link = Se3::identity();
    for (joint, &angle) in NED_JOINTS.iter().zip(q) {
        base_from_link = base_from_link * origin(joint) * Se3::from_rotation(So3::rot_z(angle));
    }
    base_from_link
}

/// `base_from_tool`: base_link to tool_link (the TCP with no tool offset; we
/// call it the flange) for joints `q` (radians).
pub fn ned_base_from_flange(q: &[f64; 6]) -> Se3 {
    ned_base_from_hand(q) * origin(&NED_TOOL)
}

/// Settings of the planning inverse kinematics.
#[derive(Clone, Copy, Debug)]
pub struct IkTarget {
    /// Wanted camera position in the base frame, m.
    pub p_camera_in_base: Vec3,
    /// Wanted optical axis (camera +z) in the base frame, unit.
    pub axis_in_base: Vec3,
}

/// Outcome of [`solve_ik_pointing`].
#[derive(Clone, Copy, Debug)]
pub struct IkSolution {
    /// Joint angles, rad.
    pub q_rad: [f64; 6],
    /// Remaining position error, m.
    pub position_error_m: f64,
    /// Remaining optical-axis angle error, rad.
    pub axis_error_rad: f64,
}

fn pointing_residual(q: &[f64; 6], flange_from_camera: &Se3, target: &IkTarget) -> [f64; 6] {
    let base_from_camera = ned_base_from_flange(q) * *flange_from_camera;
    let dp = base_from_camera.translation - target.p_camera_in_base;
    let axis = base_from_camera.rotation * Vec3::z();
    let da = axis.cross(&target.axis_in_base);
    // The cross product vanishes also for the opposite axis; add the dot term.
    let opposite = (1.0 - axis.dot(&target.axis_in_base)).max(0.0);
    [
        dp.x,
        dp.y,
        dp.z,
        0.1 * da.x + 0.1 * opposite,
        0.1 * da.y,
        0.1 * da.z,
    ]
}

/// Damped-least-squares IK for a camera on the flange: position and optical
/// axis are constrained, the roll about the optical axis is left free (the
/// arm's one redundant degree of freedom here). Starts from `q_start` and
/// stays on its branch, so a sequence of close targets gives a continuous
/// joint path. Joints are kept inside the limits by clamping.
pub fn solve_ik_pointing(
    q_start: &[f64; 6],
    flange_from_camera: &Se3,
    target: &IkTarget,
    max_iterations: usize,
) -> IkSolution {
    let limits = ned_joint_limits_rad();
    let mut q = *q_start;
    let h = 1e-6;
    for iteration in 0..max_iterations {
        let r = pointing_residual(&q, flange_from_camera, target);
        let norm: f64 = r.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm < 1e-10 {
            break;
        }
        let mut jac = nalgebra::SMatrix::<f64, 6, 6>::zeros();
        for k in 0..6 {
            let mut qp = q;
            let mut qm = q;
            qp[k] += h;
            qm[k] -= h;
            let rp = pointing_residual(&qp, flange_from_camera, target);
            let rm = pointing_residual(&qm, flange_from_camera, target);
            for i in 0..6 {
                jac[(i, k)] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        let rv = nalgebra::SVector::<f64, 6>::from_row_slice(&r);
        let lambda = 1e-4;
        let jtj = jac.transpose() * jac + nalgebra::SMatrix::<f64, 6, 6>::identity() * lambda;
        // Secondary task: a weak pull towards the middle of the joint range.
        let mut pull = nalgebra::SVector::<f64, 6>::zeros();
        for k in 0..6 {
            let mid = 0.5 * (limits[k].0 + limits[k].1);
            if iteration < max_iterations / 2 {
                pull[k] = 1e-5 * (q[k] - mid);
            }
        }
        let rhs = jac.transpose() * rv + pull;
        let Some(step) = jtj.cholesky().map(|c| c.solve(&rhs)) else {
            break;
        };
        for k in 0..6 {
            let s = step[k].clamp(-0.2, 0.2);
            q[k] = (q[k] - s).clamp(limits[k].0, limits[k].1);
        }
    }
    let base_from_camera = ned_base_from_flange(&q) * *flange_from_camera;
    let position_error_m = (base_from_camera.translation - target.p_camera_in_base).norm();
    let axis = base_from_camera.rotation * Vec3::z();
    let axis_error_rad = axis.dot(&target.axis_in_base).clamp(-1.0, 1.0).acos();
    IkSolution {
        q_rad: q,
        position_error_m,
        axis_error_rad,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(q: [f64; 6], xyz: [f64; 3], rpy: [f64; 3]) {
        let t = ned_base_from_flange(&q);
        for k in 0..3 {
            assert!(
                (t.translation[k] - xyz[k]).abs() < 2e-6,
                "{q:?}: {:?} vs {xyz:?}",
                t.translation
            );
        }
        let (r, p, y) = t.rotation.to_rpy();
        let got = So3::from_rpy(r, p, y);
        let want = So3::from_rpy(rpy[0], rpy[1], rpy[2]);
        assert!(
            (got.inverse() * want).angle() < 2e-6,
            "{q:?}: rpy ({r}, {p}, {y}) vs {rpy:?}"
        );
    }

    #[test]
    fn fk_matches_domain_fact_vectors() {
        check([0.0; 6], [0.2882, 0.0, 0.43425], [0.0, 0.0, 0.0]);
        check(
            [0.0, 0.5, -1.25, 0.0, 0.0, 0.0],
            [0.135129, 0.0, 0.213478],
            [0.0, 0.75, 0.0],
        );
        check(
            [0.3, -0.2, 0.4, 0.5, -0.6, 0.7],
            [0.304158, 0.101930, 0.458601],
            [1.219267, 0.327497, 0.589945],
        );
        let hand = ned_base_from_hand(&[0.0, 0.5, -1.25, 0.0, 0.0, 0.0]);
        assert!((hand.translation - Vec3::new(0.119398, 0.0, 0.228133)).norm() < 2e-6);
    }

    #[test]
    fn ik_recovers_a_reachable_pointing_target() {
        let flange_from_camera = Se3::new(So3::rot_x(0.02), Vec3::new(0.03, 0.0, 0.02));
        let q_true = [0.2, -0.3, 0.2, 0.4, -0.5, 0.3];
        let base_from_camera = ned_base_from_flange(&q_true) * flange_from_camera;
        let target = IkTarget {
            p_camera_in_base: base_from_camera.translation,
            axis_in_base: base_from_camera.rotation * Vec3::z(),
        };
        let sol = solve_ik_pointing(
            &[0.0, -0.2, 0.1, 0.2, -0.3, 0.1],
            &flange_from_camera,
            &target,
            200,
        );
        assert!(sol.position_error_m < 1e-7, "{sol:?}");
        assert!(sol.axis_error_rad < 1e-6, "{sol:?}");
    }
}
