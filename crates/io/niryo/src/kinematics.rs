//! What the simulated arm needs from a kinematic model, as a small trait so
//! the simulator does not fix one robot (the CLI plugs in `f2e_robot`'s Ned).

use f2e_geom::Se3;

/// Forward/inverse kinematics and limits of a 6-joint arm.
pub trait ArmKinematics: Send + Sync {
    /// The TCP (`tool_link`) pose in the base frame for joints `q` (rad).
    fn base_from_tool(&self, q_rad: &[f64; 6]) -> Se3;
    /// A joint configuration reaching `base_from_tool`, starting from `seed_rad`;
    /// `None` when unreachable.
    fn inverse_kinematics(&self, base_from_tool: &Se3, seed_rad: &[f64; 6]) -> Option<[f64; 6]>;
    /// `[min, max]` of each joint, radians.
    fn joint_limits_rad(&self) -> [[f64; 2]; 6];
    /// Maximum speed of each joint, rad/s.
    fn joint_velocity_limits_radps(&self) -> [f64; 6];
    /// The home (sleep) configuration, radians.
    fn home_rad(&self) -> [f64; 6];
}

/// `[x, y, z, roll, pitch, yaw]` of a pose, with the URDF/ROS convention
/// `R = Rz(yaw) Ry(pitch) Rx(roll)` that `GET_POSE` uses.
pub fn pose_to_xyzrpy(base_from_tool: &Se3) -> [f64; 6] {
    let t = base_from_tool.translation;
    let (roll, pitch, yaw) = base_from_tool.rotation.to_rpy();
    [t.x, t.y, t.z, roll, pitch, yaw]
}

/// The inverse of [`pose_to_xyzrpy`].
pub fn xyzrpy_to_pose(p: &[f64; 6]) -> Se3 {
    Se3 {
        rotation: f2e_geom::So3::from_rpy(p[3], p[4], p[5]),
        translation: f2e_geom::Vec3::new(p[0], p[1], p[2]),
    }
}

/// The Niryo Ned/Ned2 of `f2e_robot` (URDF kinematics, damped least-squares IK).
impl ArmKinematics for f2e_robot::RobotModel {
    fn base_from_tool(&self, q_rad: &[f64; 6]) -> Se3 {
        f2e_robot::RobotModel::base_from_tool(self, q_rad)
    }

    fn inverse_kinematics(&self, base_from_tool: &Se3, seed_rad: &[f64; 6]) -> Option<[f64; 6]> {
        f2e_robot::RobotModel::inverse_kinematics(
            self,
            base_from_tool,
            seed_rad,
            &f2e_robot::IkConfig::default(),
        )
        .ok()
        .filter(|r| r.converged)
        .map(|r| r.q)
    }

    fn joint_limits_rad(&self) -> [[f64; 2]; 6] {
        f2e_robot::RobotModel::joint_limits_rad(self).map(|(lo, hi)| [lo, hi])
    }

    fn joint_velocity_limits_radps(&self) -> [f64; 6] {
        self.max_joint_velocity_radps()
    }

    fn home_rad(&self) -> [f64; 6] {
        f2e_robot::RobotModel::home_rad()
    }
}
