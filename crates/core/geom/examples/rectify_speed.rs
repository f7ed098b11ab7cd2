//! Rectification speed: one 640x480 depth map and colour image through a
//! barrel lens (5 % at the corners), best of 20.
//!
//! `cargo run --release -p f2e_geom --example rectify_speed`
use f2e_geom::rectify::DEFAULT_MAX_RELATIVE_DEPTH_STEP;
use f2e_geom::{LensDistortion, RectifyMap};
use std::time::Instant;

fn main() {
    let table = (0..42).map(|i| -0.05 * (i as f64 / 41.0).powi(2)).collect();
    let d = LensDistortion::new([320.6, 239.2], 640.0, 480.0, table, None).expect("model");
    let t0 = Instant::now();
    let map = RectifyMap::new(&d, 640, 480);
    let build_s = t0.elapsed().as_secs_f64();
    let depth: Vec<f32> = (0..640 * 480)
        .map(|i| 0.25 + (i % 640) as f32 * 1e-5)
        .collect();
    let rgb: Vec<u8> = (0..640 * 480 * 3).map(|i| (i * 7 % 251) as u8).collect();
    let (mut best_d, mut best_c) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..20 {
        let t = Instant::now();
        let z = map
            .depth(&depth, DEFAULT_MAX_RELATIVE_DEPTH_STEP)
            .expect("depth");
        best_d = best_d.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let c = map.rgb(&rgb).expect("rgb");
        best_c = best_c.min(t.elapsed().as_secs_f64());
        std::hint::black_box((z, c));
    }
    println!(
        "map build {:.2} ms, depth {:.2} ms, colour {:.2} ms per 640x480 frame ({} threads)",
        build_s * 1e3,
        best_d * 1e3,
        best_c * 1e3,
        rayon::current_num_threads()
    );
}
