use super::*;
use crate::test_scenes::{camera, cap_cameras, render_spheres};
use crate::topology::edge_report;
use f2e_geom::Vec3;

fn fuse_sphere(
    config: &TsdfConfig,
    n_views: usize,
    width: u32,
    center: Vec3,
    radius: f64,
) -> TsdfVolume {
    let cam = camera(width);
    let mut volume = TsdfVolume::new(config).unwrap();
    for pose in cap_cameras(center, Vec3::new(0.3, -0.2, 1.0), 0.25, 1.2, n_views) {
        let depth = render_spheres(&cam, &pose, &[(center, radius)]);
        volume
            .integrate(&depth, cam.width, cam.height, &cam, &pose, None)
            .unwrap();
    }
    volume
}

#[test]
fn sphere_from_many_views_is_within_a_fraction_of_a_voxel() {
    let config = TsdfConfig {
        voxel_size_m: 0.001,
        ..TsdfConfig::default()
    };
    // Off the voxel lattice on purpose, and partly at negative coordinates.
    let center = Vec3::new(-0.0031, 0.0017, 0.0123);
    let radius = 0.03;
    let volume = fuse_sphere(&config, 24, 320, center, radius);
    let mesh = volume.extract_mesh();
    assert!(
        mesh.triangles.len() > 1000,
        "{} triangles",
        mesh.triangles.len()
    );
    assert!(mesh.validate().is_ok());
    let errors: Vec<f64> = mesh
        .vertices
        .iter()
        .map(|p| ((p - center).norm() - radius).abs())
        .collect();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let mut sorted = errors.clone();
    sorted.sort_by(f64::total_cmp);
    let p95 = sorted[sorted.len() * 95 / 100];
    let max = sorted[sorted.len() - 1];
    eprintln!("sphere TSDF error: mean {mean:e} p95 {p95:e} max {max:e} m");
    assert!(mean < 0.1 * config.voxel_size_m, "mean error {mean}");
    assert!(p95 < 0.25 * config.voxel_size_m, "p95 error {p95}");
    // The worst vertices sit on the grazing rim of the seen cap.
    assert!(max < 0.75 * config.voxel_size_m, "max error {max}");
    // The seen cap is open at its rim but manifold and consistently oriented,
    // with normals pointing out of the sphere (towards the cameras).
    // No holes: every boundary edge lies on the rim of the seen cap, far
    // from the cameras' central direction (block allocation missed nothing).
    let axis = Vec3::new(0.3, -0.2, 1.0).normalize();
    for (a, _) in crate::topology::boundary_edges(&mesh) {
        let d = (mesh.vertices[a as usize] - center).normalize();
        assert!(
            d.dot(&axis) < 0.8f64.cos(),
            "hole at {:?}",
            mesh.vertices[a as usize]
        );
    }
    let report = edge_report(&mesh);
    assert_eq!(report.non_manifold_edges, 0, "{report:?}");
    assert_eq!(report.misoriented_edges, 0, "{report:?}");
    for t in (0..mesh.triangles.len()).step_by(17) {
        let [a, b, c] = mesh.triangle_vertices(t);
        assert!((b - a).cross(&(c - a)).dot(&((a + b + c) / 3.0 - center)) > 0.0);
    }
}

