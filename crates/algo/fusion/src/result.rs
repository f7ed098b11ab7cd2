//! What the fusion stage returns: poses, calibration, edge statistics, report.

use crate::edges::RegistrationEdge;
use f2e_geom::{Se3, Vec3};
use f2e_solver::SolveReport;
use serde::{Deserialize, Serialize};

/// Everything estimated besides the poses. `None` where the source was absent.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Hand-eye `flange_from_camera` (robot scans).
    pub flange_from_camera: Option<Se3>,
    /// `world_from_base` (robot scans; the world is the base frame, so identity).
    pub world_from_base: Option<Se3>,
    /// `imu_from_camera` (scans with IMU).
    pub imu_from_camera: Option<Se3>,
    /// IMU clock minus frame clock: an IMU sample stamped `t` happened at frame
    /// time `t − imu_time_offset_ns`, ns.
    pub imu_time_offset_ns: Option<i64>,
    /// Correlation of the gyro and registration angular speeds at the offset.
    pub imu_time_offset_correlation: Option<f64>,
    /// Joint-log clock minus frame clock (`t_joints = t_frame + offset`), ns.
    pub joints_clock_offset_ns: Option<i64>,
    /// Correlation of the arm and reference angular speeds at the offset.
    pub joints_clock_offset_correlation: Option<f64>,
    /// Accelerometer bias, m/s².
    pub accel_bias_mps2: Option<Vec3>,
    /// Gyroscope bias, rad/s.
    pub gyro_bias_radps: Option<Vec3>,
    /// Gyroscope scale-factor error per axis, corrected before the IMU
    /// edges (`ω_meas = (1 + s) ⊙ ω_true + b`), where estimated (0 where
    /// not significant).
    pub gyro_scale_error: Option<Vec3>,
    /// Accelerometer scale-factor error per axis, corrected before the IMU
    /// edges, where estimated (0 where not significant).
    pub accel_scale_error: Option<Vec3>,
    /// Gravity in the world frame, m/s².
    pub gravity_in_world_mps2: Option<Vec3>,
    /// One-sigma uncertainty of `imu_from_camera`'s rotation about the
    /// camera's x, y and z axes, rad: the graph's marginal covariance at the
    /// solution. A scan that turns the phone about one axis only leaves the
    /// rotation about that axis poorly determined (a large sigma).
    #[serde(default)]
    pub imu_from_camera_rotation_sigma_rad: Option<Vec3>,
    /// One-sigma uncertainty of `flange_from_camera`: translation (m) and
    /// rotation (rad) along and about the camera's axes.
    #[serde(default)]
    pub flange_from_camera_sigma: Option<FrameSigma>,
}

/// Per-axis one-sigma uncertainty of an estimated rigid transform, in the
/// tangent space of its right-hand frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameSigma {
    /// Along x, y, z, m.
    pub translation_m: Vec3,
    /// About x, y, z, rad.
    pub rotation_rad: Vec3,
}

/// Counts of the graph's edges.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EdgeStats {
    /// Registration edges between consecutive frames.
    pub consecutive: usize,
    /// Registration edges inside groups.
    pub group: usize,
    /// Loop-closure registration edges.
    pub loop_closure: usize,
    /// Pairs whose registration failed or overlapped too little.
    pub failed_registrations: usize,
    /// Registration edges dropped as outliers after the robust solve.
    pub rejected_outliers: usize,
    /// IMU edges.
    pub imu: usize,
    /// Robot pose factors.
    pub robot: usize,
}

/// Wall time of each stage of [`crate::fuse`], seconds (zero where a stage
/// did not run).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StageSeconds {
    /// Registration of consecutive frames.
    pub consecutive_registration: f64,
    /// The closed-form calibrations (time offsets, hand-eye, camera-IMU).
    pub calibration: f64,
    /// Registration of the group, group-link and loop-closure pairs.
    pub group_registration: f64,
    /// The IMU time offset's profile of graph solves.
    pub imu_offset_profile: f64,
    /// The other graph solves: the registration-only graph (and the
    /// calibration again on it), the final graph and its uncertainties.
    pub pose_graph: f64,
}

/// The fused trajectory.
#[derive(Clone, Debug)]
pub struct FusionResult {
    /// `world_from_camera` per frame, in input order.
    pub world_from_camera: Vec<Se3>,
    /// IMU velocity in the world per frame, m/s (with IMU).
    pub velocities_mps: Option<Vec<Vec3>>,
    /// Estimated calibration.
    pub calibration: Calibration,
    /// The final solve.
    pub report: SolveReport,
    /// Edge counts.
    pub edges: EdgeStats,
    /// The registration edges used (after outlier rejection).
    pub registration_edges: Vec<RegistrationEdge>,
    /// Partial failures worth telling the user about.
    pub warnings: Vec<String>,
    /// Where the time went.
    pub stage_seconds: StageSeconds,
}
