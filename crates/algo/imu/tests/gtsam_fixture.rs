//! Cross-check against the fixture produced by
//! `tests/fixtures/gtsam_crosscheck.py` (time-varying samples, bias, noise,
//! integration covariance, predictions with a changed bias): GTSAM 4.3 and an
//! independent numpy implementation of Forster's recursion.
//!
//! With time-varying inputs GTSAM's tangent-space scheme and Forster's
//! on-manifold scheme differ by their (first-order) discretisation errors:
//! ~4e-6 at 200 Hz here, halving with the step. Against numpy-Forster we
//! require 1e-12; against GTSAM we require the difference to be that small and
//! to halve with the step (the constant-input vector in `gtsam_vector.rs`
//! matches GTSAM to 1e-9).

use f2e_geom::{Mat3, Se3, So3, Vec3};
use f2e_imu::{ImuBias, PreintegratedImu, PreintegrationParams};
use serde::Deserialize;

#[derive(Deserialize)]
struct Sample {
    accel: [f64; 3],
    gyro: [f64; 3],
}

#[derive(Deserialize)]
struct Prediction {
    accel_bias: [f64; 3],
    gyro_bias: [f64; 3],
    rotation: [[f64; 3]; 3],
    position: [f64; 3],
    velocity: [f64; 3],
}

#[derive(Deserialize)]
struct Fixture {
    gravity_mps2: f64,
    accel_noise_density: f64,
    gyro_noise_density: f64,
    integration_sigma: f64,
    dt_s: f64,
    accel_bias_hat: [f64; 3],
    gyro_bias_hat: [f64; 3],
    samples: Vec<Sample>,
    delta_t_s: f64,
    delta_rotation: [[f64; 3]; 3],
    delta_position: [f64; 3],
    delta_velocity: [f64; 3],
    covariance_rot_pos_vel: Vec<Vec<f64>>,
    pose_i_rotation: [[f64; 3]; 3],
    pose_i_position: [f64; 3],
    velocity_i: [f64; 3],
    predictions: Vec<Prediction>,
    forster_numpy: ForsterNumpy,
    half_step_gtsam_delta_position: [f64; 3],
    half_step_gtsam_delta_velocity: [f64; 3],
}

#[derive(Deserialize)]
struct ForsterNumpy {
    delta_rotation: [[f64; 3]; 3],
    delta_velocity: [f64; 3],
    delta_position: [f64; 3],
    covariance_rot_vel_pos: Vec<Vec<f64>>,
    d_rotation_d_gyro_bias: [[f64; 3]; 3],
    d_velocity_d_accel_bias: [[f64; 3]; 3],
    d_velocity_d_gyro_bias: [[f64; 3]; 3],
    d_position_d_accel_bias: [[f64; 3]; 3],
    d_position_d_gyro_bias: [[f64; 3]; 3],
}

fn load() -> Fixture {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/gtsam_crosscheck.json"
    );
    let text = std::fs::read_to_string(path).expect("fixture present");
    serde_json::from_str(&text).expect("fixture parses")
}

fn mat(rows: &[[f64; 3]; 3]) -> Mat3 {
    Mat3::from_fn(|i, j| rows[i][j])
}

fn integrate(fx: &Fixture) -> PreintegratedImu {
    integrate_with_step(fx, 1)
}

/// Integrates the fixture's signal with `dt_s / subdivide` steps (the script's
/// `sample(k)` formula re-evaluated at fractional k).
fn integrate_with_step(fx: &Fixture, subdivide: usize) -> PreintegratedImu {
    let mut params = PreintegrationParams::z_up(fx.gravity_mps2);
    params.accel_noise_density = fx.accel_noise_density;
    params.gyro_noise_density = fx.gyro_noise_density;
    params.integration_sigma = fx.integration_sigma;
    let bias = ImuBias::new(Vec3::from(fx.accel_bias_hat), Vec3::from(fx.gyro_bias_hat));
    let mut pim = PreintegratedImu::new(params, bias);
    if subdivide == 1 {
        for s in &fx.samples {
            pim.integrate(&Vec3::from(s.accel), &Vec3::from(s.gyro), fx.dt_s);
        }
        return pim;
    }
    let dt = fx.dt_s / subdivide as f64;
    for k in 0..fx.samples.len() * subdivide {
        let t = k as f64 * dt;
        let accel = Vec3::new(
            0.4 * (3.0 * t).sin(),
            -0.3 + 0.6 * t,
            9.6 + 0.2 * (5.0 * t).cos(),
        );
        let gyro = Vec3::new(0.5 * (2.0 * t).cos(), -0.4 + 0.3 * t, 0.3 * (4.0 * t).sin());
        pim.integrate(&accel, &gyro, dt);
    }
    pim
}

