//! Analytic trajectories (like gtsam's `Scenario`): noise-free preintegration
//! reproduces the true relative motion; the propagated covariance matches a
//! Monte Carlo estimate.

use f2e_geom::lie::so3_right_jacobian;
use f2e_geom::{Se3, So3, Vec3};
use f2e_imu::{
    ImuBias, ImuError, ImuMeasurement, PreintegratedImu, PreintegrationParams, preintegrate_between,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

const G: f64 = 9.81;

/// A smooth trajectory with analytic derivatives: rotation vector
/// `φ(t)` and position `p(t)` made of sinusoids, so
/// `ω_body = J_r(φ) φ'` and `a_world = p''`.
struct Wobble;

impl Wobble {
    fn phi(t: f64) -> (Vec3, Vec3) {
        let phi = Vec3::new(
            0.3 * (1.1 * t).sin(),
            0.2 * (0.7 * t).cos(),
            0.5 * (0.9 * t).sin(),
        );
        let dphi = Vec3::new(
            0.33 * (1.1 * t).cos(),
            -0.14 * (0.7 * t).sin(),
            0.45 * (0.9 * t).cos(),
        );
        (phi, dphi)
    }
    fn world_from_imu(t: f64) -> Se3 {
        let p = Vec3::new(0.2 * (1.3 * t).sin(), 0.1 * (2.0 * t).cos(), 0.05 * t * t);
        Se3::new(So3::exp(&Self::phi(t).0), p)
    }
    fn velocity(t: f64) -> Vec3 {
        Vec3::new(0.26 * (1.3 * t).cos(), -0.2 * (2.0 * t).sin(), 0.1 * t)
    }
    fn accel_in_world(t: f64) -> Vec3 {
        Vec3::new(-0.338 * (1.3 * t).sin(), -0.4 * (2.0 * t).cos(), 0.1)
    }
    /// An ideal (noise-free, bias `bias`) sample at `t`.
    fn sample(t: f64, bias: &ImuBias) -> ImuMeasurement {
        let (phi, dphi) = Self::phi(t);
        let omega = so3_right_jacobian(&phi) * dphi;
        let r = So3::exp(&phi);
        let gravity = Vec3::new(0.0, 0.0, -G);
        let specific_force = r.inverse() * (Self::accel_in_world(t) - gravity);
        ImuMeasurement::new(
            (t * 1e9).round() as i64,
            specific_force + bias.accel_mps2,
            omega + bias.gyro_radps,
        )
    }
}

fn samples(rate_hz: f64, t_end_s: f64, bias: &ImuBias) -> Vec<ImuMeasurement> {
    let n = (t_end_s * rate_hz).round() as usize;
    (0..=n)
        .map(|k| Wobble::sample(k as f64 / rate_hz, bias))
        .collect()
}

/// Pose and velocity errors of `predict` against the analytic state at `t1`.
fn prediction_error(rate_hz: f64, bias: &ImuBias) -> (f64, f64, f64) {
    let data = samples(rate_hz, 3.0, bias);
    let (t0, t1) = (0.7, 2.3);
    let pim = preintegrate_between(
        &data,
        (t0 * 1e9) as i64,
        (t1 * 1e9) as i64,
        &PreintegrationParams::z_up(G),
        bias,
    )
    .expect("covered");
    let (pose, vel) = pim.predict(&Wobble::world_from_imu(t0), &Wobble::velocity(t0), bias);
    let truth = Wobble::world_from_imu(t1);
    (
        (pose.rotation.inverse() * truth.rotation).angle(),
        (pose.translation - truth.translation).norm(),
        (vel - Wobble::velocity(t1)).norm(),
    )
}

#[test]
fn noise_free_preintegration_reproduces_the_trajectory() {
    let bias = ImuBias::new(Vec3::new(0.05, -0.1, 0.08), Vec3::new(0.01, 0.02, -0.015));
    let (rot, pos, vel) = prediction_error(1000.0, &bias);
    assert!(
        rot < 1e-6 && pos < 1e-6 && vel < 1e-6,
        "1 kHz: {rot:.2e} rad {pos:.2e} m {vel:.2e} m/s"
    );
    // Second-order convergence: 10x the rate, ~100x smaller error.
    let (rot100, pos100, vel100) = prediction_error(100.0, &bias);
    assert!(pos100 > 30.0 * pos && vel100 > 30.0 * vel && rot100 > 30.0 * rot);
    assert!(pos100 < 1e-4, "100 Hz position error {pos100:.2e} m");
}

#[test]
fn splitting_an_interval_composes() {
    let bias = ImuBias::zero();
    let data = samples(200.0, 3.0, &bias);
    let params = PreintegrationParams::z_up(G);
    let (t0, tm, t1) = (300_000_000, 1_234_567_891, 2_000_000_000);
    let whole = preintegrate_between(&data, t0, t1, &params, &bias).expect("covered");
    let first = preintegrate_between(&data, t0, tm, &params, &bias).expect("covered");
    let second = preintegrate_between(&data, tm, t1, &params, &bias).expect("covered");
    let start = Wobble::world_from_imu(0.3);
    let v0 = Wobble::velocity(0.3);
    let (pose_w, vel_w) = whole.predict(&start, &v0, &bias);
    let (pose_m, vel_m) = first.predict(&start, &v0, &bias);
    let (pose_s, vel_s) = second.predict(&pose_m, &vel_m, &bias);
    // Only the knot at tm differs (interpolated vs sample), a small effect.
    assert!((pose_w.translation - pose_s.translation).norm() < 1e-5);
    assert!((vel_w - vel_s).norm() < 1e-5);
    assert!((whole.delta_t_s() - first.delta_t_s() - second.delta_t_s()).abs() < 1e-12);
}

#[test]
fn between_rejects_bad_input() {
    let bias = ImuBias::zero();
    let params = PreintegrationParams::z_up(G);
    let data = samples(100.0, 1.0, &bias);
    assert!(matches!(
        preintegrate_between(&data, 500, 500, &params, &bias),
        Err(ImuError::EmptyInterval { .. })
    ));
    assert!(matches!(
        preintegrate_between(&data, -1, 500_000_000, &params, &bias),
        Err(ImuError::NotCovered { .. })
    ));
    assert!(matches!(
        preintegrate_between(&data, 0, 1_000_000_001, &params, &bias),
        Err(ImuError::NotCovered { .. })
    ));
    assert!(matches!(
        preintegrate_between(&[], 0, 1, &params, &bias),
        Err(ImuError::NotCovered { .. })
    ));
    let mut unsorted = data.clone();
    unsorted.swap(40, 41);
    assert!(matches!(
        preintegrate_between(&unsorted, 100_000_000, 900_000_000, &params, &bias),
        Err(ImuError::NotSorted { .. })
    ));
    let mut nan = data.clone();
    nan[50].gyro_radps.x = f64::NAN;
    assert!(matches!(
        preintegrate_between(&nan, 100_000_000, 900_000_000, &params, &bias),
        Err(ImuError::NonFinite(_))
    ));
    // Exactly on the first and last sample is fine.
    let pim = preintegrate_between(&data, 0, 1_000_000_000, &params, &bias).expect("covered");
    assert_eq!(pim.num_samples(), 100);
}

#[test]
fn covariance_matches_monte_carlo() {
    // 1 s at 100 Hz of the wobble, 2000 noisy runs with larger-than-default
    // noise; the error [δφ, δv, δp] of each run w.r.t. the noise-free
    // preintegration is sampled and its covariance compared with the propagated one.
    let mut params = PreintegrationParams::z_up(G);
    params.accel_noise_density = 0.02;
    params.gyro_noise_density = 0.002;
    let bias = ImuBias::zero();
    let rate_hz = 100.0;
    let dt = 1.0 / rate_hz;
    let clean: Vec<ImuMeasurement> = (0..100)
        .map(|k| Wobble::sample(k as f64 * dt, &bias))
        .collect();
    let integrate = |noise: &mut dyn FnMut() -> (Vec3, Vec3)| {
        let mut pim = PreintegratedImu::new(params.clone(), bias);
        for s in &clean {
            let (na, ng) = noise();
            pim.integrate(&(s.accel_mps2 + na), &(s.gyro_radps + ng), dt);
        }
        pim
    };
    let truth = integrate(&mut || (Vec3::zeros(), Vec3::zeros()));
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let sa = params.accel_noise_density / dt.sqrt();
    let sg = params.gyro_noise_density / dt.sqrt();
    let runs = 2000;
    let mut sample_cov = nalgebra::SMatrix::<f64, 9, 9>::zeros();
    let mut gauss = move || -> f64 { StandardNormal.sample(&mut rng) };
    for _ in 0..runs {
        let noisy = integrate(&mut || {
            (
                Vec3::new(gauss(), gauss(), gauss()) * sa,
                Vec3::new(gauss(), gauss(), gauss()) * sg,
            )
        });
        let mut e = nalgebra::SVector::<f64, 9>::zeros();
        e.fixed_rows_mut::<3>(0)
            .copy_from(&(truth.delta_rotation().inverse() * noisy.delta_rotation()).log());
        e.fixed_rows_mut::<3>(3)
            .copy_from(&(noisy.delta_velocity() - truth.delta_velocity()));
        e.fixed_rows_mut::<3>(6)
            .copy_from(&(noisy.delta_position() - truth.delta_position()));
        sample_cov += e * e.transpose();
    }
    sample_cov /= runs as f64;
    let cov = truth.covariance();
    // Variances agree to the Monte Carlo standard error (√(2/2000) ≈ 3 %).
    for k in 0..9 {
        let rel = (sample_cov[(k, k)] - cov[(k, k)]).abs() / cov[(k, k)];
        assert!(
            rel < 0.12,
            "variance {k}: sampled {:.4e} vs propagated {:.4e}",
            sample_cov[(k, k)],
            cov[(k, k)]
        );
    }
    // Correlations too (e.g. velocity-position, rotation-velocity).
    for (i, j) in [(3, 6), (4, 7), (5, 8), (0, 4), (1, 3)] {
        let rho_s = sample_cov[(i, j)] / (sample_cov[(i, i)] * sample_cov[(j, j)]).sqrt();
        let rho_p = cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt();
        assert!(
            (rho_s - rho_p).abs() < 0.08,
            "correlation ({i},{j}): sampled {rho_s:.3} vs {rho_p:.3}"
        );
    }
}
