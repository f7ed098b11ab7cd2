//! A tiny ray caster: an ear-sized bumpy, textured height field seen by a
//! pinhole camera, so registration can be tested against exact poses.
#![allow(dead_code, clippy::unwrap_used, clippy::neg_cmp_op_on_partial_ord)]

use f2e_geom::{PinholeCamera, PointCloud, Se3, So3, Vec3, Vec6};
use f2e_register::{DepthToCloudConfig, depth_to_cloud};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// Gaussian bumps `(x, y, height, sigma)` in metres: asymmetric on purpose.
const BUMPS: [(f64, f64, f64, f64); 9] = [
    (0.000, 0.000, -0.012, 0.012),
    (0.015, 0.010, -0.006, 0.005),
    (-0.012, 0.014, -0.004, 0.004),
    (-0.018, -0.010, -0.007, 0.006),
    (0.010, -0.016, 0.005, 0.005),
    (0.022, -0.004, -0.003, 0.003),
    (-0.004, -0.022, -0.004, 0.004),
    (0.004, 0.020, 0.003, 0.003),
    (-0.024, 0.002, -0.005, 0.004),
];

/// Half the side of the square patch, metres.
pub const HALF_SIZE_M: f64 = 0.035;

/// Surface height (world z) at (x, y); the camera looks along +z from z < 0.
pub fn height(x: f64, y: f64) -> f64 {
    BUMPS
        .iter()
        .map(|(bx, by, h, s)| h * (-((x - bx).powi(2) + (y - by).powi(2)) / (2.0 * s * s)).exp())
        .sum()
}

/// A texture in [0, 1] on the surface.
pub fn texture(x: f64, y: f64) -> [u8; 3] {
    let v = 0.5 + 0.25 * (x * 400.0).sin() * (y * 300.0).cos() + 0.2 * (x * 150.0 + y * 90.0).sin();
    let g = (v.clamp(0.0, 1.0) * 255.0) as u8;
    [g, (255 - g) / 2 + 60, g / 2 + 40]
}

/// The depth camera of the tests (320 x 240).
pub fn camera() -> PinholeCamera {
    PinholeCamera::new(218.0, 218.0, 160.2, 119.8, 320, 240).unwrap()
}

/// A camera pose `world_from_camera` at about 0.18 m from the patch,
/// perturbed by `xi` (left-multiplied).
pub fn pose(xi: [f64; 6]) -> Se3 {
    Se3::exp(&Vec6::from_row_slice(&xi)) * Se3::new(So3::identity(), Vec3::new(0.0, 0.0, -0.18))
}

/// Renders depth (NaN where the ray misses) and RGB at `world_from_camera`,
/// with Gaussian depth noise `noise_m`.
pub fn render(world_from_camera: &Se3, noise_m: f64, seed: u64) -> (Vec<f32>, Vec<u8>) {
    let cam = camera();
    let (w, h) = (cam.width as usize, cam.height as usize);
    let mut depth = vec![f32::NAN; w * h];
    let mut rgb = vec![0u8; 3 * w * h];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, noise_m.max(1e-12)).unwrap();
    let o = world_from_camera.translation;
    for row in 0..h {
        for col in 0..w {
            let ray_c = cam.ray(col as f64 + 0.5, row as f64 + 0.5);
            let dir = world_from_camera.transform_vector(&ray_c);
            if let Some(s) = intersect(&o, &dir) {
                let p = o + dir * s;
                // z-depth in the camera frame is s since the ray has unit z.
                let n = if noise_m > 0.0 {
                    noise.sample(&mut rng)
                } else {
                    0.0
                };
                depth[row * w + col] = (s + n) as f32;
                rgb[3 * (row * w + col)..3 * (row * w + col) + 3]
                    .copy_from_slice(&texture(p.x, p.y));
            }
        }
    }
    (depth, rgb)
}

/// The first crossing of the ray `o + s dir` with the height field.
fn intersect(o: &Vec3, dir: &Vec3) -> Option<f64> {
    let f = |s: f64| {
        let p = o + dir * s;
        p.z - height(p.x, p.y)
    };
    // The surface lies within z in [-0.02, 0.01].
    let s0 = (-0.025 - o.z) / dir.z;
    let s1 = (0.012 - o.z) / dir.z;
    if !(s0 > 0.0) {
        return None;
    }
    let (p0, p1) = (o + dir * s0, o + dir * s1);
    if p0.x.min(p1.x) > HALF_SIZE_M
        || p0.x.max(p1.x) < -HALF_SIZE_M
        || p0.y.min(p1.y) > HALF_SIZE_M
        || p0.y.max(p1.y) < -HALF_SIZE_M
    {
        return None;
    }
    let step = 5e-4 / dir.norm();
    let mut a = s0;
    let mut fa = f(a);
    while a < s1 {
        let b = a + step;
        let fb = f(b);
        if fa < 0.0 && fb >= 0.0 {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..40 {
                let m = 0.5 * (lo + hi);
                if f(m) < 0.0 { lo = m } else { hi = m }
            }
            let s = 0.5 * (lo + hi);
            let p = o + dir * s;
            return (p.x.abs() < HALF_SIZE_M && p.y.abs() < HALF_SIZE_M).then_some(s);
        }
        a = b;
        fa = fb;
    }
    None
}

/// The cloud of a view, through the crate's own depth_to_cloud.
pub fn view_cloud(
    world_from_camera: &Se3,
    noise_m: f64,
    seed: u64,
    config: &DepthToCloudConfig,
) -> PointCloud {
    let (depth, rgb) = render(world_from_camera, noise_m, seed);
    let cam = camera();
    depth_to_cloud(
        &depth,
        cam.width,
        cam.height,
        &cam,
        Some((&rgb, cam.width, cam.height)),
        config,
    )
    .unwrap()
}

/// Rotation (degrees) and translation (millimetres) errors of `estimate` against `truth`.
pub fn pose_error(estimate: &Se3, truth: &Se3) -> (f64, f64) {
    let e = truth.inverse() * *estimate;
    (e.rotation_angle().to_degrees(), e.translation.norm() * 1e3)
}
