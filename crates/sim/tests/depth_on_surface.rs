//! Depth back-projected with the true poses lies on the true surface: exactly
//! without noise, within the noise model with it.

mod common;
use common::{MeshDistance, small};
use f2e_geom::{Se3, TriangleMesh};
use f2e_sim::{SimConfig, simulate_in_memory};

fn distances(cfg: &SimConfig) -> (Vec<(f64, f64)>, usize) {
    let (rec, gt) = simulate_in_memory(cfg).expect("simulate");
    let poses: Vec<Se3> = gt.world_from_camera.iter().map(|(_, p)| *p).collect();
    distances_of(&rec.frames, &poses, &gt.surface, gt.card.as_ref())
}

/// `(depth, distance to the surface)` of every 7th valid pixel of `frames`
/// back-projected with their pinhole intrinsics at `poses`, and the pixel
/// count. Depth sees the card too: measured against skin and card together.
fn distances_of(
    frames: &[f2e_io::Frame],
    poses: &[Se3],
    surface: &TriangleMesh,
    card: Option<&TriangleMesh>,
) -> (Vec<(f64, f64)>, usize) {
    let mut scene = surface.clone();
    if let Some(card) = card {
        let base = scene.vertices.len() as u32;
        scene.vertices.extend(card.vertices.iter().copied());
        scene
            .triangles
            .extend(card.triangles.iter().map(|t| t.map(|v| v + base)));
    }
    let dist = MeshDistance::new(&scene);
    let mut out = Vec::new();
    let mut pixels = 0;
    for (frame, world_from_camera) in frames.iter().zip(poses) {
        let d = &frame.depth;
        pixels += d.depth_m.len();
        // Every 7th pixel keeps the test fast.
        for i in (0..d.depth_m.len()).step_by(7) {
            let z = d.depth_m[i];
            if !z.is_finite() {
                continue;
            }
            let (col, row) = (i as u32 % d.width, i as u32 / d.width);
            let p = world_from_camera
                .transform_point(&frame.camera.back_project_pixel(col, row, z as f64));
            out.push((z as f64, dist.distance(&p)));
        }
    }
    (out, pixels)
}

#[test]
fn noise_free_depth_is_exact_for_robot_and_hand() {
    for mut cfg in [
        small(SimConfig::robot_default(11), 4),
        small(SimConfig::hand_default(12), 4),
    ] {
        cfg.noise.enabled = false;
        cfg.feature_card = true;
        let (d, pixels) = distances(&cfg);
        assert!(
            d.len() * 7 > pixels / 10,
            "too few valid pixels: {} of {pixels}",
            d.len() * 7
        );
        let worst = d.iter().map(|x| x.1).fold(0.0, f64::max);
        assert!(worst < 2e-5, "{:?}: worst distance {worst} m", cfg.capture);
    }
}

#[test]
fn noisy_depth_is_within_the_noise_model() {
    let cfg = small(SimConfig::robot_default(13), 4);
    let k = cfg.noise.sigma_z_per_m2;
    let (d, _) = distances(&cfg);
    // Normalised by σ(z) = k z²; the distance to the surface is at most the
    // depth error, so ≈ 68 % lie within 1 σ and nearly all within 4 σ
    // (flying pixels excepted).
    let normalised: Vec<f64> = d.iter().map(|(z, dist)| dist / (k * z * z)).collect();
    let within1 = normalised.iter().filter(|v| **v < 1.0).count() as f64 / normalised.len() as f64;
    let within4 = normalised.iter().filter(|v| **v < 4.0).count() as f64 / normalised.len() as f64;
    assert!(within1 > 0.6, "within 1 sigma: {within1}");
    assert!(within4 > 0.97, "within 4 sigma: {within4}");
    // And the noise is really there.
    let mean = normalised.iter().sum::<f64>() / normalised.len() as f64;
    assert!(mean > 0.2, "mean normalised distance {mean}: no noise?");
}

/// A lens that distorts (barrel, 5 % at the corners): the depth as captured,
/// read as if pinhole, misses the true surface by millimetres; read with
/// `meta.json`'s lookup tables (rectified), it lies on it as a pinhole
/// camera's would.
#[test]
fn distorted_depth_lies_on_the_surface_once_rectified() {
    let mut cfg = small(SimConfig::hand_default(12), 3);
    cfg.noise.enabled = false;
    cfg.feature_card = true;
    cfg.camera.lens_distortion_at_corner = -0.05;
    let dir = std::env::temp_dir().join(format!("f2e_sim_distorted_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    f2e_sim::simulate(&cfg, &dir).expect("simulate");
    let gt = f2e_io::read_groundtruth(&dir)
        .expect("ground truth")
        .expect("ground truth written");
    let poses: Vec<Se3> = gt.world_from_camera.iter().map(|(_, p)| *p).collect();
    let surface = gt.surface.as_ref().expect("surface");
    let percentile = |rectify: bool, q: f64| {
        let options = f2e_io::ReadOptions {
            load_images: false,
            rectify,
            ..Default::default()
        };
        let rec = f2e_io::read_recording(&dir, &options).expect("read");
        let (mut d, _) = distances_of(&rec.frames, &poses, surface, gt.occluders.as_ref());
        d.sort_by(|a, b| a.1.total_cmp(&b.1));
        d[((d.len() - 1) as f64 * q) as usize].1
    };
    let (rectified_median, rectified_p90) = (percentile(true, 0.5), percentile(true, 0.9));
    let (raw_median, raw_p90) = (percentile(false, 0.5), percentile(false, 0.9));
    let _ = std::fs::remove_dir_all(&dir);
    // Rectified: on the surface (measured 1 µm median, 12 µm p90: a depth
    // edge takes the nearest pixel's depth, half a pixel off its ray); as
    // captured: 93 µm median, 0.55 mm p90.
    assert!(
        rectified_median < 5e-6,
        "rectified median {rectified_median} m"
    );
    assert!(rectified_p90 < 5e-5, "rectified p90 {rectified_p90} m");
    assert!(
        raw_median > 3e-5 && raw_p90 > 3e-4,
        "as captured: median {raw_median} m, p90 {raw_p90} m"
    );
}
