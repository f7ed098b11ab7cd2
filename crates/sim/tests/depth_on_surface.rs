//! Depth back-projected with the true poses lies on the true surface: exactly
//! without noise, within the noise model with it.

mod common;
use common::{MeshDistance, small};
use f2e_sim::{SimConfig, simulate_in_memory};

fn distances(cfg: &SimConfig) -> (Vec<(f64, f64)>, usize) {
    let (rec, gt) = simulate_in_memory(cfg).expect("simulate");
    // Depth sees the card too: measure against skin and card together.
    let mut scene = gt.surface.clone();
    if let Some(card) = &gt.card {
        let base = scene.vertices.len() as u32;
        scene.vertices.extend(card.vertices.iter().copied());
        scene
            .triangles
            .extend(card.triangles.iter().map(|t| t.map(|v| v + base)));
    }
    let dist = MeshDistance::new(&scene);
    let mut out = Vec::new();
    let mut pixels = 0;
    for (frame, (_, world_from_camera)) in rec.frames.iter().zip(&gt.world_from_camera) {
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
