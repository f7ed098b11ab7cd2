//! The colour image: Lambertian shading of a procedural skin texture and the
//! printed card pattern, lit by a room light and a soft light at the phone,
//! with sensor noise, in sRGB 8 bit.

use crate::head_mesh::Material;
use crate::raycast::RayImage;
use crate::scene::Scene;
use f2e_geom::{Se3, Vec3};
use f2e_io::RgbImage;
use rand::Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

fn hash3(x: i64, y: i64, z: i64, salt: u64) -> u64 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (z as u64).wrapping_mul(0x1656_67B1_9E37_79F9)
        ^ salt;
    h ^= h >> 33;
    h = h.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    h ^= h >> 33;
    h = h.wrapping_mul(0xC4CE_B9FE_1A85_EC53);
    h ^ (h >> 33)
}

fn unit(h: u64) -> f64 {
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth 3D value noise in [−1, 1] with unit lattice spacing.
pub fn value_noise(p: &Vec3, salt: u64) -> f64 {
    let (fx, fy, fz) = (p.x.floor(), p.y.floor(), p.z.floor());
    let (ix, iy, iz) = (fx as i64, fy as i64, fz as i64);
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (tx, ty, tz) = (s(p.x - fx), s(p.y - fy), s(p.z - fz));
    let mut acc = 0.0;
    for dz in 0..2 {
        for dy in 0..2 {
            for dx in 0..2 {
                let w = (if dx == 1 { tx } else { 1.0 - tx })
                    * (if dy == 1 { ty } else { 1.0 - ty })
                    * (if dz == 1 { tz } else { 1.0 - tz });
                acc += w * (2.0 * unit(hash3(ix + dx, iy + dy, iz + dz, salt)) - 1.0);
            }
        }
    }
    acc
}

/// Skin albedo (linear RGB) at a world point: blotches, fine mottling and pores.
fn skin_albedo(base: [f64; 3], p: &Vec3) -> [f64; 3] {
    let blotch = value_noise(&(p / 0.004), 11) * 0.6 + value_noise(&(p / 0.0017), 12) * 0.4;
    let fine = value_noise(&(p / 0.0005), 13);
    let pore = if value_noise(&(p / 0.00025), 14) > 0.75 {
        -0.12
    } else {
        0.0
    };
    let red = value_noise(&(p / 0.006), 15);
    let k = 1.0 + 0.10 * blotch + 0.05 * fine + pore;
    [
        base[0] * k * (1.0 + 0.05 * red),
        base[1] * k,
        base[2] * k * (1.0 - 0.03 * red),
    ]
}

/// The card's printed pattern at ear-frame `(x, y)`: coloured cells with
/// black dots and a black grid.
fn card_albedo(x: f64, y: f64) -> [f64; 3] {
    const PALETTE: [[f64; 3]; 8] = [
        [0.75, 0.08, 0.06],
        [0.05, 0.45, 0.12],
        [0.06, 0.12, 0.65],
        [0.85, 0.75, 0.05],
        [0.05, 0.55, 0.60],
        [0.60, 0.08, 0.55],
        [0.85, 0.85, 0.85],
        [0.90, 0.40, 0.05],
    ];
    let cell = 0.006;
    let (cx, cy) = ((x / cell).floor(), (y / cell).floor());
    let (lx, ly) = (x / cell - cx, y / cell - cy);
    if lx < 0.06 || ly < 0.06 {
        return [0.03, 0.03, 0.03];
    }
    let h = hash3(cx as i64, cy as i64, 0, 77);
    let (dx, dy) = (0.3 + 0.4 * unit(h >> 7), 0.3 + 0.4 * unit(h >> 19));
    if h & 3 == 0 && ((lx - dx).powi(2) + (ly - dy).powi(2)).sqrt() < 0.2 {
        return [0.03, 0.03, 0.03];
    }
    PALETTE[(h % 8) as usize]
}

fn to_srgb8(linear: f64) -> f64 {
    let c = linear.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    s * 255.0
}

/// Renders the colour image of a ray-cast image.
pub fn render_rgb(
    scene: &Scene,
    rays: &RayImage,
    world_from_camera: &Se3,
    noise_levels: f64,
    rng: &mut impl Rng,
) -> RgbImage {
    let (w, h) = (rays.width as usize, rays.height as usize);
    let noise: Vec<f32> = (0..w * h)
        .map(|_| rng.sample::<f32, _>(StandardNormal) * noise_levels as f32)
        .collect();
    let eye = world_from_camera.translation;
    let room_light = Vec3::new(0.3, 0.2, 1.0).normalize();
    let mut rgb = vec![0u8; w * h * 3];
    rgb.par_chunks_mut(w * 3).enumerate().for_each(|(r, row)| {
        for c in 0..w {
            let i = r * w + c;
            let lin = match rays.hits[i] {
                None => {
                    let g = 0.05 + 0.03 * (r as f64 / h as f64);
                    [g, g, g * 1.1]
                }
                Some(hit) => {
                    let mut n = scene.hit_normal(hit.triangle, hit.bary);
                    let to_eye = (eye - hit.p_in_world).normalize();
                    if n.dot(&to_eye) < 0.0 {
                        n = -n;
                    }
                    let albedo = match scene.materials[hit.triangle as usize] {
                        Material::Skin => skin_albedo(scene.skin_rgb, &hit.p_in_world),
                        Material::Card => {
                            let q = scene.world_to_ear(&hit.p_in_world);
                            card_albedo(q.x, q.y)
                        }
                    };
                    let shade =
                        0.18 + 0.45 * n.dot(&room_light).max(0.0) + 0.55 * n.dot(&to_eye).max(0.0);
                    albedo.map(|a| a * shade)
                }
            };
            for k in 0..3 {
                row[c * 3 + k] = (to_srgb8(lin[k]) + noise[i] as f64)
                    .round()
                    .clamp(0.0, 255.0) as u8;
            }
        }
    });
    RgbImage {
        width: rays.width,
        height: rays.height,
        rgb,
    }
}
