//! The IMU factor residual: zero at the truth, Jacobians against numeric
//! differences, and first-order bias-update correctness.

use f2e_geom::testing::assert_jacobian_numeric;
use f2e_geom::{Se3, So3, Vec3, Vec6};
use f2e_imu::{
    ImuBias, PreintegratedImu, PreintegrationParams, bias_random_walk_residual, imu_residual,
};
use nalgebra::{DMatrix, DVector};

/// A pim over 0.5 s of varying samples with a non-zero bias estimate.
fn pim() -> PreintegratedImu {
    let bias = ImuBias::new(Vec3::new(0.05, -0.03, 0.02), Vec3::new(0.01, -0.02, 0.015));
    let mut pim = PreintegratedImu::new(PreintegrationParams::z_up(9.81), bias);
    for k in 0..50 {
        let t = k as f64 * 0.01;
        let accel = Vec3::new(
            0.3 * (3.0 * t).sin(),
            -0.2 + 0.5 * t,
            9.7 + 0.1 * (5.0 * t).cos(),
        );
        let gyro = Vec3::new(0.4 * (2.0 * t).cos(), -0.3, 0.2 + 0.6 * t);
        pim.integrate(&accel, &gyro, 0.01);
    }
    pim
}

struct State {
    pose_i: Se3,
    vel_i: Vec3,
    pose_j: Se3,
    vel_j: Vec3,
    bias: ImuBias,
}

/// States near (not at) the prediction so that every residual is non-zero.
fn state(pim: &PreintegratedImu) -> State {
    let pose_i = Se3::new(So3::from_rpy(0.3, -0.2, 1.1), Vec3::new(0.5, -0.2, 1.0));
    let vel_i = Vec3::new(0.2, 0.1, -0.05);
    let bias = ImuBias::new(Vec3::new(0.06, -0.02, 0.01), Vec3::new(0.013, -0.025, 0.01));
    let (pose_j, vel_j) = pim.predict(&pose_i, &vel_i, &bias);
    let pose_j = pose_j * Se3::exp(&Vec6::new(0.01, -0.02, 0.015, 0.03, -0.02, 0.04));
    State {
        pose_i,
        vel_i,
        pose_j,
        vel_j: vel_j + Vec3::new(0.02, -0.01, 0.03),
        bias,
    }
}

fn residual_of(pim: &PreintegratedImu, s: &State) -> DVector<f64> {
    let r = imu_residual(pim, &s.pose_i, &s.vel_i, &s.pose_j, &s.vel_j, &s.bias).residual;
    DVector::from_column_slice(r.as_slice())
}

fn dyn_mat<const C: usize>(m: &nalgebra::SMatrix<f64, 9, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(9, C, m.as_slice())
}

#[test]
fn residual_vanishes_at_the_prediction() {
    let pim = pim();
    let pose_i = Se3::new(So3::from_rpy(0.3, -0.2, 1.1), Vec3::new(0.5, -0.2, 1.0));
    let vel_i = Vec3::new(0.2, 0.1, -0.05);
    for bias in [
        *pim.bias_hat(),
        ImuBias::new(Vec3::new(0.1, 0.0, 0.0), Vec3::new(0.0, 0.02, 0.0)),
    ] {
        let (pose_j, vel_j) = pim.predict(&pose_i, &vel_i, &bias);
        let r = imu_residual(&pim, &pose_i, &vel_i, &pose_j, &vel_j, &bias);
        assert!(r.residual.amax() < 1e-12, "{}", r.residual);
    }
}

#[test]
fn jacobians_match_numeric() {
    let pim = pim();
    let s = state(&pim);
    let r = imu_residual(&pim, &s.pose_i, &s.vel_i, &s.pose_j, &s.vel_j, &s.bias);
    assert!(r.residual.fixed_rows::<3>(0).norm() > 1e-3);
    let tol = 1e-6;
    let delta6 = |d: &DVector<f64>| Se3::exp(&Vec6::from_column_slice(d.as_slice()));
    let v3 = |d: &DVector<f64>| Vec3::from_column_slice(d.as_slice());

    let f = |d: &DVector<f64>| {
        residual_of(
            &pim,
            &State {
                pose_i: s.pose_i * delta6(d),
                ..state(&pim)
            },
        )
    };
    assert_jacobian_numeric(f, &DVector::zeros(6), &dyn_mat(&r.d_pose_i), tol);
    let f = |d: &DVector<f64>| {
        residual_of(
            &pim,
            &State {
                pose_j: s.pose_j * delta6(d),
                ..state(&pim)
            },
        )
    };
    assert_jacobian_numeric(f, &DVector::zeros(6), &dyn_mat(&r.d_pose_j), tol);
    let f = |d: &DVector<f64>| {
        residual_of(
            &pim,
            &State {
                vel_i: s.vel_i + v3(d),
                ..state(&pim)
            },
        )
    };
    assert_jacobian_numeric(f, &DVector::zeros(3), &dyn_mat(&r.d_vel_i), tol);
    let f = |d: &DVector<f64>| {
        residual_of(
            &pim,
            &State {
                vel_j: s.vel_j + v3(d),
                ..state(&pim)
            },
        )
    };
    assert_jacobian_numeric(f, &DVector::zeros(3), &dyn_mat(&r.d_vel_j), tol);
    let f = |d: &DVector<f64>| {
        let db = ImuBias::from_vector(&Vec6::from_column_slice(d.as_slice()));
        residual_of(
            &pim,
            &State {
                bias: s.bias + db,
                ..state(&pim)
            },
        )
    };
    assert_jacobian_numeric(f, &DVector::zeros(6), &dyn_mat(&r.d_bias_i), tol);
}