#[test]
fn a_region_ball_fuses_the_same_surface_inside_and_nothing_far_outside() {
    let config = TsdfConfig {
        voxel_size_m: 0.001,
        ..TsdfConfig::default()
    };
    let (center, radius) = (Vec3::new(0.002, -0.001, 0.004), 0.03);
    let cam = camera(160);
    let poses = cap_cameras(center, Vec3::new(0.3, -0.2, 1.0), 0.25, 1.2, 6);
    let ball_center = center + Vec3::new(0.3, -0.2, 1.0).normalize() * radius;
    let ball_radius = 0.012;
    let mut full = TsdfVolume::new(&config).unwrap();
    let mut ball = TsdfVolume::new(&config).unwrap();
    ball.restrict_to_ball(ball_center, ball_radius).unwrap();
    for pose in &poses {
        let depth = render_spheres(&cam, pose, &[(center, radius)]);
        for v in [&mut full, &mut ball] {
            v.integrate(&depth, cam.width, cam.height, &cam, pose, None)
                .unwrap();
        }
    }
    assert!(ball.block_count() * 4 < full.block_count());
    let (a, b) = (full.extract_mesh(), ball.extract_mesh());
    // Nothing beyond the ball and the blocks its edge touches.
    let reach = ball_radius + 2.0 * full.derived().block_size_m * 3f64.sqrt();
    assert!(b.vertices.iter().all(|p| (p - ball_center).norm() < reach));
    // Inside, the very same vertices (up to rounding).
    let inner: Vec<&Vec3> = a
        .vertices
        .iter()
        .filter(|p| (*p - ball_center).norm() < ball_radius - 0.003)
        .collect();
    assert!(inner.len() > 100, "{} inner vertices", inner.len());
    for p in inner {
        let d = b
            .vertices
            .iter()
            .map(|q| (q - p).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1e-9, "vertex {p:?} is {d} m from the restricted mesh");
    }
    assert!(ball.restrict_to_ball(Vec3::zeros(), 0.0).is_err());
    assert!(
        ball.restrict_to_ball(Vec3::new(f64::NAN, 0.0, 0.0), 0.01)
            .is_err()
    );
}

#[test]
fn memory_is_sparse() {
    let config = TsdfConfig {
        voxel_size_m: 0.0005,
        ..TsdfConfig::default()
    };
    let volume = fuse_sphere(&config, 4, 160, Vec3::zeros(), 0.03);
    let dense_bytes = (0.06f64 / 0.0005).powi(3) * 11.0;
    assert!(volume.block_count() > 0);
    assert!(
        (volume.memory_bytes() as f64) < 0.5 * dense_bytes,
        "{} vs dense {dense_bytes}",
        volume.memory_bytes()
    );
}

#[test]
fn colour_is_fused_per_side() {
    let cam = camera(160);
    let config = TsdfConfig {
        voxel_size_m: 0.002,
        ..TsdfConfig::default()
    };
    let mut volume = TsdfVolume::new(&config).unwrap();
    let center = Vec3::zeros();
    for pose in cap_cameras(center, Vec3::z(), 0.25, 0.6, 6) {
        let depth = render_spheres(&cam, &pose, &[(center, 0.03)]);
        // The image is red on its left half and blue on its right half.
        let mut rgb = vec![0u8; 3 * 80 * 60];
        for row in 0..60 {
            for col in 0..80 {
                let o = 3 * (col + 80 * row);
                if col < 40 {
                    rgb[o] = 255
                } else {
                    rgb[o + 2] = 255
                }
            }
        }
        volume
            .integrate(&depth, 160, 120, &cam, &pose, Some((&rgb, 80, 60)))
            .unwrap();
    }
    let mesh = volume.extract_mesh();
    let colors = mesh.colors.as_ref().unwrap();
    // Near the cap's top the views agree on nothing in particular, but every
    // colour must be a mix of pure red and pure blue (no green, in [0, 1]).
    assert!(
        colors
            .iter()
            .all(|c| c[1] == 0.0 && (0.0..=1.0).contains(&c[0]) && (0.0..=1.0).contains(&c[2]))
    );
    assert!(colors.iter().any(|c| c[0] > 0.9) && colors.iter().any(|c| c[2] > 0.9));
}

