//! Camera-IMU rotation and time-offset estimation on synthetic data with known
//! ground truth.

use f2e_geom::lie::so3_right_jacobian;
use f2e_geom::{So3, Vec3};
use f2e_imu::{
    ImuError, TimeOffsetConfig, angular_speed_from_rotations, camera_imu_rotation,
    estimate_time_offset, estimate_time_offset_with,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn random_rotation(rng: &mut ChaCha8Rng, max_angle_rad: f64) -> So3 {
    let axis = Vec3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    So3::from_axis_angle(&axis, rng.random_range(0.02..max_angle_rad))
}

fn noise_rotation(rng: &mut ChaCha8Rng, sigma_rad: f64) -> So3 {
    let n = Normal::new(0.0, sigma_rad).expect("sigma");
    So3::exp(&Vec3::new(n.sample(rng), n.sample(rng), n.sample(rng)))
}

fn known_imu_from_camera() -> So3 {
    So3::from_rpy(0.1, -3.0, 1.5)
}

#[test]
fn camera_imu_rotation_recovers_known_rotation_with_outliers() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let x = known_imu_from_camera();
    let sigma = 0.1f64.to_radians();
    let mut pairs: Vec<(So3, So3)> = (0..60)
        .map(|_| {
            let cam = random_rotation(&mut rng, 0.3);
            let imu = x * cam * x.inverse();
            (
                cam * noise_rotation(&mut rng, sigma),
                imu * noise_rotation(&mut rng, sigma),
            )
        })
        .collect();
    // 5 failed registrations.
    for k in [3, 17, 29, 41, 55] {
        pairs[k].0 = random_rotation(&mut rng, 0.5);
    }
    let (estimate, report) = camera_imu_rotation(&pairs).expect("well posed");
    let err_deg = (estimate.inverse() * x).angle().to_degrees();
    assert!(err_deg < 0.2, "error {err_deg}°");
    assert_eq!(report.num_pairs, 60);
    assert!(
        report.num_inliers >= 54 && report.num_inliers <= 55,
        "{report:?}"
    );
    assert!(report.max_residual_rad > 0.05);
    assert!(report.axis_spread_ratio > 0.3);
}

#[test]
fn camera_imu_rotation_is_exact_without_noise() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let x = known_imu_from_camera();
    let pairs: Vec<(So3, So3)> = (0..3)
        .map(|_| {
            let cam = random_rotation(&mut rng, 1.0);
            (cam, x * cam * x.inverse())
        })
        .collect();
    let (estimate, report) = camera_imu_rotation(&pairs).expect("well posed");
    assert!((estimate.inverse() * x).angle() < 1e-10);
    assert!(report.rms_residual_rad < 1e-10);
}

#[test]
fn camera_imu_rotation_errors_on_degenerate_input() {
    let x = known_imu_from_camera();
    let axis = Vec3::new(0.0, 0.6, 0.8);
    let parallel: Vec<(So3, So3)> = [0.1, 0.3, -0.2]
        .iter()
        .map(|&a| {
            let cam = So3::from_axis_angle(&axis, a);
            (cam, x * cam * x.inverse())
        })
        .collect();
    assert!(matches!(
        camera_imu_rotation(&parallel),
        Err(ImuError::Degenerate(_))
    ));
    let still = vec![(So3::identity(), So3::identity()); 10];
    assert!(matches!(
        camera_imu_rotation(&still),
        Err(ImuError::TooFew { .. })
    ));
}

/// A smooth, non-periodic rotation `φ(t)` with its body rate `J_r(φ) φ'`.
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

/// A scalar signal `(timestamp_ns, value)`.
type Signal = Vec<(i64, f64)>;

/// Gyro angular speed at 100 Hz (IMU clock) and frame angular speed at
/// `frame_rate_hz` from noisy frame rotations stamped `offset_s` late.
fn speed_signals(frame_rate_hz: f64, offset_s: f64, seed: u64) -> (Signal, Signal) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let gyro_noise = Normal::new(0.0, 1.5e-3).expect("sigma");
    let gyro: Vec<(i64, f64)> = (0..3000)
        .map(|k| {
            let t = k as f64 * 0.01;
            let w = rotation_at(t).1 + Vec3::from_fn(|_, _| gyro_noise.sample(&mut rng));
            ((t * 1e9) as i64, w.norm())
        })
        .collect();
    let n_frames = (28.0 * frame_rate_hz) as usize;
    let frames: Vec<(i64, So3)> = (0..n_frames)
        .map(|k| {
            let t_true = 0.5 + k as f64 / frame_rate_hz;
            let r = rotation_at(t_true).0 * noise_rotation(&mut rng, 0.03f64.to_radians());
            (((t_true + offset_s) * 1e9).round() as i64, r)
        })
        .collect();
    (gyro, angular_speed_from_rotations(&frames).expect("sorted"))
}

#[test]
fn time_offset_recovered_within_2ms_at_10_and_30_hz() {
    for (rate, offset_s, seed) in [
        (10.0, 0.0373, 1),
        (10.0, -0.0129, 2),
        (30.0, 0.0481, 3),
        (30.0, -0.0215, 4),
    ] {
        let (gyro, frames) = speed_signals(rate, offset_s, seed);
        let est = estimate_time_offset(&gyro, &frames, 200_000_000).expect("estimable");
        let err_ms = (est.offset_ns as f64 * 1e-9 - offset_s) * 1e3;
        assert!(
            err_ms.abs() < 2.0,
            "{rate} Hz, offset {offset_s}: error {err_ms:.3} ms ({est:?})"
        );
        assert!(est.correlation > 0.9, "{est:?}");
        assert!(!est.at_search_boundary);
    }
}

