//! End to end: camera-IMU rotation (with gyro bias) from preintegrated noisy,
//! biased gyro data and noisy frame rotations at 10 and 30 Hz.

use f2e_geom::lie::so3_right_jacobian;
use f2e_geom::{So3, Vec3};
use f2e_imu::{
    CameraImuRotationConfig, ImuBias, ImuMeasurement, PreintegratedImu, PreintegrationParams,
    camera_imu_rotation, camera_imu_rotation_and_gyro_bias, preintegrate_between,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// `world_from_imu` rotation and body rate of a smooth, non-periodic wobble.
fn rotation_at(t: f64) -> (So3, Vec3) {
    let phi = Vec3::new(
        0.4 * (1.3 * t).sin() + 0.2 * (3.1 * t).sin(),
        0.3 * (0.9 * t).cos() + 0.1 * (4.3 * t).sin(),
        0.6 * (0.5 * t).sin(),
    );
    let dphi = Vec3::new(
        0.52 * (1.3 * t).cos() + 0.62 * (3.1 * t).cos(),
        -0.27 * (0.9 * t).sin() + 0.43 * (4.3 * t).cos(),
        0.3 * (0.5 * t).cos(),
    );
    (So3::exp(&phi), so3_right_jacobian(&phi) * dphi)
}

struct Outcome {
    plain_error_deg: f64,
    joint_error_deg: f64,
    bias_error_radps: f64,
}

/// Frames at `frame_rate_hz` with registration noise `reg_noise_deg` per axis;
/// pairs join frame k and k + `stride`.
fn run(frame_rate_hz: f64, reg_noise_deg: f64, stride: i64, seed: u64) -> Outcome {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let imu_from_camera = So3::from_rpy(0.05, 3.1, -1.57);
    let gyro_bias = Vec3::new(0.008, -0.012, 0.005);
    let gyro_noise = Normal::new(0.0, 1.5e-4 / 0.01f64.sqrt()).expect("sigma");
    let samples: Vec<ImuMeasurement> = (0..2000)
        .map(|k| {
            let t = k as f64 * 0.01;
            let noise = Vec3::from_fn(|_, _| gyro_noise.sample(&mut rng));
            let omega = rotation_at(t).1 + gyro_bias + noise;
            ImuMeasurement::new(k * 10_000_000, Vec3::new(0.0, 0.0, 9.81), omega)
        })
        .collect();
    let reg_noise = Normal::new(0.0, reg_noise_deg.to_radians().max(1e-300)).expect("sigma");
    let params = PreintegrationParams::z_up(9.81);
    let n_frames = (18.0 * frame_rate_hz) as i64;
    let frame_ns = (1e9 / frame_rate_hz).round() as i64;
    let mut pims: Vec<(So3, PreintegratedImu)> = Vec::new();
    for f in 0..n_frames - stride {
        let (t0, t1) = (
            500_000_000 + f * frame_ns,
            500_000_000 + (f + stride) * frame_ns,
        );
        let r0 = rotation_at(t0 as f64 * 1e-9).0;
        let r1 = rotation_at(t1 as f64 * 1e-9).0;
        let noise = So3::exp(&Vec3::from_fn(|_, _| reg_noise.sample(&mut rng)));
        let camera_i_from_camera_j =
            imu_from_camera.inverse() * r0.inverse() * r1 * imu_from_camera * noise;
        let pim =
            preintegrate_between(&samples, t0, t1, &params, &ImuBias::zero()).expect("covered");
        pims.push((camera_i_from_camera_j, pim));
    }
    let plain_pairs: Vec<(So3, So3)> = pims.iter().map(|(c, p)| (*c, p.delta_rotation())).collect();
    let (plain, _) = camera_imu_rotation(&plain_pairs).expect("well posed");
    let refs: Vec<(So3, &PreintegratedImu)> = pims.iter().map(|(c, p)| (*c, p)).collect();
    let (joint, bias, report) =
        camera_imu_rotation_and_gyro_bias(&refs, &CameraImuRotationConfig::default())
            .expect("well posed");
    assert!(
        report.num_inliers as f64 > 0.95 * report.num_used as f64,
        "{report:?}"
    );
    Outcome {
        plain_error_deg: (plain.inverse() * imu_from_camera).angle().to_degrees(),
        joint_error_deg: (joint.inverse() * imu_from_camera).angle().to_degrees(),
        bias_error_radps: (bias - gyro_bias).norm(),
    }
}

#[test]
fn camera_imu_rotation_and_bias_meet_targets_at_10_and_30_hz() {
    // At 30 Hz consecutive frames rotate little, so pair frame k with k + 3
    // (the same 0.1 s span as at 10 Hz).
    for (rate, stride, seed) in [(10.0, 1, 1), (30.0, 3, 2), (10.0, 1, 4), (30.0, 3, 5)] {
        let o = run(rate, 0.03, stride, seed);
        assert!(
            o.joint_error_deg < 0.2,
            "{rate} Hz: rotation error {:.4}°",
            o.joint_error_deg
        );
        assert!(
            o.bias_error_radps < 1e-3,
            "{rate} Hz: bias error {:.2e} rad/s",
            o.bias_error_radps
        );
        eprintln!(
            "{rate} Hz stride {stride}: plain {:.4}°, joint {:.4}°, bias error {:.2e} rad/s",
            o.plain_error_deg, o.joint_error_deg, o.bias_error_radps
        );
    }
}

#[test]
fn no_systematic_error_without_registration_noise() {
    let o = run(10.0, 0.0, 1, 7);
    eprintln!(
        "noise-free: plain {:.5}°, joint {:.5}°, bias error {:.2e}",
        o.plain_error_deg, o.joint_error_deg, o.bias_error_radps
    );
    assert!(o.joint_error_deg < 0.01, "{:.5}°", o.joint_error_deg);
    assert!(o.bias_error_radps < 1e-4, "{:.2e}", o.bias_error_radps);
    // Ignoring the 0.015 rad/s bias costs ~0.1°.
    assert!(
        o.plain_error_deg > 10.0 * o.joint_error_deg,
        "plain {:.5}°",
        o.plain_error_deg
    );
}
