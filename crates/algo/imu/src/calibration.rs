//! Self-calibration the real recordings need, since they ship none.
//!
//! * [`camera_imu_rotation`]: `imu_from_camera` from paired relative rotations
//!   (registration vs gyro), closed form with robust re-weighting;
//!   [`camera_imu_rotation_and_gyro_bias`] also estimates the gyro bias.
//! * [`estimate_time_offset`]: the delay between two scalar signals sampled at
//!   different rates (angular speed from the gyro vs from frames or the arm).
//! * [`gravity_in_world_from_rest`]: gravity's direction in the world (the
//!   first camera pose) from a still window.
//! * [`estimate_gyro_scale`]: per-axis gyroscope scale-factor errors (and a
//!   bias) from reference rotations over intervals; [`correct_gyro_scale`].
//! * [`estimate_accel_scale`]: per-axis accelerometer scale-factor errors
//!   from a reference trajectory; [`correct_accel_scale`].
//! * [`angular_speed_from_gyro`], [`angular_speed_from_rotations`]: the scalar
//!   signals to correlate.

mod accel_scale;
mod angular_speed;
mod camera_imu_rotation;
mod camera_imu_rotation_bias;
mod gravity;
mod gyro_scale;
mod time_offset;

pub use accel_scale::{
    AccelScaleConfig, AccelScaleEstimate, correct_accel_scale, estimate_accel_scale,
};
pub use angular_speed::{angular_speed_from_gyro, angular_speed_from_rotations};
pub use camera_imu_rotation::{
    CameraImuRotationConfig, CameraImuRotationReport, camera_imu_rotation,
    camera_imu_rotation_axis_aligned, camera_imu_rotation_with,
};
pub use camera_imu_rotation_bias::camera_imu_rotation_and_gyro_bias;
pub use gravity::{GravityEstimate, gravity_in_world_from_rest};
pub use gyro_scale::{
    GyroScaleConfig, GyroScaleEstimate, correct_gyro_scale, estimate_gyro_scale,
    significant_scale_error,
};
pub use time_offset::{
    TimeOffset, TimeOffsetConfig, estimate_time_offset, estimate_time_offset_with,
};
