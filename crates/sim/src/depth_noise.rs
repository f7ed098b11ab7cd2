//! The TrueDepth error model applied to exact ray-cast depth
//! (domain-facts §1 and §6): σ_z = k·z² split between a smooth spatially
//! correlated field (Gaussian-blurred white noise, unit variance) and white
//! noise; grazing-angle and depth-edge dropouts, flying pixels, projector
//! shadows, random holes, range limits and float16 quantisation.

use crate::config::DepthNoiseConfig;
use crate::ear_shape::smoothstep;
use crate::raycast::RayImage;
use crate::scene::Scene;
use f2e_geom::{Se3, Vec3};
use rand::Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

/// A unit-variance Gaussian random field with a Gaussian kernel of
/// `sigma_px` (correlation `exp(−d²/(4σ²))` between pixels `d` apart).
pub fn correlated_field(
    width: usize,
    height: usize,
    sigma_px: f64,
    rng: &mut impl Rng,
) -> Vec<f32> {
    if sigma_px <= 0.0 {
        return (0..width * height)
            .map(|_| rng.sample::<f32, _>(StandardNormal))
            .collect();
    }
    let radius = (3.0 * sigma_px).ceil() as usize;
    let kernel: Vec<f32> = (0..=2 * radius)
        .map(|i| {
            let d = i as f64 - radius as f64;
            (-(d * d) / (2.0 * sigma_px * sigma_px)).exp() as f32
        })
        .collect();
    let energy: f32 = kernel.iter().map(|k| k * k).sum();
    let kernel: Vec<f32> = kernel.iter().map(|k| k / energy.sqrt()).collect();
    let (pw, ph) = (width + 2 * radius, height + 2 * radius);
    let white: Vec<f32> = (0..pw * ph)
        .map(|_| rng.sample::<f32, _>(StandardNormal))
        .collect();
    // Horizontal pass: padded rows -> width columns.
    let mut tmp = vec![0.0f32; width * ph];
    for r in 0..ph {
        let row = &white[r * pw..(r + 1) * pw];
        for c in 0..width {
            tmp[r * width + c] = kernel
                .iter()
                .zip(&row[c..c + kernel.len()])
                .map(|(k, v)| k * v)
                .sum();
        }
    }
    let mut out = vec![0.0f32; width * height];
    for r in 0..height {
        for c in 0..width {
            let mut acc = 0.0;
            for (k, kv) in kernel.iter().enumerate() {
                acc += kv * tmp[(r + k) * width + c];
            }
            out[r * width + c] = acc;
        }
    }
    out
}

/// Rounds a positive value to the nearest float16 (the `hdep` stream).
pub fn round_to_f16(x: f32) -> f32 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let e = x.log2().floor();
    let step = (e - 10.0).exp2();
    (x / step).round() * step
}