#[test]
fn everything_matches_numpy_forster_to_1e12() {
    let fx = load();
    let pim = integrate(&fx);
    let f = &fx.forster_numpy;
    assert!((pim.delta_rotation().matrix() - mat(&f.delta_rotation)).amax() < 1e-12);
    assert!((pim.delta_velocity() - Vec3::from(f.delta_velocity)).amax() < 1e-12);
    assert!((pim.delta_position() - Vec3::from(f.delta_position)).amax() < 1e-12);
    let cov = pim.covariance();
    for (i, row) in f.covariance_rot_vel_pos.iter().enumerate() {
        for (j, &want) in row.iter().enumerate() {
            assert!(
                (cov[(i, j)] - want).abs() < 1e-15,
                "cov[{i},{j}] {} vs {want}",
                cov[(i, j)]
            );
        }
    }
    let pairs = [
        (pim.d_rotation_d_gyro_bias(), &f.d_rotation_d_gyro_bias),
        (pim.d_velocity_d_accel_bias(), &f.d_velocity_d_accel_bias),
        (pim.d_velocity_d_gyro_bias(), &f.d_velocity_d_gyro_bias),
        (pim.d_position_d_accel_bias(), &f.d_position_d_accel_bias),
        (pim.d_position_d_gyro_bias(), &f.d_position_d_gyro_bias),
    ];
    for (k, (ours, theirs)) in pairs.iter().enumerate() {
        assert!((ours - mat(theirs)).amax() < 1e-12, "bias Jacobian {k}");
    }
}

#[test]
fn scheme_difference_to_gtsam_halves_with_the_step() {
    let fx = load();
    let full = integrate(&fx);
    let half = integrate_with_step(&fx, 2);
    let d_full = (full.delta_velocity() - Vec3::from(fx.delta_velocity)).norm();
    let d_half = (half.delta_velocity() - Vec3::from(fx.half_step_gtsam_delta_velocity)).norm();
    let p_full = (full.delta_position() - Vec3::from(fx.delta_position)).norm();
    let p_half = (half.delta_position() - Vec3::from(fx.half_step_gtsam_delta_position)).norm();
    assert!(d_full < 1e-5 && p_full < 2e-6, "{d_full:.2e} {p_full:.2e}");
    let (rv, rp) = (d_half / d_full, p_half / p_full);
    assert!(
        (0.4..0.6).contains(&rv) && (0.4..0.6).contains(&rp),
        "ratios {rv:.3} {rp:.3}"
    );
}

#[test]
fn deltas_match_gtsam_fixture_to_the_scheme_difference() {
    let fx = load();
    let pim = integrate(&fx);
    assert!((pim.delta_t_s() - fx.delta_t_s).abs() < 1e-12);
    assert!((pim.delta_rotation().matrix() - mat(&fx.delta_rotation)).amax() < 5e-6);
    assert!((pim.delta_position() - Vec3::from(fx.delta_position)).amax() < 2e-6);
    assert!((pim.delta_velocity() - Vec3::from(fx.delta_velocity)).amax() < 1e-5);
}

