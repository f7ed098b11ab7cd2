//! Closed-form initial calibration from a registration-only trajectory:
//! the IMU-to-frames time offset and the joint-log clock offset (angular-speed
//! correlation), the hand-eye transform (`AX = XB`), the camera-IMU rotation
//! (gyro vs registration rotations) and gravity in the world frame.

use crate::joint_track::JointTrack;
use f2e_geom::{Se3, So3, Vec3};
use f2e_imu::{
    AccelScaleConfig, AccelScaleEstimate, CameraImuRotationConfig, GyroScaleConfig,
    GyroScaleEstimate, ImuBias, ImuError, ImuMeasurement, PreintegrationParams,
    angular_speed_from_gyro, angular_speed_from_rotations, camera_imu_rotation,
    camera_imu_rotation_axis_aligned, estimate_accel_scale, estimate_gyro_scale,
    estimate_time_offset, preintegrate_between,
};
use f2e_robot::hand_eye_ax_xb;

/// One calibration estimate and how much to trust it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OffsetEstimate {
    /// The offset, ns.
    pub offset_ns: i64,
    /// Correlation of the matched signals (near 1: reliable).
    pub correlation: f64,
}

/// IMU-to-frames offset: returns `d` such that an IMU sample stamped `t_imu`
/// happened at frame time `t_imu + d`. From the gyro's angular speed against
/// the registration trajectory's.
pub fn imu_time_offset(
    imu: &[ImuMeasurement],
    frame_times_ns: &[i64],
    world_from_camera: &[Se3],
    max_offset_s: f64,
) -> Option<OffsetEstimate> {
    let gyro = angular_speed_from_gyro(imu);
    let rotations: Vec<(i64, So3)> = frame_times_ns
        .iter()
        .zip(world_from_camera)
        .map(|(t, p)| (*t, p.rotation))
        .collect();
    let frames = angular_speed_from_rotations(&rotations).ok()?;
    let r = estimate_time_offset(&gyro, &frames, (max_offset_s * 1e9) as i64).ok()?;
    Some(OffsetEstimate {
        offset_ns: r.offset_ns,
        correlation: r.correlation,
    })
}

/// Joint-log clock offset `c` with `t_arm = t_frame + c`: the start-aligned
/// guess refined by correlating the arm's angular speed with `reference`
/// (angular speed on the frames' clock: the gyro, or the registration
/// trajectory).
pub fn joint_clock_offset(
    track: &JointTrack,
    joint_times_ns: &[i64],
    first_frame_ns: i64,
    reference: &[(i64, f64)],
    max_offset_s: f64,
) -> Option<OffsetEstimate> {
    let guess = joint_times_ns.first()? - first_frame_ns;
    let arm: Vec<(i64, So3)> = joint_times_ns
        .iter()
        .map(|&t| {
            (
                t - guess,
                track.base_from_flange(track.relative_s(t)).rotation,
            )
        })
        .collect();
    let arm_speed = angular_speed_from_rotations(&arm).ok()?;
    let r = estimate_time_offset(reference, &arm_speed, (max_offset_s * 1e9) as i64).ok()?;
    Some(OffsetEstimate {
        offset_ns: guess + r.offset_ns,
        correlation: r.correlation,
    })
}

/// Hand-eye `flange_from_camera` from arm poses and registration poses of the
/// same frames, using motions `step` frames apart.
pub fn hand_eye(base_from_flange: &[Se3], world_from_camera: &[Se3], step: usize) -> Option<Se3> {
    let mut motions = Vec::new();
    for i in 0..base_from_flange.len() {
        for s in [step, 2 * step] {
            let j = i + s;
            if j < base_from_flange.len() {
                motions.push((
                    base_from_flange[i].inverse() * base_from_flange[j],
                    world_from_camera[i].inverse() * world_from_camera[j],
                ));
            }
        }
    }
    hand_eye_ax_xb(&motions).ok().map(|r| r.flange_from_camera)
}

/// A sweep about one axis that maps further than this from every
/// axis-aligned camera-IMU mounting is not resolved by assuming one, rad
/// (5°; phones are mounted within a fraction of a degree).
const MAX_AXIS_ALIGNED_MISMATCH_RAD: f64 = 0.087;

/// The closed-form camera-IMU rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraImuRotation {
    /// `imu_from_camera`.
    pub rotation: So3,
    /// The sweep turned about one axis only and the rotation about it is
    /// the nearest axis-aligned mounting's, not a measurement.
    pub assumed_axis_aligned: bool,
}

