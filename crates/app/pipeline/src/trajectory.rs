//! Recording → camera trajectory: depth maps to prepared clouds, then the
//! fusion stage (registration edges, IMU, robot, self-calibration, robust pose
//! graph). The adapter between `f2e_io`'s recording and `f2e_fusion`'s plain
//! inputs; no algorithm lives here.

use f2e_fusion::{
    Calibration, EdgeStats, FusionConfig, FusionInput, JointMeasurement, StageSeconds, fuse,
};
use f2e_geom::{Se3, Vec3};
use f2e_imu::ImuMeasurement;
use f2e_register::{
    DepthToCloudConfig, PreparedCloud, RegistrationConfig, depth_to_cloud, prepare,
};
use f2e_robot::RobotModel;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Settings of the trajectory stage.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrajectoryConfig {
    /// Depth map to cloud (range, flying pixels, voxel size, normals).
    pub cloud: DepthToCloudConfig,
    /// Pairwise registration.
    pub register: RegistrationConfig,
    /// The pose graph: sources, groups, noise, outliers, calibration.
    pub fusion: FusionConfig,
}

/// Which sensor sources enter the graph (registration is always used).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Sources {
    /// IMU preintegration edges.
    pub imu: bool,
    /// Robot forward kinematics.
    pub robot: bool,
}

impl TrajectoryConfig {
    /// Switches the IMU and robot sources.
    pub fn with_sources(mut self, sources: Sources) -> Self {
        self.fusion.use_imu = sources.imu;
        self.fusion.use_robot = sources.robot;
        self
    }
}

/// Numbers worth reporting about the stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryReport {
    /// Frames in the trajectory.
    pub frames: usize,
    /// Whether the IMU was used.
    pub used_imu: bool,
    /// Whether the arm's joint log was used.
    pub used_robot: bool,
    /// Graph edges.
    pub edges: EdgeStats,
    /// Solver iterations.
    pub solver_iterations: usize,
    /// Cost before / after the final solve.
    pub solver_initial_cost: f64,
    /// Cost after the final solve.
    pub solver_final_cost: f64,
    /// Whether the solver converged.
    pub solver_converged: bool,
    /// Per factor kind: `(count, rms residual)` after the solve.
    pub residuals: Vec<(String, usize, f64)>,
    /// Seconds spent building clouds.
    pub cloud_seconds: f64,
    /// Seconds spent in registration and the graph.
    pub fusion_seconds: f64,
    /// `fusion_seconds` stage by stage.
    #[serde(default)]
    pub fusion_stage_seconds: StageSeconds,
}

/// The stage's output.
#[derive(Clone, Debug)]
pub struct TrajectoryResult {
    /// `(timestamp_ns, world_from_camera)` per frame, in frame order.
    pub world_from_camera: Vec<(i64, Se3)>,
    /// Estimated extrinsics, offsets and biases.
    pub calibration: Calibration,
    /// Summary numbers.
    pub report: TrajectoryReport,
    /// Partial failures.
    pub warnings: Vec<String>,
}

/// What went wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// A frame's depth map could not become a usable cloud.
    #[error("frame {index}: {message}")]
    Cloud {
        /// The frame's file index.
        index: u32,
        /// Why.
        message: String,
    },
    /// The fusion stage failed.
    #[error(transparent)]
    Fusion(#[from] f2e_fusion::FusionError),
}

/// Estimates the camera trajectory of a recording.
pub fn estimate_trajectory(
    rec: &f2e_io::Recording,
    config: &TrajectoryConfig,
) -> Result<TrajectoryResult, TrajectoryError> {
    let t0 = std::time::Instant::now();
    let clouds = prepare_clouds(rec, config)?;
    let cloud_seconds = t0.elapsed().as_secs_f64();
    let times: Vec<i64> = rec.frames.iter().map(|f| f.timestamp_ns).collect();
    let imu: Vec<ImuMeasurement> = rec
        .imu
        .iter()
        .map(|s| ImuMeasurement::new(s.timestamp_ns, s.accel_mps2, s.gyro_radps))
        .collect();
    let joints: Option<Vec<JointMeasurement>> = rec.joints.as_ref().map(|js| {
        js.iter()
            .map(|j| JointMeasurement {
                timestamp_ns: j.timestamp_ns,
                joints_rad: j.joints_rad,
            })
            .collect()
    });
    let mut warnings = Vec::new();
    let model = match rec.meta.robot.as_deref().map(RobotModel::from_name) {
        Some(Some(m)) => m,
        Some(None) => {
            warnings.push(format!(
                "unknown robot {:?} in meta.json; assuming the Ned",
                rec.meta.robot
            ));
            RobotModel::Ned
        }
        None => RobotModel::Ned,
    };
    let input = FusionInput {
        frame_timestamps_ns: &times,
        clouds: &clouds,
        imu: &imu,
        joints: joints.as_deref().map(|j| (j, model)),
    };
    let t1 = std::time::Instant::now();
    let result = fuse(&input, &config.register, &config.fusion)?;
    warnings.extend(result.warnings.iter().cloned());
    let report = TrajectoryReport {
        frames: times.len(),
        used_imu: result.edges.imu > 0,
        used_robot: result.edges.robot > 0,
        edges: result.edges.clone(),
        solver_iterations: result.report.iterations,
        solver_initial_cost: result.report.initial_cost,
        solver_final_cost: result.report.final_cost,
        solver_converged: result.report.converged,
        residuals: result
            .report
            .per_kind
            .iter()
            .map(|(k, s)| (k.to_string(), s.count, s.rms_residual))
            .collect(),
        cloud_seconds,
        fusion_seconds: t1.elapsed().as_secs_f64(),
        fusion_stage_seconds: result.stage_seconds,
    };
    Ok(TrajectoryResult {
        world_from_camera: times
            .iter()
            .copied()
            .zip(result.world_from_camera.iter().copied())
            .collect(),
        calibration: result.calibration,
        report,
        warnings,
    })
}

