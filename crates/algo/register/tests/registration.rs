//! End-to-end registration on ray-cast views of a bumpy, textured patch:
//! known transforms recovered from perturbed starts in both directions, by
//! every method, globally and locally, plus bad input.

mod common;

use common::{pose, pose_error, view_cloud};
use f2e_geom::{PointCloud, Se3, Vec3, Vec6};
use f2e_register::*;

fn views(xi_a: [f64; 6], xi_b: [f64; 6]) -> (PointCloud, PointCloud, Se3) {
    // The registration targets are for 1 mm voxels.
    let cfg = DepthToCloudConfig {
        voxel_size_m: 0.001,
        periphery_radius_m: 0.0,
        ..Default::default()
    };
    let (wa, wb) = (pose(xi_a), pose(xi_b));
    let a = view_cloud(&wa, 1e-4, 1, &cfg);
    let b = view_cloud(&wb, 1e-4, 2, &cfg);
    (a, b, wb.inverse() * wa)
}

fn pair() -> (PointCloud, PointCloud, Se3) {
    views([0.0; 6], [0.004, -0.003, 0.002, 0.03, -0.05, 0.08])
}

fn local_config() -> IcpConfig {
    IcpConfig {
        max_correspondence_distance_m: 0.004,
        max_iterations: 50,
        ..Default::default()
    }
}

#[test]
fn local_methods_recover_a_known_transform_from_both_sides() {
    let (source, target, truth) = pair();
    assert!(source.len() > 2000, "{} points", source.len());
    for sign in [1.0, -1.0] {
        let offset = Se3::exp(&(Vec6::new(0.0015, -0.001, 0.001, 0.02, 0.015, -0.02) * sign));
        let guess = offset * truth;
        type Method =
            fn(&PointCloud, &PointCloud, &Se3, &IcpConfig) -> Result<IcpResult, RegisterError>;
        fn gicp_neighbors(
            s: &PointCloud,
            t: &PointCloud,
            g: &Se3,
            c: &IcpConfig,
        ) -> Result<IcpResult, RegisterError> {
            let c = IcpConfig {
                gicp_covariance: GicpCovariance::Neighbors,
                ..c.clone()
            };
            gicp(s, t, g, &c)
        }
        let methods: [(&str, Method); 4] = [
            ("point-to-plane", icp_point_to_plane),
            ("gicp (covariances from the normals)", gicp),
            ("gicp (covariances from 20 neighbours)", gicp_neighbors),
            ("colored", colored_icp),
        ];
        for (name, method) in methods {
            let r = method(&source, &target, &guess, &local_config()).unwrap();
            let (deg, mm) = pose_error(&r.target_from_source, &truth);
            assert!(r.converged, "{name} {sign}: {r:?}");
            assert!(
                deg < 0.05 && mm < 0.1,
                "{name} {sign}: {deg:.4} deg {mm:.4} mm"
            );
            assert!(
                r.fitness > 0.8 && r.rmse_m < 5e-4,
                "{name}: fitness {} rmse {}",
                r.fitness,
                r.rmse_m
            );
            // Information: symmetric positive definite, Σ JᵀJ has n on the trace of the
            // translation block (unit normals).
            let info = r.information;
            assert!((info - info.transpose()).abs().max() < 1e-9);
            let tr: f64 = (0..3).map(|i| info[(i, i)]).sum();
            assert!(
                (tr - r.num_inliers as f64).abs() < 1e-6 * tr,
                "trace {tr} vs {}",
                r.num_inliers
            );
            assert!(info.symmetric_eigenvalues().min() > 0.0);
        }
    }
}

#[test]
fn global_registration_finds_a_large_motion() {
    let (source, target, truth) = views([0.0; 6], [0.01, -0.008, 0.005, 0.15, -0.2, 0.5]);
    let config = RegistrationConfig::default();
    let s = prepare(source, &config).unwrap();
    let t = prepare(target, &config).unwrap();
    let r = register_pair(&s, &t, None, &config).unwrap();
    let (deg, mm) = pose_error(&r.target_from_source, &truth);
    assert!(r.converged && r.used_global, "{r:?}");
    assert!(deg < 0.05 && mm < 0.1, "{deg:.4} deg {mm:.4} mm");
    let g = r.global.as_ref().unwrap();
    let (gdeg, gmm) = pose_error(&g.target_from_source, &truth);
    assert!(
        g.success && gdeg < 2.0 && gmm < 2.0,
        "global alone: {gdeg} deg {gmm} mm, {g:?}"
    );
    // Deterministic for the seed.
    let again = register_pair(&s, &t, None, &config).unwrap();
    assert_eq!(again.target_from_source, r.target_from_source);
    // The guess path from a good guess stays local.
    let local = register_pair(&s, &t, Some(&r.target_from_source), &config).unwrap();
    assert!(local.converged && !local.used_global);
    // A wild guess fails the sanity check and falls back to global.
    let wild = Se3::exp(&Vec6::new(0.03, 0.0, 0.0, 0.0, 0.0, 1.5));
    let rescued = register_pair(&s, &t, Some(&wild), &config).unwrap();
    let (deg, mm) = pose_error(&rescued.target_from_source, &truth);
    assert!(
        rescued.converged && rescued.used_global && deg < 0.05 && mm < 0.1,
        "{rescued:?}"
    );
}

