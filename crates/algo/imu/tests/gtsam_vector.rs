//! The GTSAM 4.3 cross-check vector of domain-facts §4.

use f2e_geom::{Se3, Vec3};
use f2e_imu::{ImuBias, PreintegratedImu, PreintegrationParams};

fn cross_check_pim() -> PreintegratedImu {
    let mut params = PreintegrationParams::z_up(9.81);
    params.accel_noise_density = 0.01;
    params.gyro_noise_density = 0.001;
    params.integration_sigma = 0.0;
    let bias = ImuBias::new(
        Vec3::new(0.01, -0.02, 0.03),
        Vec3::new(0.001, 0.002, -0.003),
    );
    let mut pim = PreintegratedImu::new(params, bias);
    for _ in 0..100 {
        pim.integrate(
            &Vec3::new(0.1, 0.2, 10.11),
            &Vec3::new(0.1, -0.2, 0.3),
            0.01,
        );
    }
    pim
}

#[test]
fn deltas_match_gtsam_to_1e9() {
    let pim = cross_check_pim();
    assert!((pim.delta_t_s() - 1.0).abs() < 1e-12);
    let r = pim.delta_rotation().matrix();
    let want_r = [
        [0.934476688, -0.305740027, -0.182418078],
        [0.285978236, 0.94979509, -0.126908373],
        [0.212060764, 0.066425316, 0.974996364],
    ];
    for (i, row) in want_r.iter().enumerate() {
        for (j, &w) in row.iter().enumerate() {
            assert!(
                (r[(i, j)] - w).abs() < 1e-9,
                "R[{i},{j}] = {} vs {w}",
                r[(i, j)]
            );
        }
    }
    let want_p = Vec3::new(-0.286177236, -0.074297931, 5.025341137);
    let want_v = Vec3::new(-0.892093702, -0.359367913, 10.014636826);
    assert!(
        (pim.delta_position() - want_p).amax() < 1e-9,
        "{}",
        pim.delta_position()
    );
    assert!(
        (pim.delta_velocity() - want_v).amax() < 1e-9,
        "{}",
        pim.delta_velocity()
    );
}

#[test]
fn covariance_matches_gtsam() {
    let cov = pim_cov();
    // Ours is [rot, vel, pos]; GTSAM's diagonal values are quoted to 5 digits.
    let want_pos = [3.8247e-5, 3.8275e-5, 3.3370e-5];
    let want_vel = [1.32859e-4, 1.33202e-4, 1.00529e-4];
    for k in 0..3 {
        let rel_pos = (cov[(6 + k, 6 + k)] - want_pos[k]).abs() / want_pos[k];
        let rel_vel = (cov[(3 + k, 3 + k)] - want_vel[k]).abs() / want_vel[k];
        assert!(
            rel_pos < 2e-4,
            "pos var {k}: {} vs {}",
            cov[(6 + k, 6 + k)],
            want_pos[k]
        );
        assert!(
            rel_vel < 2e-5,
            "vel var {k}: {} vs {}",
            cov[(3 + k, 3 + k)],
            want_vel[k]
        );
        // Rotation: Forster's 1.000e-6 (GTSAM's tangent-space 1.011e-6).
        let rot = cov[(k, k)];
        assert!((rot - 1.000e-6).abs() < 1e-9, "rot var {k}: {rot}");
        assert!((rot - 1.011e-6).abs() / 1.011e-6 < 0.02);
    }
    assert!((cov - cov.transpose()).amax() < 1e-18);
}

fn pim_cov() -> f2e_imu::Covariance9 {
    cross_check_pim().covariance()
}

#[test]
fn predict_from_rest_matches_gtsam() {
    let pim = cross_check_pim();
    let (pose_j, vel_j) = pim.predict(&Se3::identity(), &Vec3::zeros(), pim.bias_hat());
    let want_p = Vec3::new(-0.286177, -0.074298, 0.120341);
    let want_v = Vec3::new(-0.892094, -0.359368, 0.204637);
    assert!(
        (pose_j.translation - want_p).amax() < 1e-6,
        "{}",
        pose_j.translation
    );
    assert!((vel_j - want_v).amax() < 1e-6, "{vel_j}");
    assert!((pose_j.rotation.inverse() * pim.delta_rotation()).angle() < 1e-12);
}