#[test]
fn covariance_matches_gtsam_fixture() {
    let fx = load();
    let cov = integrate(&fx).covariance();
    // GTSAM [rot, pos, vel] -> ours [rot, vel, pos].
    let ours_index = |g: usize| match g / 3 {
        0 => g,
        1 => g + 3,
        _ => g - 3,
    };
    let gt = &fx.covariance_rot_pos_vel;
    // Translational blocks (pos/vel, incl. cross terms) to 1e-4 of the block scale.
    let mut worst_trans: f64 = 0.0;
    let mut worst_rot: f64 = 0.0;
    let scale_trans = (3..9).map(|g| gt[g][g]).fold(0.0, f64::max);
    let scale_rot = (0..3).map(|g| gt[g][g]).fold(0.0, f64::max);
    for (gi, row) in gt.iter().enumerate() {
        for (gj, &want) in row.iter().enumerate() {
            let got = cov[(ours_index(gi), ours_index(gj))];
            if gi >= 3 && gj >= 3 {
                worst_trans = worst_trans.max((got - want).abs() / scale_trans);
            } else if gi < 3 && gj < 3 {
                worst_rot = worst_rot.max((got - want).abs() / scale_rot);
            }
        }
    }
    assert!(
        worst_trans < 1e-4,
        "pos/vel covariance differs by {worst_trans:.2e} of its scale"
    );
    // Rotation: tangent-space vs on-manifold parametrisation differ ~1 %.
    assert!(
        worst_rot < 0.03,
        "rotation covariance differs by {worst_rot:.2e} of its scale"
    );
}

#[test]
fn predictions_match_gtsam_fixture() {
    let fx = load();
    let pim = integrate(&fx);
    let rotation = So3::from_matrix(&mat(&fx.pose_i_rotation)).expect("rotation");
    let pose_i = Se3::new(rotation, Vec3::from(fx.pose_i_position));
    for (k, p) in fx.predictions.iter().enumerate() {
        let bias = ImuBias::new(Vec3::from(p.accel_bias), Vec3::from(p.gyro_bias));
        let (pose_j, vel_j) = pim.predict(&pose_i, &Vec3::from(fx.velocity_i), &bias);
        // The scheme difference (above) dominates; the bias correction is first
        // order in both, and the changed bias must not widen the gap.
        let tol = 1e-5;
        let rot_err = (pose_j.rotation.matrix() - mat(&p.rotation)).amax();
        let pos_err = (pose_j.translation - Vec3::from(p.position)).amax();
        let vel_err = (vel_j - Vec3::from(p.velocity)).amax();
        assert!(
            rot_err < tol && pos_err < tol && vel_err < tol,
            "prediction {k}: {rot_err:.2e} {pos_err:.2e} {vel_err:.2e}"
        );
    }
}

#[test]
fn bias_correction_effect_matches_gtsam() {
    // The change of the prediction caused by the bias change, ours vs GTSAM's:
    // this isolates the bias Jacobians from the scheme offset.
    let fx = load();
    let pim = integrate(&fx);
    let rotation = So3::from_matrix(&mat(&fx.pose_i_rotation)).expect("rotation");
    let pose_i = Se3::new(rotation, Vec3::from(fx.pose_i_position));
    let predict = |p: &Prediction| {
        let bias = ImuBias::new(Vec3::from(p.accel_bias), Vec3::from(p.gyro_bias));
        pim.predict(&pose_i, &Vec3::from(fx.velocity_i), &bias)
    };
    let (pose0, vel0) = predict(&fx.predictions[0]);
    let (pose1, vel1) = predict(&fx.predictions[1]);
    let ours_dp = pose1.translation - pose0.translation;
    let ours_dv = vel1 - vel0;
    let gt_dp = Vec3::from(fx.predictions[1].position) - Vec3::from(fx.predictions[0].position);
    let gt_dv = Vec3::from(fx.predictions[1].velocity) - Vec3::from(fx.predictions[0].velocity);
    assert!(gt_dv.norm() > 1e-4, "the bias change must matter: {gt_dv}");
    assert!(
        (ours_dp - gt_dp).norm() < 1e-3 * gt_dp.norm(),
        "{ours_dp} vs {gt_dp}"
    );
    assert!(
        (ours_dv - gt_dv).norm() < 1e-3 * gt_dv.norm(),
        "{ours_dv} vs {gt_dv}"
    );
}