#[test]
fn jacobian_check_detects_a_wrong_block() {
    let pim = pim();
    let s = state(&pim);
    let mut r = imu_residual(&pim, &s.pose_i, &s.vel_i, &s.pose_j, &s.vel_j, &s.bias);
    r.d_pose_i[(3, 5)] += 0.05;
    let outcome = std::panic::catch_unwind(|| {
        let f = |d: &DVector<f64>| {
            let pose_i = s.pose_i * Se3::exp(&Vec6::from_column_slice(d.as_slice()));
            residual_of(
                &pim,
                &State {
                    pose_i,
                    ..state(&pim)
                },
            )
        };
        assert_jacobian_numeric(f, &DVector::zeros(6), &dyn_mat(&r.d_pose_i), 1e-6);
    });
    assert!(outcome.is_err());
}

#[test]
fn bias_jacobians_are_first_order_correct() {
    // Re-integrate the same samples with a changed bias estimate and compare
    // with the first-order correction: the error must shrink quadratically.
    let samples: Vec<(Vec3, Vec3)> = (0..100)
        .map(|k| {
            let t = k as f64 * 0.01;
            (
                Vec3::new(0.5 * t.sin(), 0.3, 9.81 + 0.2 * t),
                Vec3::new(0.3 * (2.0 * t).cos(), -0.5, 0.2),
            )
        })
        .collect();
    let integrate = |bias: ImuBias| {
        let mut pim = PreintegratedImu::new(PreintegrationParams::z_up(9.81), bias);
        for (a, g) in &samples {
            pim.integrate(a, g, 0.01);
        }
        pim
    };
    let base = integrate(ImuBias::zero());
    let direction = ImuBias::new(Vec3::new(0.2, -0.1, 0.15), Vec3::new(0.02, 0.03, -0.025));
    let mut errors = Vec::new();
    for scale in [1.0, 0.5, 0.25] {
        let bias = ImuBias::from_vector(&(direction.to_vector() * scale));
        let exact = integrate(bias);
        let (rot, vel, pos) = base.corrected(&bias);
        let e_rot = (rot.inverse() * exact.delta_rotation()).angle();
        let e_vel = (vel - exact.delta_velocity()).norm();
        let e_pos = (pos - exact.delta_position()).norm();
        // The uncorrected deltas are far worse.
        assert!(e_pos < 0.05 * (base.delta_position() - exact.delta_position()).norm());
        assert!(e_vel < 0.05 * (base.delta_velocity() - exact.delta_velocity()).norm());
        errors.push((e_rot, e_vel, e_pos));
    }
    for w in errors.windows(2) {
        // Halving δb should divide a second-order error by ≈ 4.
        assert!(
            w[1].0 < 0.3 * w[0].0 && w[1].1 < 0.3 * w[0].1 && w[1].2 < 0.3 * w[0].2,
            "{errors:?}"
        );
    }
}

#[test]
fn bias_random_walk_residual_and_covariance() {
    let params = PreintegrationParams::z_up(9.81);
    let bi = ImuBias::new(Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.01, 0.02, 0.03));
    let bj = ImuBias::new(Vec3::new(0.11, 0.19, 0.3), Vec3::new(0.01, 0.025, 0.03));
    let r = bias_random_walk_residual(&bi, &bj, 0.1, &params).expect("valid");
    assert!((r.residual - (bj - bi).to_vector()).amax() < 1e-15);
    assert!((r.covariance[(0, 0)] - params.accel_bias_random_walk.powi(2) * 0.1).abs() < 1e-20);
    assert!((r.covariance[(5, 5)] - params.gyro_bias_random_walk.powi(2) * 0.1).abs() < 1e-20);
    let f = |d: &DVector<f64>| {
        let b = bi + ImuBias::from_vector(&Vec6::from_column_slice(d.as_slice()));
        let res = bias_random_walk_residual(&b, &bj, 0.1, &params)
            .expect("valid")
            .residual;
        DVector::from_column_slice(res.as_slice())
    };
    let analytic = DMatrix::from_column_slice(6, 6, r.d_bias_i.as_slice());
    assert_jacobian_numeric(f, &DVector::zeros(6), &analytic, 1e-8);
    assert!(bias_random_walk_residual(&bi, &bj, 0.0, &params).is_err());
}

#[test]
fn invalid_samples_are_rejected_not_integrated() {
    let mut pim = PreintegratedImu::new(PreintegrationParams::z_down(9.81), ImuBias::zero());
    pim.integrate(&Vec3::new(f64::NAN, 0.0, 0.0), &Vec3::zeros(), 0.01);
    pim.integrate(&Vec3::zeros(), &Vec3::zeros(), -0.01);
    assert_eq!(pim.num_rejected_samples(), 2);
    assert_eq!(pim.num_samples(), 0);
    assert!(
        pim.try_integrate(&Vec3::zeros(), &Vec3::zeros(), 0.0)
            .is_err()
    );
    assert_eq!(pim.delta_t_s(), 0.0);
}
