//! Forward kinematics and the body Jacobian.

use crate::{Link, RobotModel};
use f2e_geom::{Se3, So3, Vec6};
use nalgebra::SMatrix;

impl RobotModel {
    /// `base_from_tool(q)`: `base_link → tool_link`, the pose `get_pose`
    /// reports with no tool offset (the workspace's flange).
    pub fn base_from_tool(&self, q: &[f64; 6]) -> Se3 {
        self.base_from_link(q, Link::Tool)
    }

    /// `base_from_link(q, link)` for any link of the chain.
    pub fn base_from_link(&self, q: &[f64; 6], link: Link) -> Se3 {
        let mut base_from = Se3::identity();
        for (origin, &angle) in self.joint_origins().iter().zip(q).take(link.num_joints()) {
            base_from = base_from * *origin * Se3::from_rotation(So3::rot_z(angle));
        }
        if link == Link::Tool {
            base_from = base_from * self.hand_from_tool();
        }
        base_from
    }

    /// The body Jacobian `J` with `base_from_tool(q + dq) ≈ base_from_tool(q) ·
    /// Se3::exp(J dq)`: the workspace's right perturbation, rows `[ρ; φ]` in the
    /// tool frame.
    pub fn jacobian(&self, q: &[f64; 6]) -> SMatrix<f64, 6, 6> {
        let tool_from_base = self.base_from_tool(q).inverse();
        let mut jac = SMatrix::<f64, 6, 6>::zeros();
        let mut base_from_joint = Se3::identity();
        let mut z_twist = Vec6::zeros();
        z_twist[5] = 1.0;
        for (k, (origin, &angle)) in self.joint_origins().iter().zip(q).enumerate() {
            // Joint k's frame (its axis is +z, before or after the rotation alike).
            base_from_joint = base_from_joint * *origin;
            let tool_from_joint = tool_from_base * base_from_joint;
            jac.set_column(k, &(tool_from_joint.adjoint() * z_twist));
            base_from_joint = base_from_joint * Se3::from_rotation(So3::rot_z(angle));
        }
        jac
    }
}
