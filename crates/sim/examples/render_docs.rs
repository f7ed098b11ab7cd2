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
    let eye = lm.ear_center + lm.ear_outward * 0.23 + lm.ear_forward * 0.06;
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
    let valid: Vec<f32> = depth.iter().copied().filter(|d| d.is_finite()).collect();
    let lo = valid.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = valid.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut img = image::RgbImage::new(640, 480);
    for (i, px) in img.pixels_mut().enumerate() {
        let d = depth[i];
        *px = if d.is_finite() {
            let t = ((d - lo) / (hi - lo).max(1e-6)).clamp(0.0, 1.0);
            // A simple perceptual-ish ramp: near = yellow, far = dark blue.
            image::Rgb([
                (255.0 * (1.0 - t).powf(0.8)) as u8,
                (230.0 * (1.0 - t * 0.8)) as u8,
                (90.0 + 120.0 * t) as u8,
            ])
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
