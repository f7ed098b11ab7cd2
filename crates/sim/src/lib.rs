//! # f2e_sim: the scan simulator, with ground truth
//!
//! Simulates what the Fit2Ear capture produces (TrueDepth depth and colour at
//! 10 Hz, CoreMotion IMU at 100 Hz, the Niryo Ned's joint log) around a
//! parametric human ear, and everything true about it. It never shares
//! estimator code with the crates it tests: the Ned kinematics, the camera
//! paths and the IMU model here are its own.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`config`] | [`SimConfig`] and its nested configs, with the realistic defaults |
//! | [`ear_shape`] | the parametric ear and head: [`EarShape`], height field, helix and canal |
//! | [`head_mesh`] | triangulating it (and the feature card) into one trimmed mesh |
//! | [`head_motion`] | the subject's head moving in the lab during the scan |
//! | [`subject`] | per-subject shapes, left/right differences, skin tone, from seeds |
//! | [`scene`] | [`Scene`]: the world-frame mesh, BVH, materials, landmarks; external meshes |
//! | [`bvh`] | the ray-casting hierarchy |
//! | [`raycast`] | one ray per pixel |
//! | [`depth_noise`] | the TrueDepth error model (correlated noise, dropouts, shadows, quantisation) |
//! | [`hair`] | [`hair::HairConfig`]: hair over the scalp (dropouts, returns off the scalp), UNVERIFIED, off by default |
//! | [`color_render`] | shading, skin texture and card pattern |
//! | [`trajectory`] | camera paths: the robot sweep and the free-hand arc |
//! | [`ned_kinematics`] | the simulator's own Ned FK and planning IK |
//! | [`robot_plan`] | planning the Ned's sweep around the ear |
//! | [`imu_sim`] | IMU samples from the trajectory |
//! | [`simulate`](mod@simulate) | the entry points [`simulate()`], [`simulate_in_memory`] |
//! | [`error`] | [`SimError`] |
//!
//! World frame of the ground truth: see [`scene`].
#![deny(missing_docs)]

pub mod bvh;
pub mod color_render;
pub mod config;
pub mod depth_filter;
pub mod depth_noise;
pub mod ear_shape;
pub mod error;
pub mod hair;
pub mod head_mesh;
pub mod head_motion;
pub mod imu_sim;
pub mod ned_kinematics;
pub mod raycast;
pub mod robot_plan;
pub mod scene;
pub mod simulate;
pub mod subject;
pub mod trajectory;

pub use config::{
    CameraConfig, DepthFilterConfig, DepthNoiseConfig, ImuConfig, RobotConfig, ShapeConfig,
    SimConfig, TrajectoryConfig,
};
pub use ear_shape::EarShape;
pub use error::SimError;
pub use scene::{Landmarks, Scene};
pub use simulate::{
    GroundTruthData, SimSummary, simulate, simulate_in_memory, simulate_in_memory_with_scene,
    simulate_with_scene,
};