/// Depth → cloud → prepared cloud for every frame, in parallel.
fn prepare_clouds(
    rec: &f2e_io::Recording,
    config: &TrajectoryConfig,
) -> Result<Vec<PreparedCloud>, TrajectoryError> {
    rec.frames
        .par_iter()
        .map(|f| {
            let err = |e: f2e_register::RegisterError| TrajectoryError::Cloud {
                index: f.index,
                message: e.to_string(),
            };
            let rgb = f.rgb_view();
            let cloud = depth_to_cloud(
                &f.depth.depth_m,
                f.depth.width,
                f.depth.height,
                &f.camera,
                rgb,
                &config.cloud,
            )
            .map_err(err)?;
            prepare(cloud, &config.register).map_err(err)
        })
        .collect()
}

/// The calibration as (label, value) rows, each estimate with `± sigma`
/// (one sigma, per axis) where the graph's marginals give one: the report's
/// Calibration table and `fit2ear trajectory`'s summary.
pub fn calibration_rows(c: &Calibration) -> Vec<(String, String)> {
    let v3 = |v: &Vec3, scale: f64, digits: usize| {
        format!(
            "({:.d$}, {:.d$}, {:.d$})",
            v.x * scale,
            v.y * scale,
            v.z * scale,
            d = digits
        )
    };
    let with_sigma = |value: String, sigma: Option<String>| match sigma {
        Some(s) => format!("{value} ± {s}"),
        None => value,
    };
    let mut rows = Vec::new();
    if let Some(x) = &c.flange_from_camera {
        let s = c.flange_from_camera_sigma.as_ref();
        rows.push((
            "hand-eye translation (flange_from_camera), mm".to_string(),
            with_sigma(
                v3(&x.translation, 1e3, 3),
                s.map(|s| v3(&s.translation_m, 1e3, 3)),
            ),
        ));
        rows.push((
            "hand-eye rotation (rotation vector), deg".to_string(),
            with_sigma(
                v3(&x.rotation.log(), 180.0 / std::f64::consts::PI, 3),
                s.map(|s| v3(&s.rotation_rad, 180.0 / std::f64::consts::PI, 3)),
            ),
        ));
    }
    if let Some(y) = &c.imu_from_camera {
        rows.push((
            "camera-IMU rotation (imu_from_camera, rotation vector), deg".to_string(),
            with_sigma(
                v3(&y.rotation.log(), 180.0 / std::f64::consts::PI, 3),
                c.imu_from_camera_rotation_sigma_rad.as_ref().map(|s| {
                    format!(
                        "{} about the camera's axes",
                        v3(s, 180.0 / std::f64::consts::PI, 3)
                    )
                }),
            ),
        ));
    }
    let offset = |ns: i64, correlation: Option<f64>| match correlation {
        Some(r) => format!("{:.2} ms (correlation {r:.3})", ns as f64 * 1e-6),
        None => format!("{:.2} ms", ns as f64 * 1e-6),
    };
    if let Some(ns) = c.imu_time_offset_ns {
        rows.push((
            "IMU time offset (IMU clock − frame clock)".to_string(),
            offset(ns, c.imu_time_offset_correlation),
        ));
    }
    if let Some(ns) = c.joints_clock_offset_ns {
        rows.push((
            "arm clock offset (joint log − frame clock)".to_string(),
            offset(ns, c.joints_clock_offset_correlation),
        ));
    }
    for (label, v, scale, unit) in [
        (
            "gyroscope bias",
            &c.gyro_bias_radps,
            180.0 / std::f64::consts::PI,
            "deg/s",
        ),
        ("accelerometer bias", &c.accel_bias_mps2, 1.0, "m/s²"),
        ("gyroscope scale error", &c.gyro_scale_error, 100.0, "%"),
        (
            "accelerometer scale error",
            &c.accel_scale_error,
            100.0,
            "%",
        ),
    ] {
        if let Some(v) = v {
            rows.push((format!("{label}, {unit}"), v3(v, scale, 4)));
        }
    }
    rows
}
