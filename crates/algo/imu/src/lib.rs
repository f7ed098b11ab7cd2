//! # f2e_imu: IMU preintegration, the IMU factor and IMU calibration
//!
//! Pure maths: takes [`f2e_geom`] types and slices, does no I/O.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`params`] | [`PreintegrationParams`]: gravity (no default: [`PreintegrationParams::z_up`] / [`PreintegrationParams::z_down`]) and noise densities |
//! | [`bias`] | [`ImuBias`]: accelerometer and gyroscope biases, `[accel; gyro]` |
//! | [`measurement`] | [`ImuMeasurement`]: one timestamped specific-force and angular-rate sample |
//! | [`preintegration`] | [`PreintegratedImu`]: Forster's on-manifold preintegration with bias Jacobians, covariance and `predict` |
//! | [`between`] | [`preintegrate_between`]: preintegrate raw samples between two timestamps (interpolated ends) |
//! | [`factor`] | [`imu_residual`]: the 9-vector IMU factor residual `[r_R, r_v, r_p]` and its Jacobians |
//! | [`bias_walk`] | [`bias_random_walk_residual`]: `b_j − b_i` and its random-walk covariance |
//! | [`calibration`] | camera-to-IMU rotation (optionally with the gyro bias) from paired rotations, time offset between two scalar signals, gravity in the world from a still window |
//! | [`error`] | [`ImuError`] |
//!
//! Conventions: rotations act as `a_from_b`; poses are `world_from_imu`;
//! velocities are in the world frame; all pose Jacobians are w.r.t. the
//! workspace's right perturbation `T ⊞ δ = T · Se3::exp(δ)`, `δ = [ρ; φ]`.
//! Reference: C. Forster, L. Carlone, F. Dellaert, D. Scaramuzza, "On-Manifold
//! Preintegration for Real-Time Visual-Inertial Odometry", IEEE TRO 2017.
#![deny(missing_docs)]

pub mod between;
pub mod bias;
pub mod bias_walk;
pub mod calibration;
pub mod error;
pub mod factor;
pub mod measurement;
pub mod params;
pub mod preintegration;

pub use between::preintegrate_between;
pub use bias::ImuBias;
pub use bias_walk::{BiasRandomWalkResidual, bias_random_walk_residual};
pub use calibration::{
    AccelScaleConfig, AccelScaleEstimate, CameraImuRotationConfig, CameraImuRotationReport,
    GravityEstimate, GyroScaleConfig, GyroScaleEstimate, TimeOffset, TimeOffsetConfig,
    angular_speed_from_gyro, angular_speed_from_rotations, camera_imu_rotation,
    camera_imu_rotation_and_gyro_bias, camera_imu_rotation_axis_aligned, camera_imu_rotation_with,
    correct_accel_scale, correct_gyro_scale, estimate_accel_scale, estimate_gyro_scale,
    estimate_time_offset, estimate_time_offset_with, gravity_in_world_from_rest,
    significant_scale_error,
};
pub use error::ImuError;
pub use factor::{ImuFactorResidual, ImuResidual, imu_residual};
pub use measurement::ImuMeasurement;
pub use params::PreintegrationParams;
pub use preintegration::{Covariance9, PreintegratedImu};
