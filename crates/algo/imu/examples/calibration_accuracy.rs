//! Time-offset accuracy (frames at 10 / 30 Hz vs a 100 Hz gyro) and the
//! integration error of Euler vs midpoint preintegration.
//!
//! `cargo run -p f2e_imu --release --example calibration_accuracy`

use f2e_geom::lie::so3_right_jacobian;
use f2e_geom::{So3, Vec3};
use f2e_imu::{
    ImuBias, ImuMeasurement, PreintegratedImu, PreintegrationParams, angular_speed_from_rotations,
    estimate_time_offset, preintegrate_between,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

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

fn main() {
    println!(
        "time offset: 30 s, gyro 100 Hz (noise 1.5e-3 rad/s), frames with 0.03° rotation noise, 50 random offsets in ±100 ms"
    );
    for rate in [10.0, 15.0, 30.0, 60.0] {
        let mut errors = Vec::new();
        let mut rng = ChaCha8Rng::seed_from_u64(rate as u64);
        for _ in 0..50 {
            let offset_s: f64 = rng.random_range(-0.1..0.1);
            let gyro_noise = Normal::new(0.0, 1.5e-3).expect("sigma");
            let reg = Normal::new(0.0, 0.03f64.to_radians()).expect("sigma");
            let gyro: Vec<(i64, f64)> = (0..3000)
                .map(|k| {
                    let t = k as f64 * 0.01;
                    let w = rotation_at(t).1 + Vec3::from_fn(|_, _| gyro_noise.sample(&mut rng));
                    ((t * 1e9) as i64, w.norm())
                })
                .collect();
            let frames: Vec<(i64, So3)> = (0..(28.0 * rate) as usize)
                .map(|k| {
                    let t = 0.5 + k as f64 / rate;
                    let noise = So3::exp(&Vec3::from_fn(|_, _| reg.sample(&mut rng)));
                    (
                        ((t + offset_s) * 1e9).round() as i64,
                        rotation_at(t).0 * noise,
                    )
                })
                .collect();
            let speed = angular_speed_from_rotations(&frames).expect("sorted");
            match estimate_time_offset(&gyro, &speed, 200_000_000) {
                Ok(est) => errors.push((est.offset_ns as f64 * 1e-9 - offset_s).abs() * 1e3),
                Err(e) => println!("  error: {e}"),
            }
        }
        errors.sort_by(f64::total_cmp);
        println!(
            "  frames {rate:>4} Hz: |error| mean {:.3} ms, median {:.3} ms, max {:.3} ms",
            errors.iter().sum::<f64>() / errors.len() as f64,
            errors[errors.len() / 2],
            errors[errors.len() - 1]
        );
    }

    println!(
        "\nrotation-only integration over 1.6 s of wobble (position needs the full scenario test):"
    );
    println!("  rate_hz  euler_rot_err_rad  midpoint_rot_err_rad");
    for rate in [50.0, 100.0, 200.0, 1000.0] {
        let dt = 1.0 / rate;
        let samples: Vec<ImuMeasurement> = (0..=(3.0 * rate) as i64)
            .map(|k| {
                let t = k as f64 * dt;
                ImuMeasurement::new(
                    (t * 1e9).round() as i64,
                    Vec3::new(0.0, 0.0, 9.81),
                    rotation_at(t).1,
                )
            })
            .collect();
        let params = PreintegrationParams::z_up(9.81);
        let (t0, t1) = (0.7, 2.3);
        let mid = preintegrate_between(
            &samples,
            (t0 * 1e9) as i64,
            (t1 * 1e9) as i64,
            &params,
            &ImuBias::zero(),
        )
        .expect("covered");
        let mut euler = PreintegratedImu::new(params, ImuBias::zero());
        for s in samples
            .iter()
            .filter(|s| s.timestamp_ns >= (t0 * 1e9) as i64 && s.timestamp_ns < (t1 * 1e9) as i64)
        {
            euler.integrate(&s.accel_mps2, &s.gyro_radps, dt);
        }
        let truth = rotation_at(t0).0.inverse() * rotation_at(t1).0;
        println!(
            "  {rate:>7} {:>18.3e} {:>21.3e}",
            (euler.delta_rotation().inverse() * truth).angle(),
            (mid.delta_rotation().inverse() * truth).angle()
        );
    }
}
