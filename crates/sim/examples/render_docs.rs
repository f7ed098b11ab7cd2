//! Renders one depth frame (colour-mapped) and one RGB frame of a simulated
//! ear to PNG: `cargo run -p f2e_sim --release --example render_docs -- OUT_DIR [SEED]`.

use f2e_geom::{PinholeCamera, Se3, So3, Vec3};
use f2e_sim::config::SimConfig;
use rand::SeedableRng;

fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Se3 {
    let z = (target - eye).normalize();
    let x = z.cross(&up).normalize();
    let x = -x;
    let y = z.cross(&x);
    let m = f2e_geom::Mat3::from_columns(&[x, y, z]);
    Se3::new(So3::from_matrix_orthonormalized(&m), eye)
}

/// A polynomial fit of Google's Turbo colour map.
fn turbo(t: f64) -> [u8; 3] {
    let r = 0.13572138
        + t * (4.6153926
            + t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
    let g = 0.09140261
        + t * (2.19418839
            + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
    let b = 0.1066733
        + t * (12.64194608
            + t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
    [r, g, b].map(|c| (c.clamp(0.0, 1.0) * 255.0) as u8)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = std::path::PathBuf::from(args.get(1).map(String::as_str).unwrap_or("docs/sim"));
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    std::fs::create_dir_all(&out)?;
    let mut cfg = SimConfig::robot_default(seed);
    cfg.feature_card = args.iter().any(|a| a == "--card");
    let t0 = std::time::Instant::now();
    let scene = f2e_sim::subject::build_scene(&cfg);
    eprintln!(
        "scene: {} triangles in {:.2}s",
        scene.mesh.triangles.len(),
        t0.elapsed().as_secs_f64()
    );
    let lm = scene.landmarks;
    let eye = lm.ear_center + lm.ear_outward * 0.19 + lm.ear_forward * 0.11 + lm.ear_up * 0.02;
    let world_from_camera = look_at(eye, lm.ear_center, lm.ear_up);
    let camera = PinholeCamera::new(437.0, 437.0, 320.0, 240.0, 640, 480)?;
    let t1 = std::time::Instant::now();
    let rays = f2e_sim::raycast::cast_image(&scene, &camera, &world_from_camera, 1.5);
    eprintln!("ray cast {:.3}s", t1.elapsed().as_secs_f64());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let depth = f2e_sim::depth_noise::sense_depth(
        &rays,
        &scene,
        &world_from_camera,
        &cfg.noise,
        0.0,
        &mut rng,
    );
    let rgb = f2e_sim::color_render::render_rgb(&scene, &rays, &world_from_camera, 2.0, &mut rng);
    eprintln!("frame total {:.3}s", t1.elapsed().as_secs_f64());
    let mut valid: Vec<f32> = depth.iter().copied().filter(|d| d.is_finite()).collect();
    valid.sort_by(f32::total_cmp);
    let lo = valid.get(valid.len() / 100).copied().unwrap_or(0.0);
    let hi = valid.get(valid.len() * 99 / 100).copied().unwrap_or(1.0);
    let mut img = image::RgbImage::new(640, 480);
    for (i, px) in img.pixels_mut().enumerate() {
        let d = depth[i];
        *px = if d.is_finite() {
            let t = ((d - lo) / (hi - lo).max(1e-6)).clamp(0.0, 1.0) as f64;
            image::Rgb(turbo(1.0 - t))
        } else {
            image::Rgb([0, 0, 0])
        };
    }
    img.save(out.join("depth.png"))?;
    image::RgbImage::from_raw(640, 480, rgb.rgb)
        .ok_or("rgb size")?
        .save(out.join("rgb.png"))?;
    eprintln!(
        "depth range {lo:.3}..{hi:.3} m, {} valid pixels",
        valid.len()
    );
    Ok(())
}