#[test]
fn bad_frames_are_errors() {
    let cam = camera(160);
    let mut volume = TsdfVolume::new(&TsdfConfig::default()).unwrap();
    let pose = f2e_geom::Se3::identity();
    let short = vec![0.2f32; 10];
    assert!(matches!(
        volume.integrate(&short, 160, 120, &cam, &pose, None),
        Err(crate::SurfaceError::LengthMismatch { .. })
    ));
    let depth = vec![0.2f32; 160 * 120];
    assert!(
        volume
            .integrate(&depth, 80, 240, &cam, &pose, None)
            .is_err()
    );
    let mut bad_pose = pose;
    bad_pose.translation.x = f64::NAN;
    assert!(
        volume
            .integrate(&depth, 160, 120, &cam, &bad_pose, None)
            .is_err()
    );
    assert!(
        volume
            .integrate(&depth, 160, 120, &cam, &pose, Some((&[0u8; 5], 2, 2)))
            .is_err()
    );
    assert!(
        TsdfVolume::new(&TsdfConfig {
            voxel_size_m: 0.0,
            ..TsdfConfig::default()
        })
        .is_err()
    );
    assert!(
        TsdfVolume::new(&TsdfConfig {
            truncation_m: Some(0.0001),
            ..TsdfConfig::default()
        })
        .is_err()
    );
    assert!(
        TsdfVolume::new(&TsdfConfig {
            min_depth_m: 0.7,
            ..TsdfConfig::default()
        })
        .is_err()
    );
}

#[test]
fn config_defaults_round_trip_and_reject_unknown_fields() {
    let derived = TsdfConfig::default().derived().unwrap();
    assert!(derived.truncation_m >= 2.0 * TsdfConfig::default().voxel_size_m);
    let json = r#"{"voxel_size_m": 0.00025}"#;
    let cfg: TsdfConfig = serde_json::from_str(json).unwrap();
    assert_eq!(cfg.voxel_size_m, 0.00025);
    assert_eq!(cfg.max_depth_m, TsdfConfig::default().max_depth_m);
    assert!(serde_json::from_str::<TsdfConfig>(r#"{"voxel": 1}"#).is_err());
}

/// Inward error of a ball fused in front of a wall from a cap of views, with
/// the given carve guard: (99th percentile of how far ball vertices lie
/// inside the ball, mean absolute error), metres.
fn ball_before_wall_inward_error(carve_guard_px: u32) -> (f64, f64) {
    let center = Vec3::new(0.0007, -0.0013, 0.0021);
    let radius = 0.008;
    let axis = Vec3::new(0.3, -0.2, 1.0).normalize();
    // A wall 22 mm behind the back of the ball: every silhouette of the
    // ball is a depth edge, as the canal's rim is.
    let wall = (center - axis * (1.0 + 0.03), 1.0);
    let cam = camera(640);
    let config = TsdfConfig {
        voxel_size_m: 0.0005,
        carve_guard_px,
        ..TsdfConfig::default()
    };
    let mut volume = TsdfVolume::new(&config).unwrap();
    for pose in cap_cameras(center, axis, 0.25, 0.9, 16) {
        let depth = render_spheres(&cam, &pose, &[(center, radius), wall]);
        volume
            .integrate(&depth, cam.width, cam.height, &cam, &pose, None)
            .unwrap();
    }
    let mesh = volume.extract_mesh();
    let mut inward: Vec<f64> = mesh
        .vertices
        .iter()
        .filter(|p| (*p - center).norm() < radius + 0.004)
        .map(|p| radius - (p - center).norm())
        .collect();
    assert!(inward.len() > 1000, "{} ball vertices", inward.len());
    let mean_abs = inward.iter().map(|e| e.abs()).sum::<f64>() / inward.len() as f64;
    inward.sort_by(f64::total_cmp);
    (inward[inward.len() * 99 / 100], mean_abs)
}

#[test]
fn the_carve_guard_keeps_rays_past_a_silhouette_from_eroding_the_object() {
    let (p99_open3d, mean_open3d) = ball_before_wall_inward_error(0);
    let (p99_guard, mean_guard) = ball_before_wall_inward_error(1);
    eprintln!(
        "ball before a wall, inward p99 / mean |error|: guard 0 {:.3} / {:.3} mm, guard 1 {:.3} / {:.3} mm",
        p99_open3d * 1e3,
        mean_open3d * 1e3,
        p99_guard * 1e3,
        mean_guard * 1e3
    );
    assert!(p99_guard < 0.7 * p99_open3d);
    assert!(mean_guard < mean_open3d);
}

#[test]
fn a_carve_guard_beyond_16_pixels_is_rejected() {
    let config = TsdfConfig {
        carve_guard_px: 17,
        ..TsdfConfig::default()
    };
    assert!(TsdfVolume::new(&config).is_err());
}
