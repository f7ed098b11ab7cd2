//! The grouped pose graph of the Fit2Ear paper (§4), made robust,
//! self-calibrating and usable without the arm.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`fuse`](mod@fuse) | [`fuse()`]: the whole stage in one call ([`FusionInput`] in, [`FusionResult`] out) |
//! | [`edges`] | which pairs are registered (consecutive, groups, loop closures) and the [`RegistrationEdge`]s |
//! | [`calibrate`] | closed-form initial calibration: time offsets, hand-eye, camera-IMU rotation, gravity |
//! | [`graph`] | [`solve_graph`]: the factor graph and its robust solve (outlier edges dropped) |
//! | [`factors`] | the IMU factor on camera poses with the extrinsic, the robot pose factor with clock offset |
//! | [`joint_track`] | the joint log as a continuous signal (Catmull-Rom, kinematics, body twist) |
//! | [`config`] | [`FusionConfig`] with documented defaults |
//! | [`result`] | [`FusionResult`], [`Calibration`], [`EdgeStats`] |
//! | [`error`] | [`FusionError`] |
//!
//! Frames: robot scans use the arm's base as the world; others the first
//! camera. Poses are `world_from_camera`.
#![deny(missing_docs)]

pub mod calibrate;
pub mod config;
pub mod edges;
pub mod error;
pub mod factors;
pub mod fuse;
pub mod graph;
pub mod joint_track;
pub mod result;

pub use config::FusionConfig;
pub use edges::{EdgeKind, RegistrationEdge};
pub use error::FusionError;
pub use fuse::{FusionInput, fuse};
pub use graph::{GraphSetup, ImuSetup, RobotSetup, solve_graph};
pub use joint_track::{JointMeasurement, JointTrack};
pub use result::{Calibration, EdgeStats, FrameSigma, FusionResult, StageSeconds};
