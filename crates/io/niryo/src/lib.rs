//! # f2e_niryo: the Niryo Ned TCP protocol
//!
//! The arm is driven the way pyniryo drives it: TCP port 40001, each message a
//! 2-byte little-endian length then UTF-8 JSON, one reply per request
//! (`shared/domain-facts.md` §3). This crate holds both ends.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`framing`] | the length-prefixed JSON framing |
//! | [`client`] | [`NiryoClient`]: handshake, calibrate, move, read joints and pose |
//! | [`trajectory`] | [`ScanTrajectoryConfig`] and [`run_scan_trajectory`]: the scanning sweep with a 10 Hz joint log |
//! | [`sweep_plan`] | [`plan_sweep`]: the arc around the ear, solved by IK into a continuous joint path |
//! | [`kinematics`] | [`ArmKinematics`]: what the simulator needs from a robot model |
//! | [`sim`] | [`SimRobot`]: a simulated Ned speaking the same protocol (one client at a time) |
//! | [`error`] | [`NiryoError`] |
#![deny(missing_docs)]

pub mod client;
pub mod error;
pub mod framing;
pub mod kinematics;
pub mod sim;
pub mod sweep_plan;
pub mod trajectory;

pub use client::{DEFAULT_PORT, NiryoClient};
pub use error::NiryoError;
pub use kinematics::ArmKinematics;
pub use sim::{SimRobot, SimRobotConfig, SimRobotHandle};
pub use sweep_plan::{CameraTarget, SweepPlan, SweepPlanConfig, plan_sweep};
pub use trajectory::{
    ScanTrajectoryConfig, ScanTrajectoryReport, run_scan_trajectory, run_waypoints,
};