#[test]
fn time_offset_sign_convention() {
    // b(t) = a(t - d): b is a copy of a delayed by d = +30 ms.
    let f = |t: f64| (2.0 * t).sin() + 0.5 * (5.3 * t).cos();
    let a: Vec<(i64, f64)> = (0..1000)
        .map(|k| (k * 10_000_000, f(k as f64 * 0.01)))
        .collect();
    let b: Vec<(i64, f64)> = (0..330)
        .map(|k| (k * 30_000_000, f(k as f64 * 0.03 - 0.03)))
        .collect();
    let est = estimate_time_offset(&a, &b, 100_000_000).expect("estimable");
    assert!((est.offset_ns - 30_000_000).abs() < 500_000, "{est:?}");
    // Swapping the signals flips the sign.
    let back = estimate_time_offset(&b, &a, 100_000_000).expect("estimable");
    assert!((back.offset_ns + 30_000_000).abs() < 500_000, "{back:?}");
}

#[test]
fn time_offset_large_search_range_and_boundary_flag() {
    let f = |t: f64| (0.7 * t).sin() + (1.9 * t).sin() * 0.6 + (4.1 * t).cos() * 0.3;
    let a: Vec<(i64, f64)> = (0..6000)
        .map(|k| (k * 10_000_000, f(k as f64 * 0.01)))
        .collect();
    let b: Vec<(i64, f64)> = (0..400)
        .map(|k| (k * 100_000_000, f(k as f64 * 0.1 - 2.345)))
        .collect();
    let est = estimate_time_offset(&a, &b, 5_000_000_000).expect("estimable");
    assert!((est.offset_ns - 2_345_000_000).abs() < 2_000_000, "{est:?}");
    let clipped = estimate_time_offset(&a, &b, 1_000_000_000).expect("estimable");
    assert!(clipped.at_search_boundary, "{clipped:?}");
}

#[test]
fn time_offset_rejects_bad_input() {
    let a: Vec<(i64, f64)> = (0..100)
        .map(|k| (k * 1_000_000, (k as f64 * 0.1).sin()))
        .collect();
    assert!(matches!(
        estimate_time_offset(&a[..3], &a, 10),
        Err(ImuError::TooFew { .. })
    ));
    assert!(matches!(
        estimate_time_offset(&a, &a, 0),
        Err(ImuError::InvalidParameter(_))
    ));
    let mut unsorted = a.clone();
    unsorted.swap(10, 11);
    assert!(matches!(
        estimate_time_offset(&unsorted, &a, 10_000_000),
        Err(ImuError::NotSorted { .. })
    ));
    let flat: Vec<(i64, f64)> = (0..100).map(|k| (k * 1_000_000, 1.0)).collect();
    assert!(matches!(
        estimate_time_offset(&flat, &a, 10_000_000),
        Err(ImuError::Degenerate(_))
    ));
    let far: Vec<(i64, f64)> = a.iter().map(|&(t, v)| (t + 10_000_000_000, v)).collect();
    assert!(matches!(
        estimate_time_offset(&a, &far, 10_000_000),
        Err(ImuError::Degenerate(_))
    ));
    let config = TimeOffsetConfig {
        resample_step_ns: Some(0),
        ..TimeOffsetConfig::default()
    };
    assert!(estimate_time_offset_with(&a, &a, 10_000_000, &config).is_err());
}

#[test]
fn time_offset_survives_failed_registrations() {
    // 3 % of the frame rotations are garbage (failed registrations): each
    // makes two spikes in the frame angular speed.
    let (gyro, mut frames) = speed_signals(10.0, 0.0437, 11);
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for frame in frames.iter_mut() {
        if rng.random_bool(0.03) {
            frame.1 += rng.random_range(2.0..6.0);
        }
    }
    let est = estimate_time_offset(&gyro, &frames, 200_000_000).expect("estimable");
    let err_ms = (est.offset_ns as f64 * 1e-9 - 0.0437) * 1e3;
    assert!(err_ms.abs() < 2.0, "error {err_ms:.3} ms ({est:?})");
    let plain = TimeOffsetConfig {
        hampel_threshold: None,
        ..TimeOffsetConfig::default()
    };
    let raw = estimate_time_offset_with(&gyro, &frames, 200_000_000, &plain).expect("estimable");
    eprintln!(
        "with spikes: de-spiked error {err_ms:.3} ms (corr {:.3}), raw error {:.3} ms (corr {:.3})",
        est.correlation,
        (raw.offset_ns as f64 * 1e-9 - 0.0437) * 1e3,
        raw.correlation
    );
    // The spikes halve the raw correlation; de-spiking restores it.
    assert!(
        est.correlation > 0.95 && raw.correlation < 0.7,
        "{est:?} {raw:?}"
    );
}

#[test]
fn hampel_leaves_clean_signals_alone() {
    let (gyro, frames) = speed_signals(10.0, 0.0437, 11);
    let plain = TimeOffsetConfig {
        hampel_threshold: None,
        ..TimeOffsetConfig::default()
    };
    let with = estimate_time_offset(&gyro, &frames, 200_000_000).expect("estimable");
    let without =
        estimate_time_offset_with(&gyro, &frames, 200_000_000, &plain).expect("estimable");
    assert_eq!(with.offset_ns, without.offset_ns);
    assert!((with.correlation - without.correlation).abs() < 1e-3);
}
