//! The IMU factor drives an estimator: with known poses, Gauss-Newton on the
//! factor residuals recovers every frame velocity and the (constant) bias from
//! a zero start.

use f2e_geom::lie::so3_right_jacobian;
use f2e_geom::{Se3, So3, Vec3, Vec6};
use f2e_imu::{ImuBias, ImuMeasurement, PreintegrationParams, imu_residual, preintegrate_between};
use nalgebra::{DMatrix, DVector};

const G: f64 = 9.81;

fn phi(t: f64) -> (Vec3, Vec3) {
    (
        Vec3::new(
            0.3 * (1.1 * t).sin(),
            0.2 * (0.7 * t).cos(),
            0.5 * (0.9 * t).sin(),
        ),
        Vec3::new(
            0.33 * (1.1 * t).cos(),
            -0.14 * (0.7 * t).sin(),
            0.45 * (0.9 * t).cos(),
        ),
    )
}
fn world_from_imu(t: f64) -> Se3 {
    let p = Vec3::new(0.2 * (1.3 * t).sin(), 0.1 * (2.0 * t).cos(), 0.05 * t * t);
    Se3::new(So3::exp(&phi(t).0), p)
}
fn velocity(t: f64) -> Vec3 {
    Vec3::new(0.26 * (1.3 * t).cos(), -0.2 * (2.0 * t).sin(), 0.1 * t)
}
fn accel_in_world(t: f64) -> Vec3 {
    Vec3::new(-0.338 * (1.3 * t).sin(), -0.4 * (2.0 * t).cos(), 0.1)
}

#[test]
fn gauss_newton_recovers_velocities_and_bias() {
    let bias = ImuBias::new(Vec3::new(0.05, -0.03, 0.08), Vec3::new(0.01, -0.02, 0.015));
    let samples: Vec<ImuMeasurement> = (0..=800)
        .map(|k| {
            let t = k as f64 / 200.0;
            let (p, dp) = phi(t);
            let r = So3::exp(&p);
            let f = r.inverse() * (accel_in_world(t) - Vec3::new(0.0, 0.0, -G));
            ImuMeasurement::new(
                k * 5_000_000,
                f + bias.accel_mps2,
                so3_right_jacobian(&p) * dp + bias.gyro_radps,
            )
        })
        .collect();
    let params = PreintegrationParams::z_up(G);
    let frame_ns = 200_000_000i64;
    let n_frames = 16usize;
    let pims: Vec<_> = (0..n_frames - 1)
        .map(|k| {
            let t0 = 100_000_000 + k as i64 * frame_ns;
            preintegrate_between(&samples, t0, t0 + frame_ns, &params, &ImuBias::zero())
                .expect("covered")
        })
        .collect();
    let time = |k: usize| (100_000_000 + k as i64 * frame_ns) as f64 * 1e-9;
    let poses: Vec<Se3> = (0..n_frames).map(|k| world_from_imu(time(k))).collect();

    // Unknowns: velocities (3 per frame), then one bias (6).
    let n = 3 * n_frames + 6;
    let mut x = DVector::<f64>::zeros(n);
    for _ in 0..8 {
        let mut h = DMatrix::<f64>::zeros(n, n);
        let mut g = DVector::<f64>::zeros(n);
        let b = ImuBias::from_vector(&Vec6::from_column_slice(x.rows(3 * n_frames, 6).as_slice()));
        for (k, pim) in pims.iter().enumerate() {
            let vi = Vec3::from_column_slice(x.rows(3 * k, 3).as_slice());
            let vj = Vec3::from_column_slice(x.rows(3 * k + 3, 3).as_slice());
            let r = imu_residual(pim, &poses[k], &vi, &poses[k + 1], &vj, &b);
            let mut jac = DMatrix::<f64>::zeros(9, n);
            jac.view_mut((0, 3 * k), (9, 3)).copy_from(&r.d_vel_i);
            jac.view_mut((0, 3 * k + 3), (9, 3)).copy_from(&r.d_vel_j);
            jac.view_mut((0, 3 * n_frames), (9, 6))
                .copy_from(&r.d_bias_i);
            let res = DVector::from_column_slice(r.residual.as_slice());
            h += jac.transpose() * &jac;
            g += jac.transpose() * res;
        }
        let step = h.cholesky().expect("observable").solve(&(-g));
        x += &step;
        if step.amax() < 1e-12 {
            break;
        }
    }
    for k in 0..n_frames {
        let v = Vec3::from_column_slice(x.rows(3 * k, 3).as_slice());
        assert!(
            (v - velocity(time(k))).norm() < 1e-3,
            "frame {k}: {v} vs {}",
            velocity(time(k))
        );
    }
    let b = ImuBias::from_vector(&Vec6::from_column_slice(x.rows(3 * n_frames, 6).as_slice()));
    eprintln!(
        "bias errors: accel {:.2e} m/s², gyro {:.2e} rad/s; max velocity error {:.2e} m/s",
        (b.accel_mps2 - bias.accel_mps2).norm(),
        (b.gyro_radps - bias.gyro_radps).norm(),
        (0..n_frames)
            .map(
                |k| (Vec3::from_column_slice(x.rows(3 * k, 3).as_slice()) - velocity(time(k)))
                    .norm()
            )
            .fold(0.0, f64::max)
    );
    assert!(
        (b.accel_mps2 - bias.accel_mps2).norm() < 2e-3,
        "accel bias {}",
        b.accel_mps2
    );
    assert!(
        (b.gyro_radps - bias.gyro_radps).norm() < 1e-4,
        "gyro bias {}",
        b.gyro_radps
    );
}