/// Applies the sensor model to a ray-cast image. `sequence_fraction` in
/// [0, 1] drives the slow scale drift. Invalid pixels are `NaN`.
pub fn sense_depth(
    rays: &RayImage,
    scene: &Scene,
    world_from_camera: &Se3,
    cfg: &DepthNoiseConfig,
    sequence_fraction: f64,
    rng: &mut impl Rng,
) -> Vec<f32> {
    let (w, h) = (rays.width as usize, rays.height as usize);
    let truth: Vec<f64> = rays
        .hits
        .iter()
        .map(|x| x.map_or(f64::NAN, |p| p.depth_m))
        .collect();
    if !cfg.enabled {
        return truth
            .iter()
            .map(|&z| {
                if z >= cfg.min_range_m && z <= cfg.max_range_m {
                    z as f32
                } else {
                    f32::NAN
                }
            })
            .collect();
    }
    let scale = w as f64 / 640.0;
    let field = correlated_field(w, h, cfg.correlation_kernel_sigma_px * scale, rng);
    let cos_start = cfg.grazing_start_deg.to_radians().cos();
    let cos_full = cfg.grazing_full_deg.to_radians().cos();
    let projector = world_from_camera.transform_point(&Vec3::from(cfg.projector_in_camera_m));
    let a_corr = cfg.correlated_fraction.clamp(0.0, 1.0).sqrt();
    let a_white = (1.0 - cfg.correlated_fraction.clamp(0.0, 1.0)).sqrt();
    let drift = 1.0 + cfg.scale_drift_per_sequence * sequence_fraction;
    // Every random number is drawn up front, in pixel order, so the result
    // does not depend on the thread schedule.
    let draws: Vec<[f32; 6]> = (0..w * h)
        .map(|_| {
            [
                rng.random::<f32>(),
                rng.random::<f32>(),
                rng.random::<f32>(),
                rng.random::<f32>(),
                rng.random::<f32>(),
                rng.sample::<f32, _>(StandardNormal),
            ]
        })
        .collect();
    // Hair's own draws (dropout, noise), only when it is on: recordings
    // without hair keep their random stream.
    let hair_draws: Vec<[f32; 2]> = if cfg.hair.enabled {
        (0..w * h)
            .map(|_| [rng.random::<f32>(), rng.sample::<f32, _>(StandardNormal)])
            .collect()
    } else {
        Vec::new()
    };
    let mut out = vec![f32::NAN; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(r, row_out)| {
        for (c, px) in row_out.iter_mut().enumerate() {
            let i = r * w + c;
            let Some(hit) = rays.hits[i] else { continue };
            let z = hit.depth_m;
            let [u_graze, u_edge, u_fly, u_mix, u_hole, white] = draws[i].map(f64::from);
            if u_graze < smoothstep(cos_start, cos_full, hit.cos_incidence)
                || u_hole < cfg.random_dropout_probability
            {
                continue;
            }
            // Depth edges: the largest jump to a 4-neighbour (escaping rays count).
            let jump_limit = cfg.edge_jump_m + 0.02 * z;
            let mut far_neighbour: Option<f64> = None;
            let mut is_edge = false;
            let neighbours = [
                (c > 0).then(|| i - 1),
                (c + 1 < w).then(|| i + 1),
                (r > 0).then(|| i - w),
                (r + 1 < h).then(|| i + w),
            ];
            for n in neighbours.into_iter().flatten() {
                let zn = truth[n];
                if !zn.is_finite() {
                    is_edge = true;
                } else if (zn - z).abs() > jump_limit {
                    is_edge = true;
                    if zn > z {
                        far_neighbour = Some(far_neighbour.map_or(zn, |f: f64| f.max(zn)));
                    }
                }
            }
            let mut z_meas = z;
            if let Some(&[u_hair, n_hair]) = hair_draws.get(i)
                && let Some(standoff) = cfg.hair.standoff_at(&scene.world_to_ear(&hit.p_in_world))
            {
                if f64::from(u_hair) < cfg.hair.dropout_probability {
                    continue;
                }
                // The hair's outer surface, along the ray, and its scatter.
                z_meas -= standoff / hit.cos_incidence.max(0.3);
                z_meas += cfg.hair.noise_m * f64::from(n_hair);
            }
            if is_edge {
                if u_edge < cfg.edge_dropout_probability {
                    continue;
                }
                if u_fly < cfg.flying_pixel_probability {
                    let far = far_neighbour.unwrap_or(z * 1.05);
                    z_meas = z + (far - z) * u_mix;
                }
            }
            if cfg.projector_shadows {
                let n = scene.face_normal(hit.triangle);
                let to_proj = projector - hit.p_in_world;
                let lift = if n.dot(&to_proj) >= 0.0 { n } else { -n } * 2e-5;
                if scene
                    .bvh
                    .occluded(&(hit.p_in_world + lift), &to_proj, 2e-3, 1.0)
                {
                    continue;
                }
            }
            let sigma = cfg.sigma_z_per_m2 * z * z;
            z_meas = (z_meas + sigma * (a_corr * field[i] as f64 + a_white * white)) * drift;
            if z_meas < cfg.min_range_m || z_meas > cfg.max_range_m {
                continue;
            }
            let zf = z_meas as f32;
            *px = if cfg.quantize_float16 {
                round_to_f16(zf)
            } else {
                zf
            };
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn correlated_field_has_unit_variance_and_the_model_correlation() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (w, h) = (320, 240);
        let sigma = 3.3;
        let (mut s2, mut c1, mut c4, mut n, mut n4) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for _ in 0..4 {
            let f = correlated_field(w, h, sigma, &mut rng);
            for r in 0..h {
                for c in 0..w - 4 {
                    let v = f[r * w + c] as f64;
                    s2 += v * v;
                    c1 += v * f[r * w + c + 1] as f64;
                    c4 += v * f[r * w + c + 4] as f64;
                    n += 1.0;
                    n4 += 1.0;
                }
            }
        }
        let var = s2 / n;
        let rho1 = c1 / n / var;
        let rho4 = c4 / n4 / var;
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
        let want1 = (-1.0 / (4.0 * sigma * sigma)).exp();
        let want4 = (-16.0 / (4.0 * sigma * sigma)).exp();
        assert!((rho1 - want1).abs() < 0.02, "rho1 {rho1} vs {want1}");
        assert!((rho4 - want4).abs() < 0.05, "rho4 {rho4} vs {want4}");
    }

    #[test]
    fn float16_rounding_matches_the_format_step() {
        // 0.25 m lies in [0.25, 0.5): step 2^-12.
        let x = 0.2501_f32;
        let q = round_to_f16(x);
        assert!((q - x).abs() <= 2f32.powi(-13));
        assert_eq!(round_to_f16(0.25), 0.25);
        assert!(((q / 2f32.powi(-12)).round() - q / 2f32.powi(-12)).abs() < 1e-3);
    }
}