/// `imu_from_camera` rotation from gyro-integrated rotations against
/// registration rotations `step` frames apart (IMU already on the frames' clock).
/// Where every pair turns about one axis, the rotation about it is taken
/// from the nearest axis-aligned mounting
/// ([`f2e_imu::camera_imu_rotation_axis_aligned`]).
pub fn imu_from_camera_rotation(
    imu: &[ImuMeasurement],
    frame_times_ns: &[i64],
    world_from_camera: &[Se3],
    step: usize,
    params: &PreintegrationParams,
) -> Option<CameraImuRotation> {
    let mut pairs = Vec::new();
    for i in (0..frame_times_ns.len()).step_by(1) {
        let j = i + step;
        if j >= frame_times_ns.len() {
            break;
        }
        let Ok(pim) = preintegrate_between(
            imu,
            frame_times_ns[i],
            frame_times_ns[j],
            params,
            &ImuBias::zero(),
        ) else {
            continue;
        };
        pairs.push((
            (world_from_camera[i].inverse() * world_from_camera[j]).rotation,
            pim.delta_rotation(),
        ));
    }
    match camera_imu_rotation(&pairs) {
        Ok((rotation, _)) => Some(CameraImuRotation {
            rotation,
            assumed_axis_aligned: false,
        }),
        Err(ImuError::Degenerate(_)) => camera_imu_rotation_axis_aligned(
            &pairs,
            &CameraImuRotationConfig::default(),
            MAX_AXIS_ALIGNED_MISMATCH_RAD,
        )
        .ok()
        .map(|rotation| CameraImuRotation {
            rotation,
            assumed_axis_aligned: true,
        }),
        Err(_) => None,
    }
}

/// The gyroscope's per-axis scale errors from `world_from_camera` (a
/// reference: the arm's poses or a registration-only graph) over frame
/// pairs `interval_s` apart (long enough that the reference's error is
/// small against the turn, short enough for many intervals), the gyro on
/// the frames' clock.
pub fn gyro_scale(
    imu: &[ImuMeasurement],
    frame_times_ns: &[i64],
    world_from_camera: &[Se3],
    imu_from_camera: &So3,
    params: &PreintegrationParams,
    interval_s: f64,
) -> Option<GyroScaleEstimate> {
    let n = frame_times_ns.len().min(world_from_camera.len());
    if n < 4 {
        return None;
    }
    let span_s = (frame_times_ns[n - 1] - frame_times_ns[0]) as f64 * 1e-9;
    let per_s = (n - 1) as f64 / span_s.max(1e-9);
    let step = ((interval_s * per_s).round() as usize).clamp(1, n - 1);
    // Intervals start a tenth of an interval apart (every frame costs a
    // preintegration each for little more: measured on a robot scan, a
    // quarter apart tripled the scale's sigma).
    let intervals: Vec<(i64, i64, So3)> = (0..n - step)
        .step_by((step / 10).max(1))
        .map(|i| {
            let j = i + step;
            let camera_i_from_j = (world_from_camera[i].inverse() * world_from_camera[j]).rotation;
            (
                frame_times_ns[i],
                frame_times_ns[j],
                *imu_from_camera * camera_i_from_j * imu_from_camera.inverse(),
            )
        })
        .collect();
    estimate_gyro_scale(imu, &intervals, params, &GyroScaleConfig::default()).ok()
}

/// The accelerometer's per-axis scale errors against `world_from_camera`
/// (the camera's positions; the lever arm from the camera to the IMU is
/// solved for with them), the IMU on the frames' clock.
pub fn accel_scale(
    imu: &[ImuMeasurement],
    frame_times_ns: &[i64],
    world_from_camera: &[Se3],
    imu_from_camera: &So3,
    gravity_mps2: f64,
) -> Option<AccelScaleEstimate> {
    let camera_from_imu = imu_from_camera.inverse();
    let poses: Vec<(i64, So3, Vec3)> = frame_times_ns
        .iter()
        .zip(world_from_camera)
        .map(|(t, p)| (*t, p.rotation * camera_from_imu, p.translation))
        .collect();
    estimate_accel_scale(imu, &poses, gravity_mps2, &AccelScaleConfig::default()).ok()
}

/// Gravity in the world frame: minus the time-average of the specific force
/// rotated into the world (the scan starts and ends nearly at rest, so the mean
/// acceleration is small), scaled to `gravity_mps2`.
pub fn gravity_in_world(
    imu: &[ImuMeasurement],
    frame_times_ns: &[i64],
    world_from_camera: &[Se3],
    imu_from_camera: &So3,
    gravity_mps2: f64,
) -> Option<Vec3> {
    let (first, last) = (*frame_times_ns.first()?, *frame_times_ns.last()?);
    let mut sum = Vec3::zeros();
    let mut n = 0usize;
    for s in imu
        .iter()
        .filter(|s| s.timestamp_ns >= first && s.timestamp_ns <= last)
    {
        let k = frame_times_ns
            .partition_point(|&t| t <= s.timestamp_ns)
            .clamp(1, frame_times_ns.len() - 1);
        let (ta, tb) = (frame_times_ns[k - 1], frame_times_ns[k]);
        let u = ((s.timestamp_ns - ta) as f64 / (tb - ta).max(1) as f64).clamp(0.0, 1.0);
        let r_wc = So3::interpolate(
            &world_from_camera[k - 1].rotation,
            &world_from_camera[k].rotation,
            u,
        );
        let r_wi = r_wc * imu_from_camera.inverse();
        sum += r_wi * s.accel_mps2;
        n += 1;
    }
    if n == 0 || sum.norm() < 1e-9 {
        return None;
    }
    Some(-sum.normalize() * gravity_mps2)
}
