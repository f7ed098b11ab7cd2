//! Integrating one depth frame: allocate the blocks its points touch, then
//! project every voxel of those blocks into the depth map and update the
//! weighted running average (Curless & Levoy 1996, eq. 1-2).

use super::config::{BLOCK_EDGE, BLOCK_VOXELS};
use super::volume::{MAX_BLOCK_COORD, TsdfVolume};
use crate::error::SurfaceError;
use f2e_geom::{PinholeCamera, Se3, Vec3};
use rayon::prelude::*;

/// Per-pixel reading weights of one frame; 0 marks an unusable pixel.
fn pixel_weights(
    volume: &TsdfVolume,
    depth_m: &[f32],
    width: usize,
    height: usize,
    camera: &PinholeCamera,
) -> Vec<f32> {
    let cfg = &volume.config;
    let (zmin, zmax) = (cfg.min_depth_m as f32, cfg.max_depth_m as f32);
    let valid = |z: f32| z.is_finite() && z >= zmin && z <= zmax;
    let point = |col: usize, row: usize| {
        camera.back_project_pixel(col as u32, row as u32, depth_m[col + width * row] as f64)
    };
    // Neighbours farther apart than this along z are a depth edge, not a slope.
    let edge_jump_m = 4.0 * volume.derived.truncation_m;
    let mut weights = vec![0f32; width * height];
    weights
        .par_chunks_mut(width)
        .enumerate()
        .for_each(|(row, out)| {
            for (col, w) in out.iter_mut().enumerate() {
                let z = depth_m[col + width * row];
                if !valid(z) {
                    continue;
                }
                let depth_factor = (cfg.weight_reference_depth_m / z as f64).powi(2);
                let p = point(col, row);
                let neighbour = |c: isize, r: isize| {
                    if c < 0 || r < 0 || c as usize >= width || r as usize >= height {
                        return None;
                    }
                    let zn = depth_m[c as usize + width * r as usize];
                    (valid(zn) && (zn - z).abs() as f64 <= edge_jump_m)
                        .then(|| point(c as usize, r as usize))
                };
                let (c, r) = (col as isize, row as isize);
                let dx = match (neighbour(c + 1, r), neighbour(c - 1, r)) {
                    (Some(a), Some(b)) => Some(a - b),
                    (Some(a), None) => Some(a - p),
                    (None, Some(b)) => Some(p - b),
                    (None, None) => None,
                };
                let dy = match (neighbour(c, r + 1), neighbour(c, r - 1)) {
                    (Some(a), Some(b)) => Some(a - b),
                    (Some(a), None) => Some(a - p),
                    (None, Some(b)) => Some(p - b),
                    (None, None) => None,
                };
                let cosine = match (dx, dy) {
                    (Some(dx), Some(dy)) => {
                        let n = dx.cross(&dy);
                        let len = n.norm() * p.norm();
                        if len > 0.0 {
                            (n.dot(&p) / len).abs()
                        } else {
                            0.0
                        }
                    }
                    // An isolated reading: no slope to judge, keep it at full weight.
                    _ => 1.0,
                };
                if cosine < cfg.min_view_cosine {
                    continue;
                }
                let angle_factor = if cfg.weight_by_view_angle {
                    cosine
                } else {
                    1.0
                };
                *w = (depth_factor * angle_factor) as f32;
            }
        });
    weights
}

impl TsdfVolume {
    /// Fuses one depth frame seen from `world_from_camera`.
    ///
    /// `depth_m` is row-major z-depth in metres (`width * height` values;
    /// NaN, infinite, or outside `[min_depth_m, max_depth_m]` = no reading);
    /// `camera` must describe the depth image. `rgb` is an optional
    /// interleaved 8-bit sRGB image of any size covering the same field of
    /// view (it is sampled at the scaled pixel position).
    pub fn integrate(
        &mut self,
        depth_m: &[f32],
        width: u32,
        height: u32,
        camera: &PinholeCamera,
        world_from_camera: &Se3,
        rgb: Option<(&[u8], u32, u32)>,
    ) -> Result<(), SurfaceError> {
        let (w, h) = (width as usize, height as usize);
        if depth_m.len() != w * h {
            return Err(SurfaceError::LengthMismatch {
                what: "depth map",
                got: depth_m.len(),
                expected: w * h,
            });
        }
        if camera.width != width || camera.height != height {
            return Err(SurfaceError::InvalidConfig(format!(
                "camera is {}x{} but the depth map is {width}x{height}; scale the intrinsics",
                camera.width, camera.height
            )));
        }
        let m = world_from_camera.matrix();
        if !m.iter().all(|v| v.is_finite()) {
            return Err(SurfaceError::NonFinite("world_from_camera"));
        }
        if let Some((px, rw, rh)) = rgb
            && (px.len() != 3 * rw as usize * rh as usize || rw == 0 || rh == 0)
        {
            return Err(SurfaceError::LengthMismatch {
                what: "RGB image",
                got: px.len(),
                expected: 3 * rw as usize * rh as usize,
            });
        }
        let weights = pixel_weights(self, depth_m, w, h, camera);
        let touched = self.allocate_blocks(depth_m, &weights, w, camera, world_from_camera)?;
        self.update_blocks(&touched, depth_m, &weights, camera, world_from_camera, rgb);
        self.frames_integrated += 1;
        self.has_color |= rgb.is_some() && self.config.integrate_color;
        Ok(())
    }