/// From a guess within the fine gate, the fine level alone lands where the
/// whole schedule does, in fewer iterations, both ways round; from a guess
/// far outside it the fallback still finds the truth.
#[test]
fn a_close_guess_needs_only_the_finest_level() {
    let (source, target, truth) = pair();
    let config = RegistrationConfig::default();
    let s = prepare(source, &config).unwrap();
    let t = prepare(target, &config).unwrap();
    for (src, tgt, truth) in [(&s, &t, truth), (&t, &s, truth.inverse())] {
        let off = Se3::exp(&Vec6::new(0.0008, -0.0006, 0.0005, 0.004, -0.003, 0.005)) * truth;
        let full = register_pair(src, tgt, Some(&off), &config).unwrap();
        let close = register_pair_from_close_guess(src, tgt, &off, &config).unwrap();
        assert!(full.converged && close.converged && !close.used_global);
        let (deg, mm) = pose_error(&close.target_from_source, &truth);
        assert!(deg < 0.05 && mm < 0.1, "{deg:.4} deg {mm:.4} mm");
        let (ddeg, dmm) = pose_error(&close.target_from_source, &full.target_from_source);
        assert!(
            ddeg < 0.01 && dmm < 0.02,
            "{ddeg:.4} deg {dmm:.4} mm from the schedule's"
        );
        assert!(
            close.iterations < full.iterations,
            "{} vs {}",
            close.iterations,
            full.iterations
        );
        // 30 mm and 86 degrees off: ICP fails at every level, global
        // registration (the last fallback) does not.
        let far = Se3::exp(&Vec6::new(0.03, 0.0, 0.0, 0.0, 0.0, 1.5)) * truth;
        let rescued = register_pair_from_close_guess(src, tgt, &far, &config).unwrap();
        let (deg, mm) = pose_error(&rescued.target_from_source, &truth);
        assert!(
            rescued.converged && rescued.used_global && deg < 0.05 && mm < 0.1,
            "{rescued:?}"
        );
    }
}

#[test]
fn a_plane_is_not_a_converged_registration() {
    let mut pts = Vec::new();
    for i in 0..60 {
        for j in 0..60 {
            pts.push(Vec3::new(
                i as f64 * 1e-3 - 0.03,
                j as f64 * 1e-3 - 0.03,
                0.2,
            ));
        }
    }
    let config = RegistrationConfig::default();
    let plane = prepare(PointCloud::from_points(pts), &config).unwrap();
    let r = register_pair(&plane, &plane, None, &config).unwrap();
    assert!(!r.converged && r.degenerate, "{r:?}");
    let guess = Se3::from_translation(Vec3::new(0.001, 0.0, 0.0));
    let icp =
        icp_point_to_plane(plane.cloud(), plane.cloud(), &guess, &IcpConfig::default()).unwrap();
    assert!(
        !icp.converged && icp.degenerate && icp.constraint_ratio < 1e-6,
        "{icp:?}"
    );
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let (source, target, truth) = pair();
    let empty = PointCloud::default();
    let cfg = IcpConfig::default();
    assert!(matches!(
        icp_point_to_plane(&empty, &target, &truth, &cfg),
        Err(RegisterError::Empty(_))
    ));
    assert!(icp_point_to_plane(&source, &empty, &truth, &cfg).is_err());
    assert!(gicp(&source, &empty, &truth, &cfg).is_err());
    let bare = PointCloud::from_points(target.points.clone());
    assert!(matches!(
        icp_point_to_plane(&source, &bare, &truth, &cfg),
        Err(RegisterError::MissingNormals(_))
    ));
    let mut no_color = source.clone();
    no_color.colors = None;
    assert!(matches!(
        colored_icp(&no_color, &target, &truth, &cfg),
        Err(RegisterError::MissingColors(_))
    ));
    let nan_guess = Se3::from_translation(Vec3::new(f64::NAN, 0.0, 0.0));
    assert!(icp_point_to_plane(&source, &target, &nan_guess, &cfg).is_err());
    let mut nan_cloud = source.clone();
    nan_cloud.points[3].x = f64::NAN;
    assert!(icp_point_to_plane(&nan_cloud, &target, &truth, &cfg).is_err());
    assert!(prepare(empty.clone(), &RegistrationConfig::default()).is_err());
    let f = compute_fpfh(&target, &FpfhConfig::default()).unwrap();
    assert!(
        ransac_fpfh(
            &source,
            &Fpfh::default(),
            &target,
            &f,
            &RansacConfig::default()
        )
        .is_err()
    );
    // Far apart clouds: ICP finds nothing to match and says so.
    let far = Se3::from_translation(Vec3::new(1.0, 0.0, 0.0));
    let r = icp_point_to_plane(&source, &target, &far, &cfg).unwrap();
    assert!(!r.converged && r.num_inliers == 0);
}
