//! # f2e_robot: Niryo Ned / Ned2 kinematics and hand-eye calibration
//!
//! Pure maths: no I/O (the TCP protocol lives in `f2e_niryo`).
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`model`] | [`RobotModel`] (`Ned`, `Ned2`) with the URDF joint table, [`Link`], joint limits, home joints |
//! | [`kinematics`] | forward kinematics `base_from_tool` / `base_from_link` and the body Jacobian |
//! | [`inverse_kinematics`] | damped-least-squares IK within the limits: [`IkConfig`], [`IkResult`] |
//! | [`hand_eye`] | closed-form `A X = X B` ([`hand_eye_ax_xb`]) for `flange_from_camera` |
//! | [`error`] | [`RobotError`] |
//!
//! Conventions: `tool_link` (the TCP without tool offset) is the workspace's
//! flange, so `world_from_camera = world_from_base · base_from_tool(q) ·
//! flange_from_camera`. Jacobians are w.r.t. the right perturbation
//! `T ⊞ δ = T · Se3::exp(δ)`, `δ = [ρ; φ]`.
#![deny(missing_docs)]

pub mod error;
pub mod hand_eye;
pub mod inverse_kinematics;
pub mod kinematics;
pub mod model;

pub use error::RobotError;
pub use hand_eye::{HandEyeConfig, HandEyeResult, hand_eye_ax_xb, hand_eye_ax_xb_with};
pub use inverse_kinematics::{IkConfig, IkResult};
pub use model::{Link, RobotModel, URDF_PI};