    /// Allocates the blocks within the truncation band of the frame's points
    /// and returns their indices (sorted, unique).
    fn allocate_blocks(
        &mut self,
        depth_m: &[f32],
        weights: &[f32],
        width: usize,
        camera: &PinholeCamera,
        world_from_camera: &Se3,
    ) -> Result<Vec<u32>, SurfaceError> {
        let trunc = self.derived.truncation_m;
        let block = self.derived.block_size_m;
        // Sample pixels about every truncation width at the far limit: the
        // ±truncation boxes of neighbouring samples then overlap.
        let stride =
            ((trunc * camera.fx.min(camera.fy) / self.config.max_depth_m) as usize).clamp(1, 8);
        let rows: Vec<usize> = (0..depth_m.len() / width.max(1)).step_by(stride).collect();
        let keys: Vec<[i64; 3]> = rows
            .par_iter()
            .flat_map_iter(|&row| {
                let mut out = Vec::new();
                for col in (0..width).step_by(stride) {
                    let i = col + width * row;
                    if weights[i] <= 0.0 {
                        continue;
                    }
                    let p_in_camera =
                        camera.back_project_pixel(col as u32, row as u32, depth_m[i] as f64);
                    let p = world_from_camera.transform_point(&p_in_camera);
                    let lo = ((p - Vec3::repeat(trunc)) / block).map(f64::floor);
                    let hi = ((p + Vec3::repeat(trunc)) / block).map(f64::floor);
                    for bz in lo.z as i64..=hi.z as i64 {
                        for by in lo.y as i64..=hi.y as i64 {
                            for bx in lo.x as i64..=hi.x as i64 {
                                out.push([bx, by, bz]);
                            }
                        }
                    }
                }
                out
            })
            .collect();
        if let Some(far) = keys
            .iter()
            .find(|c| c.iter().any(|v| v.abs() > MAX_BLOCK_COORD))
        {
            return Err(SurfaceError::OutOfRange(format!(
                "a depth point falls in block {far:?}, beyond the ±{MAX_BLOCK_COORD} block range of the volume"
            )));
        }
        let mut keys: Vec<[i32; 3]> = keys.into_iter().map(|c| c.map(|v| v as i32)).collect();
        keys.par_sort_unstable();
        keys.dedup();
        let mut ids: Vec<u32> = keys.into_iter().map(|c| self.block_or_insert(c)).collect();
        ids.sort_unstable();
        Ok(ids)
    }

    /// Projects each voxel of the touched blocks and updates it.
    fn update_blocks(
        &mut self,
        touched: &[u32],
        depth_m: &[f32],
        weights: &[f32],
        camera: &PinholeCamera,
        world_from_camera: &Se3,
        rgb: Option<(&[u8], u32, u32)>,
    ) {
        let camera_from_world = world_from_camera.inverse();
        let rot = camera_from_world.rotation.matrix();
        let vs = self.config.voxel_size_m;
        let trunc = self.derived.truncation_m as f32;
        let max_weight = self.config.max_weight;
        let rgb = rgb.filter(|_| self.config.integrate_color);
        let w = camera.width as usize;
        let (w_f, h_f) = (camera.width as f64, camera.height as f64);
        let mut is_touched = vec![false; self.blocks.len()];
        for &i in touched {
            is_touched[i as usize] = true;
        }
        // Voxel steps in the camera frame.
        let step = [rot.column(0) * vs, rot.column(1) * vs, rot.column(2) * vs];
        self.blocks
            .par_iter_mut()
            .zip(is_touched.par_iter())
            .filter(|(_, t)| **t)
            .for_each(|(block, _)| {
                let base = Vec3::new(
                    block.coords[0] as f64,
                    block.coords[1] as f64,
                    block.coords[2] as f64,
                ) * (BLOCK_EDGE as f64 * vs);
                let base_in_camera = camera_from_world.transform_point(&base);
                for v in 0..BLOCK_VOXELS {
                    let (x, y, z) = (
                        v % BLOCK_EDGE,
                        (v / BLOCK_EDGE) % BLOCK_EDGE,
                        v / (BLOCK_EDGE * BLOCK_EDGE),
                    );
                    let p = base_in_camera
                        + step[0] * x as f64
                        + step[1] * y as f64
                        + step[2] * z as f64;
                    if p.z <= 0.0 {
                        continue;
                    }
                    let u = camera.fx * p.x / p.z + camera.cx;
                    let vv = camera.fy * p.y / p.z + camera.cy;
                    if !(u >= 0.0 && vv >= 0.0 && u < w_f && vv < h_f) {
                        continue;
                    }
                    let pix = u as usize + w * vv as usize;
                    let wr = weights[pix];
                    if wr <= 0.0 {
                        continue;
                    }
                    let sdf = depth_m[pix] - p.z as f32;
                    if sdf < -trunc {
                        continue;
                    }
                    let tsdf = (sdf / trunc).min(1.0);
                    let w_old = block.weight[v];
                    let w_new = (w_old + wr).min(max_weight);
                    let wr_eff = w_new - w_old;
                    if wr_eff <= 0.0 {
                        continue;
                    }
                    block.tsdf[v] = (block.tsdf[v] * w_old + tsdf * wr_eff) / w_new;
                    block.weight[v] = w_new;
                    if let Some((px, rw, rh)) = rgb {
                        let cu = ((u / w_f * rw as f64) as usize).min(rw as usize - 1);
                        let cv = ((vv / h_f * rh as f64) as usize).min(rh as usize - 1);
                        let o = 3 * (cu + rw as usize * cv);
                        let c = &mut block.color[v];
                        for k in 0..3 {
                            let mixed = (c[k] as f32 * w_old + px[o + k] as f32 * wr_eff) / w_new;
                            c[k] = mixed.round().clamp(0.0, 255.0) as u8;
                        }
                    }
                }
            });
    }
}
