//! Integrating one depth frame: allocate the blocks its points touch, then
//! project every voxel of those blocks into the depth map and update the
//! weighted running average (Curless & Levoy 1996, eq. 1-2).

use super::config::BLOCK_EDGE;
use super::volume::{MAX_BLOCK_COORD, TsdfVolume};
use crate::error::SurfaceError;
use f2e_geom::{PinholeCamera, Se3, Vec3, floor_to_i64};
use rayon::prelude::*;

/// Per-pixel reading weights of one frame (0 marks an unusable pixel) and
/// the largest valid depth.
fn pixel_weights(
    volume: &TsdfVolume,
    depth_m: &[f32],
    width: usize,
    height: usize,
    camera: &PinholeCamera,
) -> (Vec<f32>, f32) {
    let cfg = &volume.config;
    let (zmin, zmax) = (cfg.min_depth_m as f32, cfg.max_depth_m as f32);
    let valid = |z: f32| z.is_finite() && z >= zmin && z <= zmax;
    // Unit-z rays per column and row: a pixel's point is (rx z, ry z, z).
    let rx: Vec<f32> = (0..width)
        .map(|c| ((c as f64 + 0.5 - camera.cx) / camera.fx) as f32)
        .collect();
    let ry: Vec<f32> = (0..height)
        .map(|r| ((r as f64 + 0.5 - camera.cy) / camera.fy) as f32)
        .collect();
    // Neighbours farther apart than this along z are a depth edge, not a slope.
    let edge_jump_m = (4.0 * volume.derived.truncation_m) as f32;
    let reference = cfg.weight_reference_depth_m as f32;
    let min_cos = cfg.min_view_cosine as f32;
    let by_angle = cfg.weight_by_view_angle;
    let mut weights = vec![0f32; width * height];
    let max_depth = weights
        .par_chunks_mut(width)
        .enumerate()
        .map(|(row, out)| {
            let mut row_max = 0f32;
            let at = |c: usize, r: usize| depth_m[c + width * r];
            for (col, w) in out.iter_mut().enumerate() {
                let z = at(col, row);
                if !valid(z) {
                    continue;
                }
                let p = [rx[col] * z, ry[row] * z, z];
                let point = |c: usize, r: usize| {
                    let zn = at(c, r);
                    (valid(zn) && (zn - z).abs() <= edge_jump_m)
                        .then(|| [rx[c] * zn, ry[r] * zn, zn])
                };
                let diff = |a: Option<[f32; 3]>, b: Option<[f32; 3]>| match (a, b) {
                    (Some(a), Some(b)) => Some([a[0] - b[0], a[1] - b[1], a[2] - b[2]]),
                    (Some(a), None) => Some([a[0] - p[0], a[1] - p[1], a[2] - p[2]]),
                    (None, Some(b)) => Some([p[0] - b[0], p[1] - b[1], p[2] - b[2]]),
                    (None, None) => None,
                };
                let right = (col + 1 < width).then(|| point(col + 1, row)).flatten();
                let left = (col > 0).then(|| point(col - 1, row)).flatten();
                let down = (row + 1 < height).then(|| point(col, row + 1)).flatten();
                let up = (row > 0).then(|| point(col, row - 1)).flatten();
                let cosine = match (diff(right, left), diff(down, up)) {
                    (Some(dx), Some(dy)) => {
                        let n = [
                            dx[1] * dy[2] - dx[2] * dy[1],
                            dx[2] * dy[0] - dx[0] * dy[2],
                            dx[0] * dy[1] - dx[1] * dy[0],
                        ];
                        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
                            * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                        if len > 0.0 {
                            ((n[0] * p[0] + n[1] * p[1] + n[2] * p[2]) / len).abs()
                        } else {
                            0.0
                        }
                    }
                    // An isolated reading: no slope to judge, keep it at full weight.
                    _ => 1.0,
                };
                if cosine < min_cos {
                    continue;
                }
                let depth_factor = (reference / z) * (reference / z);
                *w = depth_factor * if by_angle { cosine } else { 1.0 };
                row_max = row_max.max(z);
            }
            row_max
        })
        .reduce(|| 0.0, f32::max);
    (weights, max_depth)
}

