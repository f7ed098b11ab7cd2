//! The clock offset between `joints.txt` (the arm's clock) and the IMU, by
//! correlating the arm's angular speed (Ned forward kinematics) with the gyro.

use f2e_geom::{So3, Vec3};
use f2e_imu::{angular_speed_from_rotations, estimate_time_offset};
use f2e_robot::RobotModel;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// A smooth joint-space sweep around home, within the limits.
fn joints_at(t: f64) -> [f64; 6] {
    let home = RobotModel::home_rad();
    [
        home[0] + 0.6 * (0.31 * t).sin(),
        home[1] + 0.2 * (0.47 * t).sin(),
        home[2] + 0.25 * (0.23 * t).cos(),
        home[3] + 0.8 * (0.53 * t).sin(),
        home[4] + 0.4 * (0.71 * t).sin() - 0.3,
        home[5] + 1.0 * (0.37 * t).cos(),
    ]
}

/// Offsets of `(joints − imu)` clock recovered within 2 ms.
#[test]
fn joints_clock_offset_within_2ms() {
    let model = RobotModel::Ned;
    let flange_from_imu = So3::from_rpy(1.5, 0.2, -0.7);
    let imu_rotation = |t: f64| model.base_from_tool(&joints_at(t)).rotation * flange_from_imu;
    for (joint_rate_hz, offset_s, seed) in
        [(10.0, 0.8137, 1u64), (20.0, -1.2561, 2), (10.0, 0.0234, 3)]
    {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Gyro: body rate by central differences of the IMU rotation, 100 Hz, noisy.
        let noise = Normal::new(0.0, 1.5e-3).expect("sigma");
        let h = 1e-4;
        let gyro: Vec<(i64, f64)> = (0..4000)
            .map(|k| {
                let t = k as f64 * 0.01;
                let omega = (imu_rotation(t - h).inverse() * imu_rotation(t + h)).log() / (2.0 * h);
                let w = omega + Vec3::from_fn(|_, _| noise.sample(&mut rng));
                ((t * 1e9) as i64, w.norm())
            })
            .collect();
        // joints.txt: encoder noise 1e-3 rad, stamped on the arm clock (+offset).
        let enc = Normal::new(0.0, 1e-3).expect("sigma");
        let n = (35.0 * joint_rate_hz) as usize;
        let arm: Vec<(i64, So3)> = (0..n)
            .map(|k| {
                let t = 2.0 + k as f64 / joint_rate_hz;
                let mut q = joints_at(t);
                q.iter_mut().for_each(|x| *x += enc.sample(&mut rng));
                (
                    ((t + offset_s) * 1e9).round() as i64,
                    model.base_from_tool(&q).rotation,
                )
            })
            .collect();
        let arm_speed = angular_speed_from_rotations(&arm).expect("sorted");
        let est = estimate_time_offset(&gyro, &arm_speed, 2_000_000_000).expect("estimable");
        let err_ms = (est.offset_ns as f64 * 1e-9 - offset_s) * 1e3;
        assert!(
            err_ms.abs() < 2.0,
            "{joint_rate_hz} Hz offset {offset_s}: error {err_ms:.3} ms, {est:?}"
        );
        assert!(est.correlation > 0.9, "{est:?}");
    }
}
