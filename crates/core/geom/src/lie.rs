//! Lie groups SO(3) and SE(3) over `f64`, with the Jacobians estimation needs.
//!
//! Tangent conventions (as Sophus): an SE(3) tangent is `[rho; phi]`, translation
//! part first, rotation part second. Perturbations are written as in Forster et al.
//! and Barfoot, "State Estimation for Robotics" (2017), §7.1:
//! `exp(x + dx) ≈ exp(x) · exp(J_r(x) dx) ≈ exp(J_l(x) dx) · exp(x)`.

mod jacobians;
mod se3;
mod so3;

pub use jacobians::{
    se3_left_jacobian, se3_left_jacobian_inv, se3_right_jacobian, se3_right_jacobian_inv,
    so3_left_jacobian, so3_left_jacobian_inv, so3_right_jacobian, so3_right_jacobian_inv,
};
pub use se3::Se3;
pub use so3::{So3, hat, vee};