/// Per pixel, the nearest valid depth within `radius` pixels (a square
/// window; `INFINITY` where there is none): what the occlusion guard of
/// free-space carving compares a voxel's depth with. A separable min filter.
/// Valid means finite and in range, not weighted: the grazing readings that
/// [`pixel_weights`] drops at a silhouette still show something is there.
fn nearest_depth_around(
    volume: &TsdfVolume,
    depth_m: &[f32],
    width: usize,
    height: usize,
    radius: usize,
) -> Vec<f32> {
    let cfg = &volume.config;
    let (zmin, zmax) = (cfg.min_depth_m as f32, cfg.max_depth_m as f32);
    let valid = |z: f32| {
        if z.is_finite() && z >= zmin && z <= zmax {
            z
        } else {
            f32::INFINITY
        }
    };
    let mut rows = vec![f32::INFINITY; width * height];
    rows.par_chunks_mut(width.max(1))
        .enumerate()
        .for_each(|(r, out)| {
            let line = &depth_m[r * width..(r + 1) * width];
            for (c, o) in out.iter_mut().enumerate() {
                let (a, b) = (c.saturating_sub(radius), (c + radius).min(width - 1));
                *o = line[a..=b]
                    .iter()
                    .fold(f32::INFINITY, |m, &z| m.min(valid(z)));
            }
        });
    let mut out = vec![f32::INFINITY; width * height];
    out.par_chunks_mut(width.max(1))
        .enumerate()
        .for_each(|(r, o)| {
            let (a, b) = (r.saturating_sub(radius), (r + radius).min(height - 1));
            for line in a..=b {
                let src = &rows[line * width..(line + 1) * width];
                for (d, &s) in o.iter_mut().zip(src) {
                    *d = d.min(s);
                }
            }
        });
    out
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
        let (weights, max_depth_m) = pixel_weights(self, depth_m, w, h, camera);
        if max_depth_m <= 0.0 {
            self.frames_integrated += 1;
            return Ok(());
        }
        let touched =
            self.allocate_blocks(depth_m, &weights, w, camera, world_from_camera, max_depth_m)?;
        let guard = self.config.carve_guard_px as usize;
        let nearest = if guard > 0 {
            nearest_depth_around(self, depth_m, w, h, guard)
        } else {
            vec![f32::INFINITY; w * h]
        };
        // One cache line fetch per voxel: (depth, weight, nearest depth
        // around) side by side.
        let readings: Vec<[f32; 3]> = depth_m
            .iter()
            .zip(&weights)
            .zip(&nearest)
            .map(|((&d, &w), &n)| [d, w, n])
            .collect();
        self.update_blocks(&touched, &readings, camera, world_from_camera, rgb);
        self.frames_integrated += 1;
        self.has_color |= rgb.is_some() && self.config.integrate_color;
        Ok(())
    }

    /// Allocates the blocks the frame's truncation band passes through and
    /// returns their indices (sorted, unique). The band of a pixel is the
    /// segment of its ray within ±truncation of the reading; pixels are
    /// sampled at most half a block apart at the frame's far depth and each
    /// segment at half-block steps, so no block the band crosses is missed.
    fn allocate_blocks(
        &mut self,
        depth_m: &[f32],
        weights: &[f32],
        width: usize,
        camera: &PinholeCamera,
        world_from_camera: &Se3,
        max_depth_m: f32,
    ) -> Result<Vec<u32>, SurfaceError> {
        let trunc = self.derived.truncation_m;
        let block = self.derived.block_size_m;
        let footprint_m = max_depth_m as f64 / camera.fx.min(camera.fy);
        let stride = ((0.5 * block / footprint_m) as usize).clamp(1, 8);
        let steps = (2.0 * trunc / (0.5 * block)).ceil().max(1.0) as i64;
        let rows: Vec<usize> = (0..depth_m.len() / width.max(1)).step_by(stride).collect();
        let eye = world_from_camera.translation;
        let region = self.region;
        let mut keys: Vec<[i64; 3]> = rows
            .par_iter()
            .flat_map_iter(|&row| {
                let mut out: Vec<[i64; 3]> = Vec::new();
                let mut last = vec![[i64::MIN; 3]; steps as usize + 1];
                for col in (0..width).step_by(stride) {
                    let i = col + width * row;
                    if weights[i] <= 0.0 {
                        continue;
                    }
                    let z = depth_m[i] as f64;
                    let p_in_camera = camera.back_project_pixel(col as u32, row as u32, z);
                    let p = world_from_camera.transform_point(&p_in_camera);
                    if let Some((c, r)) = region
                        && (p - c).norm_squared() > r * r
                    {
                        continue;
                    }
                    // Along the ray, from the reading -trunc to +trunc in z.
                    let dir = (p - eye) / z;
                    for (k, seen) in last.iter_mut().enumerate() {
                        let dz = -trunc + 2.0 * trunc * k as f64 / steps as f64;
                        let q = (p + dir * dz) / block;
                        let key = [floor_to_i64(q.x), floor_to_i64(q.y), floor_to_i64(q.z)];
                        if key != *seen {
                            *seen = key;
                            out.push(key);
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
        keys.par_sort_unstable();
        keys.dedup();
        let mut ids: Vec<u32> = keys
            .into_iter()
            .map(|c| self.block_or_insert(c.map(|v| v as i32)))
            .collect();
        ids.sort_unstable();
        Ok(ids)
    }

    /// Projects each voxel of the touched blocks and updates it.
    fn update_blocks(
        &mut self,
        touched: &[u32],
        readings: &[[f32; 3]],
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
        // Voxel steps in the camera frame (f32: the voxel maths is the hot loop).
        let step: [[f32; 3]; 3] =
            std::array::from_fn(|k| std::array::from_fn(|r| (rot[(r, k)] * vs) as f32));
        let (fx, fy, cx, cy) = (
            camera.fx as f32,
            camera.fy as f32,
            camera.cx as f32,
            camera.cy as f32,
        );
        let (w_f, h_f) = (w_f as f32, h_f as f32);
        let frame = FrameProjection {
            step,
            fx,
            fy,
            cx,
            cy,
            w_f,
            h_f,
            width: w,
            trunc,
            max_weight,
            readings,
        };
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
                let b = camera_from_world.transform_point(&base);
                let base_in_camera = [b.x as f32, b.y as f32, b.z as f32];
                match rgb {
                    None => frame.update_block(block, base_in_camera, |_, _, _, _, _| {}),
                    Some((px, rw, rh)) => {
                        frame.update_block(
                            block,
                            base_in_camera,
                            |c, (u, vv), w_old, wr_eff, w_new| {
                                let cu = ((u / w_f * rw as f32) as usize).min(rw as usize - 1);
                                let cv = ((vv / h_f * rh as f32) as usize).min(rh as usize - 1);
                                let o = 3 * (cu + rw as usize * cv);
                                for k in 0..3 {
                                    let mixed =
                                        (c[k] as f32 * w_old + px[o + k] as f32 * wr_eff) / w_new;
                                    // A convex mix of bytes, so in [0, 255]: adding
                                    // one half and truncating is `round()` without
                                    // the libm call (13 % of the TSDF stage).
                                    c[k] = (mixed + 0.5) as u8;
                                }
                            },
                        )
                    }
                }
            });
    }
}

/// What the voxel update of one frame needs, in f32 (the hot loop).
struct FrameProjection<'a> {
    /// Voxel steps along world x, y, z, in the camera frame.
    step: [[f32; 3]; 3],
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    w_f: f32,
    h_f: f32,
    width: usize,
    trunc: f32,
    max_weight: f32,
    /// (depth, weight, nearest valid depth within the carve guard) per
    /// pixel; weight 0 = no reading.
    readings: &'a [[f32; 3]],
}

impl FrameProjection<'_> {
    /// Updates every voxel of `block` (origin `base_in_camera`) that sees a
    /// reading in front of it or within the truncation behind it. The test
    /// is computed without branches (a voxel that is skipped keeps its
    /// values through a select), which is what makes the loop fast: which
    /// voxels qualify is unpredictable. `color` updates the colour of a voxel
    /// that was updated, given its pixel, old weight, added weight and new weight.
    #[inline(always)]
    fn update_block(
        &self,
        block: &mut super::volume::Block,
        base_in_camera: [f32; 3],
        mut color: impl FnMut(&mut [u8; 3], (f32, f32), f32, f32, f32),
    ) {
        let step = &self.step;
        let tsdf = &mut *block.tsdf;
        let weight = &mut *block.weight;
        let colors = &mut *block.color;
        let last = self.readings.len().saturating_sub(1);
        for z in 0..BLOCK_EDGE {
            for y in 0..BLOCK_EDGE {
                let row: [f32; 3] = std::array::from_fn(|r| {
                    base_in_camera[r] + step[1][r] * y as f32 + step[2][r] * z as f32
                });
                // Pass 1, the eight voxels of the row side by side (the
                // compiler vectorises it): depth, pixel and whether it is in
                // the image. The coordinates are clamped into the image
                // before the integer conversion, so it cannot overflow.
                let mut depth_z = [0f32; BLOCK_EDGE];
                let mut uv = [[0f32; 2]; BLOCK_EDGE];
                let mut pixel = [0usize; BLOCK_EDGE];
                let mut inside = [false; BLOCK_EDGE];
                for x in 0..BLOCK_EDGE {
                    let p: [f32; 3] = std::array::from_fn(|r| row[r] + step[0][r] * x as f32);
                    let inv_z = 1.0 / p[2];
                    let u = self.fx * p[0] * inv_z + self.cx;
                    let vv = self.fy * p[1] * inv_z + self.cy;
                    inside[x] =
                        (p[2] > 0.0) & (u >= 0.0) & (vv >= 0.0) & (u < self.w_f) & (vv < self.h_f);
                    let col = u.clamp(0.0, self.w_f - 1.0) as u32 as usize;
                    let line = vv.clamp(0.0, self.h_f - 1.0) as u32 as usize;
                    pixel[x] = col + self.width * line;
                    depth_z[x] = p[2];
                    uv[x] = [u, vv];
                }
                // Pass 2, the reading and the running average.
                for x in 0..BLOCK_EDGE {
                    let v = x + BLOCK_EDGE * (y + BLOCK_EDGE * z);
                    let [depth, wr, nearest] = self.readings[pixel[x].min(last)];
                    let sdf = depth - depth_z[x];
                    // Free space only where no reading around is in front.
                    let carve = (sdf <= self.trunc) | (nearest - depth_z[x] > self.trunc);
                    let w_old = weight[v];
                    let w_new = (w_old + wr).min(self.max_weight);
                    let wr_eff = w_new - w_old;
                    // NaN depth has weight 0, so `wr > 0` also rules it out.
                    let update =
                        inside[x] & (wr > 0.0) & (sdf >= -self.trunc) & (wr_eff > 0.0) & carve;
                    let reading = (sdf / self.trunc).min(1.0);
                    let mixed = (tsdf[v] * w_old + reading * wr_eff) / w_new;
                    tsdf[v] = if update { mixed } else { tsdf[v] };
                    weight[v] = if update { w_new } else { w_old };
                    if update {
                        color(&mut colors[v], (uv[x][0], uv[x][1]), w_old, wr_eff, w_new);
                    }
                }
            }
        }
    }
}
