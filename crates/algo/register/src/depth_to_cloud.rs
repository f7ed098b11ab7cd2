//! Depth map to an oriented, coloured, downsampled point cloud in the camera
//! frame: the first step of every registration edge.
//!
//! Steps, in order: validity and range filtering, flying-pixel removal at
//! depth edges, optional crop to a pixel region of interest, back-projection
//! with the intrinsics scaled to the depth map, optional crop to a sphere
//! around the scan target (the surface the camera is aimed at: a scan keeps
//! the ear near the image centre), colour lookup in the RGB image,
//! voxel downsampling (Open3D's voxel averaging; coarser beyond a periphery
//! radius around the scan target when one is set), PCA normals oriented towards
//! the camera centre.

use crate::error::RegisterError;
use f2e_geom::{
    NormalConfig, PinholeCamera, PointCloud, Vec3, estimate_normals_and_variation_indexed,
    orient_normals_towards, voxel_downsample,
};

/// A pixel rectangle of the depth map: columns `col_min..col_max`, rows
/// `row_min..row_max` (end exclusive), in depth-map pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PixelRoi {
    /// First column kept.
    pub col_min: u32,
    /// One past the last column kept.
    pub col_max: u32,
    /// First row kept.
    pub row_min: u32,
    /// One past the last row kept.
    pub row_max: u32,
}

/// How a depth map becomes a cloud.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthToCloudConfig {
    /// Depths below this are discarded, metres. Default 0.05 m.
    pub min_depth_m: f64,
    /// Depths above this are discarded, metres. Default 0.5 m (ear scans
    /// happen at 0.1-0.3 m).
    pub max_depth_m: f64,
    /// A pixel whose depth differs from any valid 4-neighbour by more than
    /// this fraction of its own depth is a flying pixel at a depth edge and is
    /// dropped. 0 disables the filter. Default 0.02 (4 mm at 0.2 m).
    pub flying_pixel_max_jump_ratio: f64,
    /// Keep only this pixel rectangle of the depth map. Default: everything.
    pub roi: Option<PixelRoi>,
    /// Keep only points within this distance of the scan target, metres; 0
    /// keeps everything. The target is the point on the optical axis at the
    /// median valid depth of the central window (see
    /// `target_window_fraction`): the ear the camera is aimed at. Default
    /// 110 mm: a whole adult ear (50–75 mm long) with the side of the head
    /// around it. TrueDepth's depth noise is spatially correlated (2-3 mm
    /// patches on the skin), so a pose is only as good as the number of
    /// independent patches the clouds hold: more area helps, finer voxels
    /// hardly do (see `periphery_radius_m`). Measured on the 96 simulated
    /// recordings of `simulate-dataset` (camera ATE median / mean, mm): a 50
    /// mm ball 0.157 / 0.176, 70 mm 0.116 / 0.134, 90 mm 0.106 / 0.120, all
    /// at 1 mm voxels; 110 mm with the default voxels 0.104 / 0.117.
    pub target_crop_radius_m: f64,
    /// Side of the central window that locates the scan target, as a fraction
    /// of the image's width and height. Default 0.2.
    pub target_window_fraction: f64,
    /// Voxel edge for downsampling, metres; 0 keeps every pixel. Default
    /// 1.5 mm: in a 70 mm ball, 1.5 mm voxels cost 0.004 mm of ATE median
    /// against 1 mm ones (median / mean 0.120 / 0.140 mm) for about two
    /// thirds of the trajectory's time.
    pub voxel_size_m: f64,
    /// Beyond this distance from the scan target the cloud is downsampled
    /// with `periphery_voxel_size_m` instead of `voxel_size_m`, metres; 0
    /// uses `voxel_size_m` everywhere (and so does a cloud without the target
    /// crop). Default 70 mm: the ear and its surroundings at the finer
    /// voxels, the rest of the head coarser, where it still adds independent
    /// noise patches at a third of the points.
    pub periphery_radius_m: f64,
    /// Voxel edge beyond `periphery_radius_m`, metres. Default 2.5 mm. The
    /// normals there are fitted over `normal.radius_m` widened by this over
    /// `voxel_size_m` (5 mm with the defaults), to as many neighbours.
    pub periphery_voxel_size_m: f64,
    /// Neighbourhood of the normal fit (after downsampling).
    pub normal: NormalConfig,
    /// Points whose normal neighbourhood's surface variation (`λ0 / (λ0 +
    /// λ1 + λ2)`, 0 on a plane, 1/3 for isotropic scatter) exceeds this are
    /// dropped, beyond `smooth_radius_m` of the scan target only (none
    /// without the target crop; the ear's folds, which global
    /// registration's features describe, stay; so do points with too few
    /// neighbours for a fit): rough returns that
    /// are no surface, above all hair, which covers much of a 110 mm ball
    /// around the ear. 1 keeps every point. Applied to the whole cloud, the
    /// filter made FPFH + RANSAC fail on 3 of 4 seeds of a pair it
    /// registers on every seed without it (`cli/tests/register.rs`, its
    /// lengths scaled by 0.75). Default 0.04: on the whole cloud it took
    /// 1.2 % of the points of a simulated frame's cloud without hair (the
    /// skin with TrueDepth's noise lies below it), 48 % of one with hair
    /// (frame 30 of rob31's robot and rob1's free-hand scans). With the
    /// simulator's hair layer (`[noise.hair]`, UNVERIFIED: half the hair
    /// pixels lost, the rest 6 mm off the scalp with 2 mm of scatter), on
    /// robot and free-hand scans of three subjects the camera ATE was 8.6
    /// times (geometric mean; up to 12) what it is without hair, 2.0 times
    /// (up to 3.5) with this filter; without hair the filter changes it by
    /// 1.01 times (0.99-1.03), on the 96 recordings of `simulate-dataset`
    /// by nothing (median ratio 1.00; medians 0.094 mm robot, 0.100 mm
    /// free-hand, with and without). On the whole cloud, thresholds 0.1, 0.04 and
    /// 0.02 gave 4.2, 1.8 and 1.6 times with hair, 1.00, 1.02 and 1.10
    /// without (`bench/robustness/RESULTS.md`, session 23).
    pub max_surface_variation: f64,
    /// Within this distance of the scan target no point is dropped as
    /// rough, metres (the ear: an adult pinna is 50-75 mm long). Default 40
    /// mm. Judging only beyond 70 mm (the periphery) left rob31's hairy
    /// robot scan at ATE 0.389 mm (0.216 with 40 mm, 0.796 without the
    /// filter).
    pub smooth_radius_m: f64,
}

impl Default for DepthToCloudConfig {
    fn default() -> Self {
        Self {
            min_depth_m: 0.05,
            max_depth_m: 0.5,
            flying_pixel_max_jump_ratio: 0.02,
            roi: None,
            target_crop_radius_m: 0.11,
            target_window_fraction: 0.2,
            voxel_size_m: 0.0015,
            periphery_radius_m: 0.07,
            periphery_voxel_size_m: 0.0025,
            normal: NormalConfig::default(),
            max_surface_variation: 0.04,
            smooth_radius_m: 0.04,
        }
    }
}

impl DepthToCloudConfig {
    /// Checks ranges: `0 <= min < max`, a non-negative jump ratio and voxel
    /// size, a positive normal radius and neighbour count.
    pub fn validate(&self) -> Result<(), RegisterError> {
        let bad = |m: String| Err(RegisterError::InvalidConfig(m));
        if !(self.min_depth_m >= 0.0 && self.max_depth_m > self.min_depth_m) {
            return bad(format!(
                "depth range [{}, {}] m must satisfy 0 <= min < max",
                self.min_depth_m, self.max_depth_m
            ));
        }
        if !(self.flying_pixel_max_jump_ratio >= 0.0) {
            return bad(format!(
                "flying_pixel_max_jump_ratio {} must be >= 0",
                self.flying_pixel_max_jump_ratio
            ));
        }
        if !(self.target_crop_radius_m >= 0.0 && self.target_crop_radius_m.is_finite()) {
            return bad(format!(
                "target_crop_radius_m {} must be >= 0",
                self.target_crop_radius_m
            ));
        }
        if !(self.target_window_fraction > 0.0 && self.target_window_fraction <= 1.0) {
            return bad(format!(
                "target_window_fraction {} must be in (0, 1]",
                self.target_window_fraction
            ));
        }
        if !(self.voxel_size_m >= 0.0 && self.voxel_size_m.is_finite()) {
            return bad(format!("voxel_size_m {} must be >= 0", self.voxel_size_m));
        }
        if !(self.smooth_radius_m >= 0.0 && self.smooth_radius_m.is_finite()) {
            return Err(RegisterError::InvalidConfig(format!(
                "smooth_radius_m {} must be >= 0",
                self.smooth_radius_m
            )));
        }
        if !(self.max_surface_variation >= 0.0 && self.max_surface_variation <= 1.0) {
            return Err(RegisterError::InvalidConfig(format!(
                "max_surface_variation {} must be in [0, 1]",
                self.max_surface_variation
            )));
        }
        if !(self.periphery_radius_m >= 0.0 && self.periphery_radius_m.is_finite()) {
            return bad(format!(
                "periphery_radius_m {} must be >= 0",
                self.periphery_radius_m
            ));
        }
        if self.periphery_radius_m > 0.0
            && !(self.periphery_voxel_size_m > 0.0 && self.periphery_voxel_size_m.is_finite())
        {
            return bad(format!(
                "periphery_voxel_size_m {} must be > 0",
                self.periphery_voxel_size_m
            ));
        }
        if !(self.normal.radius_m > 0.0) || self.normal.max_neighbors < 3 {
            return bad(format!(
                "normal radius {} m must be > 0 and max_neighbors {} >= 3",
                self.normal.radius_m, self.normal.max_neighbors
            ));
        }
        if let Some(r) = self.roi
            && (r.col_min >= r.col_max || r.row_min >= r.row_max)
        {
            return bad(format!("empty region of interest {r:?}"));
        }
        Ok(())
    }
}

/// Back-projects `depth_m` (`width` x `height`, row-major, z-depth in metres,
/// invalid pixels NaN, inf or 0) into a cloud in the camera frame, with
/// normals towards the camera and, when `rgb` is given, colours in [0, 1]
/// (the JPEG's sRGB values / 255). `camera` may be referred to any size with
/// the depth map's aspect ratio; it is scaled to the depth map. `rgb` is an
/// RGB8 image (`data`, `width`, `height`) covering the depth map's field
/// of view, of any size (the depth size, a multiple of it, integer or not,
/// or smaller); each point takes the mean colour of the image pixels behind
/// its depth pixel (at least one).
pub fn depth_to_cloud(
    depth_m: &[f32],
    width: u32,
    height: u32,
    camera: &PinholeCamera,
    rgb: Option<(&[u8], u32, u32)>,
    config: &DepthToCloudConfig,
) -> Result<PointCloud, RegisterError> {
    config.validate()?;
    let (w, h) = (width as usize, height as usize);
    if w == 0 || h == 0 {
        return Err(RegisterError::Empty("depth map"));
    }
    if depth_m.len() != w * h {
        return Err(RegisterError::SizeMismatch {
            what: "depth map samples",
            got: depth_m.len().to_string(),
            expected: format!("{width}x{height} = {}", w * h),
        });
    }
    camera.validate()?;
    let camera = camera.scaled_to(width, height);
    let color_scale = rgb.map(|img| color_scale(img, width, height)).transpose()?;
    let valid = valid_mask(depth_m, w, h, config);
    let (c0, c1, r0, r1) = match config.roi {
        Some(r) => (
            r.col_min.min(width) as usize,
            r.col_max.min(width) as usize,
            r.row_min.min(height) as usize,
            r.row_max.min(height) as usize,
        ),
        None => (0, w, 0, h),
    };
    let target = if config.target_crop_radius_m > 0.0 {
        Some(scan_target(depth_m, &valid, w, h, &camera, config)?)
    } else {
        None
    };
    let r2 = config.target_crop_radius_m.powi(2);
    // Points beyond the periphery radius go to the second cloud.
    let p2 = match target {
        Some(_) if config.periphery_radius_m > 0.0 => config.periphery_radius_m.powi(2),
        _ => f64::INFINITY,
    };
    // Room for every valid pixel in each part: no regrowth while pushing
    // (pages never written cost nothing).
    let most = valid.iter().filter(|&&v| v).count();
    let with_room = || (Vec::with_capacity(most), Vec::new());
    let mut parts = [with_room(), with_room()];
    for row in r0..r1 {
        for col in c0..c1 {
            let i = row * w + col;
            if !valid[i] {
                continue;
            }
            let p = camera.back_project_pixel(col as u32, row as u32, depth_m[i] as f64);
            let d2 = target.map_or(0.0, |t| (p - t).norm_squared());
            if d2 > r2 {
                continue;
            }
            let (points, colors) = &mut parts[usize::from(d2 > p2)];
            points.push(p);
            if let (Some((data, _, _)), Some(scale)) = (rgb, &color_scale) {
                colors.push(block_mean_color(data, scale, col, row));
            }
        }
    }
    if parts.iter().all(|(points, _)| points.is_empty()) {
        return Err(RegisterError::Empty(
            "depth map after range, validity, flying-pixel and region filtering",
        ));
    }
    // Each part gets its normals from its own points, the periphery's over
    // a neighbourhood widened with its voxels (the same neighbour count;
    // without core downsampling, to two periphery voxels at least).
    let widen = if config.voxel_size_m > 0.0 {
        config.periphery_voxel_size_m / config.voxel_size_m
    } else {
        2.0 * config.periphery_voxel_size_m / config.normal.radius_m
    }
    .max(1.0);
    let mut cloud: Option<PointCloud> = None;
    // Rough points are judged beyond `smooth_radius_m` of the scan target
    // only: the ear's own folds are what global registration's features
    // describe. Without a target (no crop) nothing is judged.
    let judged =
        |p: &Vec3| target.is_some_and(|t| (p - t).norm_squared() > config.smooth_radius_m.powi(2));
    for (((points, colors), voxel_m), radius_scale) in parts
        .into_iter()
        .zip([config.voxel_size_m, config.periphery_voxel_size_m])
        .zip([1.0, widen])
    {
        if points.is_empty() {
            continue;
        }
        let mut part = PointCloud::from_points(points);
        if rgb.is_some() {
            part.colors = Some(colors);
        }
        if voxel_m > 0.0 {
            part = voxel_downsample(&part, voxel_m)?;
        }
        let normal = NormalConfig {
            radius_m: config.normal.radius_m * radius_scale,
            ..config.normal
        };
        let (mut normals, variation): (Vec<Vec3>, Vec<f64>) =
            estimate_normals_and_variation_indexed(&part, &normal)
                .into_iter()
                .unzip();
        orient_normals_towards(&part.points, &mut normals, &Vec3::zeros());
        part.normals = Some(normals);
        // A point without enough neighbours for a fit (NaN) is not judged.
        let rough: Vec<bool> = variation
            .iter()
            .zip(&part.points)
            .map(|(&v, p)| v > config.max_surface_variation && judged(p))
            .collect();
        if rough.contains(&true) {
            part = part.filter_indices(|i| !rough[i]);
        }
        cloud = Some(match cloud {
            None => part,
            Some(mut core) => {
                core.points.extend(part.points);
                if let (Some(c), Some(p)) = (&mut core.normals, part.normals) {
                    c.extend(p);
                }
                if let (Some(c), Some(p)) = (&mut core.colors, part.colors) {
                    c.extend(p);
                }
                core
            }
        });
    }
    cloud.ok_or(RegisterError::Empty("depth map after downsampling"))
}

/// The scan target in the camera frame: the point on the optical axis at the
/// median valid depth of the central window.
fn scan_target(
    depth_m: &[f32],
    valid: &[bool],
    w: usize,
    h: usize,
    camera: &PinholeCamera,
    config: &DepthToCloudConfig,
) -> Result<Vec3, RegisterError> {
    let f = config.target_window_fraction;
    let (hw, hh) = (
        ((w as f64 * f * 0.5).ceil() as usize).max(1),
        ((h as f64 * f * 0.5).ceil() as usize).max(1),
    );
    let (cc, cr) = (w / 2, h / 2);
    let mut depths: Vec<f32> = (cr.saturating_sub(hh)..(cr + hh).min(h))
        .flat_map(|r| (cc.saturating_sub(hw)..(cc + hw).min(w)).map(move |c| r * w + c))
        .filter(|&i| valid[i])
        .map(|i| depth_m[i])
        .collect();
    // At least 1 % of the window must see the target, or there is none to crop to.
    if depths.len() * 100 < 4 * hw * hh {
        return Err(RegisterError::Empty(
            "central window of the depth map (no scan target to crop around; set target_crop_radius_m = 0 to keep the whole frame)",
        ));
    }
    let mid = depths.len() / 2;
    let (_, z, _) = depths.select_nth_unstable_by(mid, f32::total_cmp);
    Ok(camera.back_project(camera.cx, camera.cy, *z as f64))
}

/// Valid, in range, and not a flying pixel.
fn valid_mask(depth_m: &[f32], w: usize, h: usize, config: &DepthToCloudConfig) -> Vec<bool> {
    let in_range = |z: f32| {
        let z = z as f64;
        z.is_finite() && z > 0.0 && z >= config.min_depth_m && z <= config.max_depth_m
    };
    let ratio = config.flying_pixel_max_jump_ratio;
    let mut valid = vec![false; w * h];
    for row in 0..h {
        let line = &depth_m[row * w..(row + 1) * w];
        // The rows above and below, where there are (else this row again:
        // a pixel never jumps from itself).
        let above = &depth_m[row.saturating_sub(1) * w..][..w];
        let below = &depth_m[(row + 1).min(h - 1) * w..][..w];
        for (col, (&z, v)) in line.iter().zip(&mut valid[row * w..]).enumerate() {
            if !in_range(z) {
                continue;
            }
            if ratio <= 0.0 {
                *v = true;
                continue;
            }
            let max_jump = ratio * z as f64;
            // A valid neighbour (finite, positive) more than `max_jump` away;
            // `&`, not `&&`: no branch per neighbour.
            let jumps =
                |zj: f32| (zj > 0.0) & (zj < f32::INFINITY) & (((zj - z) as f64).abs() > max_jump);
            let left = line[col.saturating_sub(1)];
            let right = line[(col + 1).min(w - 1)];
            *v = !(jumps(left) | jumps(right) | jumps(above[col]) | jumps(below[col]));
        }
    }
    valid
}

/// The RGB image's size over the depth map's along each axis: the image
/// covers the depth map's field of view (as the TSDF assumes), at any size:
/// an integer multiple (640x480 depth with a 1920x1440 frame), a
/// non-integer one (a 1600x1200 frame), or even smaller.
fn color_scale(
    (data, iw, ih): (&[u8], u32, u32),
    width: u32,
    height: u32,
) -> Result<ColorScale, RegisterError> {
    if iw == 0 || ih == 0 {
        return Err(RegisterError::SizeMismatch {
            what: "RGB image",
            got: format!("{iw}x{ih}"),
            expected: "a non-empty image".into(),
        });
    }
    let (sx, sy) = (iw as f64 / width as f64, ih as f64 / height as f64);
    if data.len() != 3 * iw as usize * ih as usize {
        return Err(RegisterError::SizeMismatch {
            what: "RGB image bytes",
            got: data.len().to_string(),
            expected: format!("3 x {iw} x {ih} = {}", 3 * iw as usize * ih as usize),
        });
    }
    Ok(ColorScale {
        x: sx,
        y: sy,
        width: iw as usize,
        height: ih as usize,
    })
}

/// Image pixels per depth pixel along each axis, and the image size.
#[derive(Clone, Copy, Debug)]
struct ColorScale {
    x: f64,
    y: f64,
    width: usize,
    height: usize,
}

impl ColorScale {
    /// The image pixels `[start, end)` behind depth pixels `i` along an
    /// axis of `scale` and image length `len`: `⌊i s⌋ .. ⌊(i + 1) s⌋`, at
    /// least one (for an integer factor `s`, the `s` x `s` block).
    fn span(i: usize, scale: f64, len: usize) -> (usize, usize) {
        let start = ((i as f64 * scale) as usize).min(len - 1);
        let end = (((i + 1) as f64 * scale) as usize).clamp(start + 1, len);
        (start, end)
    }
}

/// Mean RGB in [0, 1] of the image block behind depth pixel (`col`, `row`).
fn block_mean_color(data: &[u8], scale: &ColorScale, col: usize, row: usize) -> [f32; 3] {
    let (x0, x1) = ColorScale::span(col, scale.x, scale.width);
    let (y0, y1) = ColorScale::span(row, scale.y, scale.height);
    let mut acc = [0u32; 3];
    for y in y0..y1 {
        for x in x0..x1 {
            let k = 3 * (y * scale.width + x);
            for (a, &v) in acc.iter_mut().zip(&data[k..k + 3]) {
                *a += v as u32;
            }
        }
    }
    let n = ((x1 - x0) * (y1 - y0)) as f32 * 255.0;
    [acc[0] as f32 / n, acc[1] as f32 / n, acc[2] as f32 / n]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> PinholeCamera {
        PinholeCamera::new(100.0, 100.0, 20.0, 15.0, 40, 30).unwrap()
    }

    #[test]
    fn plane_back_projects_with_camera_facing_normals() {
        let depth = vec![0.2f32; 40 * 30];
        let config = DepthToCloudConfig {
            voxel_size_m: 0.0,
            target_crop_radius_m: 0.0,
            ..Default::default()
        };
        let c = depth_to_cloud(&depth, 40, 30, &camera(), None, &config).unwrap();
        assert_eq!(c.len(), 1200);
        // Pixel (0, 0) centre (0.5, 0.5): x = (0.5 - 20) * 0.2 / 100.
        let p = c.points[0];
        assert!((p.x - (-19.5 * 0.002)).abs() < 1e-9 && (p.y - (-14.5 * 0.002)).abs() < 1e-9);
        for n in c.normals.as_ref().unwrap() {
            assert!((n.z + 1.0).abs() < 1e-6, "normal {n:?} should be -z");
        }
    }

    #[test]
    fn target_crop_keeps_a_sphere_around_the_aimed_at_surface() {
        // A 0.3 m wall with a 0.2 m box face in the middle: the target is on
        // the box face, every kept point is within the radius of it, and the
        // points beyond it (most of the wall) are gone.
        let cam = PinholeCamera {
            fx: 100.0,
            fy: 100.0,
            cx: 50.0,
            cy: 40.0,
            width: 100,
            height: 80,
        };
        let mut depth = vec![0.3f32; 100 * 80];
        for row in 30..50 {
            for col in 40..60 {
                depth[row * 100 + col] = 0.2;
            }
        }
        let config = DepthToCloudConfig {
            voxel_size_m: 0.0,
            target_crop_radius_m: 0.03,
            ..Default::default()
        };
        let c = depth_to_cloud(&depth, 100, 80, &cam, None, &config).unwrap();
        let target = Vec3::new(0.0, 0.0, 0.2);
        assert!(c.points.iter().all(|p| (p - target).norm() <= 0.03 + 1e-12));
        let all = depth_to_cloud(
            &depth,
            100,
            80,
            &cam,
            None,
            &DepthToCloudConfig {
                target_crop_radius_m: 0.0,
                ..config.clone()
            },
        )
        .unwrap();
        let brute = all
            .points
            .iter()
            .filter(|p| (*p - target).norm() <= 0.03)
            .count();
        assert_eq!(c.len(), brute);
        assert!(
            brute > 100 && brute < all.len() / 4,
            "{brute} of {}",
            all.len()
        );
        // Nothing valid in the central window: a clear error, not a guess.
        for row in 20..60 {
            for col in 30..70 {
                depth[row * 100 + col] = f32::NAN;
            }
        }
        let err = depth_to_cloud(&depth, 100, 80, &cam, None, &config).unwrap_err();
        assert!(err.to_string().contains("central window"), "{err}");
    }

    #[test]
    fn the_periphery_is_downsampled_coarser_and_the_core_is_untouched() {
        // A plane tilted by 26.6 degrees (z = 0.2 + x / 2) about 0.2 m away,
        // about 1 mm per pixel: 1 mm voxels within 20 mm of the target, 3 mm
        // beyond it up to the 50 mm crop.
        let cam = PinholeCamera::new(200.0, 200.0, 60.0, 60.0, 120, 120).unwrap();
        let depth: Vec<f32> = (0..120 * 120)
            .map(|i| {
                let u = (i % 120) as f64 + 0.5;
                (0.2 / (1.0 - 0.5 * (u - 60.0) / 200.0)) as f32
            })
            .collect();
        let true_normal = Vec3::new(0.5, 0.0, -1.0).normalize();
        let fine = DepthToCloudConfig {
            voxel_size_m: 0.001,
            target_crop_radius_m: 0.05,
            periphery_radius_m: 0.0,
            ..Default::default()
        };
        let mixed = DepthToCloudConfig {
            periphery_radius_m: 0.02,
            periphery_voxel_size_m: 0.003,
            ..fine.clone()
        };
        let a = depth_to_cloud(&depth, 120, 120, &cam, None, &fine).unwrap();
        let b = depth_to_cloud(&depth, 120, 120, &cam, None, &mixed).unwrap();
        let target = Vec3::new(0.0, 0.0, 0.2);
        let near =
            |c: &PointCloud, r: f64| c.points.iter().filter(|p| (*p - target).norm() < r).count();
        // Well inside the core the clouds agree point for point (the voxel
        // grids are the same; only voxels cut by the 20 mm sphere differ).
        let core = |c: &PointCloud| {
            let mut v: Vec<[i64; 3]> = c
                .points
                .iter()
                .filter(|p| (*p - target).norm() < 0.018)
                .map(|p| [0, 1, 2].map(|k| (p[k] * 1e9).round() as i64))
                .collect();
            v.sort_unstable();
            v
        };
        assert_eq!(core(&a), core(&b));
        // The ring from 22 mm to 50 mm holds about (1/3)² as many points
        // (more on the tilted plane: a 3 mm voxel spans several 1 mm ones).
        let ring = |c: &PointCloud| near(c, 0.05) - near(c, 0.022);
        let ratio = ring(&b) as f64 / ring(&a) as f64;
        assert!((0.07..0.25).contains(&ratio), "ring ratio {ratio}");
        assert!(b.points.iter().all(|p| (p - target).norm() <= 0.05 + 1e-3));
        // The ring's normals are fitted over a neighbourhood as wide in
        // voxels as the core's: every one is the plane's.
        let normals = b.normals.as_ref().unwrap();
        assert_eq!(normals.len(), b.len());
        let worst = normals
            .iter()
            .map(|n| n.dot(&true_normal).clamp(-1.0, 1.0).acos().to_degrees())
            .fold(0.0, f64::max);
        assert!(worst < 2.0, "a normal {worst} degrees off the plane's");
        // A bad periphery voxel is an error when the periphery is on.
        let bad = DepthToCloudConfig {
            periphery_voxel_size_m: 0.0,
            ..mixed
        };
        assert!(depth_to_cloud(&depth, 120, 120, &cam, None, &bad).is_err());
    }

    #[test]
    fn rough_returns_are_dropped_away_from_the_ear_and_smooth_skin_is_kept() {
        // A plane 0.2 m away whose right half scatters by +-3 mm (hair), the
        // left half by +-0.2 mm (skin noise): 1 mm per pixel. The core is
        // the 10 mm around the scan target (the image centre).
        let cam = PinholeCamera::new(200.0, 200.0, 60.0, 60.0, 120, 120).unwrap();
        let mut state = 12345u64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let depth: Vec<f32> = (0..120 * 120)
            .map(|i| {
                let rough = i % 120 >= 60;
                (0.2 + uniform() * if rough { 6e-3 } else { 0.4e-3 }) as f32
            })
            .collect();
        let all = DepthToCloudConfig {
            voxel_size_m: 0.0015,
            target_crop_radius_m: 0.2,
            periphery_radius_m: 0.0,
            smooth_radius_m: 0.01,
            flying_pixel_max_jump_ratio: 0.0,
            max_surface_variation: 1.0,
            ..Default::default()
        };
        let filtered = DepthToCloudConfig {
            max_surface_variation: DepthToCloudConfig::default().max_surface_variation,
            ..all.clone()
        };
        let a = depth_to_cloud(&depth, 120, 120, &cam, None, &all).unwrap();
        let b = depth_to_cloud(&depth, 120, 120, &cam, None, &filtered).unwrap();
        let target = Vec3::new(0.0, 0.0, 0.2);
        let count = |c: &PointCloud, right: bool, lo: f64, hi: f64| {
            c.points
                .iter()
                .filter(|p| {
                    let d = (*p - target).norm();
                    (p.x > 0.002) == right && p.x.abs() > 0.002 && d >= lo && d < hi
                })
                .count()
        };
        // The smooth half stays (bar its border with the rough one), the
        // rough half goes beyond the core and stays in it.
        assert!(count(&b, false, 0.0, 1.0) as f64 > 0.95 * count(&a, false, 0.0, 1.0) as f64);
        assert!((count(&b, true, 0.015, 1.0) as f64) < 0.2 * count(&a, true, 0.015, 1.0) as f64);
        assert_eq!(count(&b, true, 0.0, 0.009), count(&a, true, 0.0, 0.009));
        assert!(count(&a, true, 0.0, 0.009) > 10);
        assert_eq!(b.normals.as_ref().map(Vec::len), Some(b.len()));
        let bad = DepthToCloudConfig {
            max_surface_variation: f64::NAN,
            ..all
        };
        assert!(depth_to_cloud(&depth, 120, 120, &cam, None, &bad).is_err());
    }

    #[test]
    fn flying_pixels_range_and_roi_are_removed() {
        let mut depth = vec![0.2f32; 40 * 30];
        for row in 0..30 {
            for col in 20..40 {
                depth[row * 40 + col] = 0.3;
            }
        }
        depth[0] = f32::NAN;
        depth[1] = 0.0;
        depth[2] = 0.9;
        let config = DepthToCloudConfig {
            voxel_size_m: 0.0,
            target_crop_radius_m: 0.0,
            ..Default::default()
        };
        let c = depth_to_cloud(&depth, 40, 30, &camera(), None, &config).unwrap();
        // Columns 19 and 20 are flying (0.1 m jump), three pixels are
        // invalid or out of range, and the out-of-range 0.9 m reading makes
        // its two valid neighbours (pixels 3 and 42) flying too.
        assert_eq!(c.len(), 1200 - 60 - 3 - 2);
        let roi = DepthToCloudConfig {
            roi: Some(PixelRoi {
                col_min: 0,
                col_max: 10,
                row_min: 5,
                row_max: 10,
            }),
            ..config
        };
        assert_eq!(
            depth_to_cloud(&depth, 40, 30, &camera(), None, &roi)
                .unwrap()
                .len(),
            50
        );
    }

    /// The flying-pixel rule as stated, pixel by pixel with bounds checks:
    /// the reference for the branch-free row loop of `valid_mask`.
    fn valid_mask_by_the_rule(
        depth: &[f32],
        w: usize,
        h: usize,
        c: &DepthToCloudConfig,
    ) -> Vec<bool> {
        let ok = |z: f32| z.is_finite() && z > 0.0;
        let in_range = |z: f32| ok(z) && z as f64 >= c.min_depth_m && z as f64 <= c.max_depth_m;
        (0..w * h)
            .map(|i| {
                let (row, col, z) = (i / w, i % w, depth[i]);
                let mut neighbours = Vec::new();
                if col > 0 {
                    neighbours.push(i - 1);
                }
                if col + 1 < w {
                    neighbours.push(i + 1);
                }
                if row > 0 {
                    neighbours.push(i - w);
                }
                if row + 1 < h {
                    neighbours.push(i + w);
                }
                let max_jump = c.flying_pixel_max_jump_ratio * z as f64;
                in_range(z)
                    && (c.flying_pixel_max_jump_ratio <= 0.0
                        || !neighbours
                            .iter()
                            .any(|&j| ok(depth[j]) && ((depth[j] - z) as f64).abs() > max_jump))
            })
            .collect()
    }

    #[test]
    fn the_valid_mask_follows_the_flying_pixel_rule_everywhere() {
        let mut next = f2e_geom::testing::lcg(5);
        for (w, h) in [(1, 1), (1, 7), (9, 1), (2, 2), (23, 17)] {
            // Depths around 0.2 m with steps, and invalid samples of every kind.
            let depth: Vec<f32> = (0..w * h)
                .map(|_| match (next() * 12.0) as u32 {
                    0 => f32::NAN,
                    1 => 0.0,
                    2 => f32::INFINITY,
                    3 => -0.2,
                    4 => 0.9,
                    5 => 0.3,
                    _ => 0.2 + 0.004 * next() as f32,
                })
                .collect();
            for ratio in [0.0, 0.02, 0.5] {
                let config = DepthToCloudConfig {
                    flying_pixel_max_jump_ratio: ratio,
                    ..Default::default()
                };
                assert_eq!(
                    valid_mask(&depth, w, h, &config),
                    valid_mask_by_the_rule(&depth, w, h, &config),
                    "{w}x{h}, ratio {ratio}"
                );
            }
        }
    }

    #[test]
    fn colours_come_from_the_matching_block_of_a_larger_image() {
        let depth = vec![0.2f32; 40 * 30];
        let mut img = vec![0u8; 80 * 60 * 3];
        for y in 0..60 {
            for x in 0..80 {
                img[3 * (y * 80 + x)] = if x < 40 { 255 } else { 0 };
                img[3 * (y * 80 + x) + 1] = if (x + y) % 2 == 0 { 255 } else { 0 };
            }
        }
        let config = DepthToCloudConfig {
            voxel_size_m: 0.0,
            target_crop_radius_m: 0.0,
            ..Default::default()
        };
        let c = depth_to_cloud(&depth, 40, 30, &camera(), Some((&img, 80, 60)), &config).unwrap();
        let colors = c.colors.unwrap();
        assert_eq!(colors[0], [1.0, 0.5, 0.0]);
        assert_eq!(colors[39], [0.0, 0.5, 0.0]);
        // An empty image, or one whose bytes do not match its size: errors.
        assert!(depth_to_cloud(&depth, 40, 30, &camera(), Some((&[], 0, 0)), &config).is_err());
        assert!(depth_to_cloud(&depth, 40, 30, &camera(), Some((&img, 70, 60)), &config).is_err());
        // A smaller image: each depth pixel takes the one image pixel behind it.
        let small: Vec<u8> = (0..20 * 15).flat_map(|i| [(i % 20) as u8, 0, 0]).collect();
        let c = depth_to_cloud(&depth, 40, 30, &camera(), Some((&small, 20, 15)), &config).unwrap();
        let colors = c.colors.unwrap();
        assert_eq!(colors[5][0], 2.0 / 255.0);
        assert_eq!(colors[6][0], 3.0 / 255.0);
    }

    /// An image 2.5 times the depth map (a 1600x1200 frame with 640x480
    /// depth): each depth pixel takes the mean of the image pixels behind
    /// it, `⌊2.5 i⌋ .. ⌊2.5 (i + 1)⌋` along each axis.
    #[test]
    fn colours_come_from_the_pixels_behind_at_a_non_integer_scale() {
        let depth = vec![0.2f32; 40 * 30];
        let (w, h) = (100usize, 75usize);
        let mut img = vec![0u8; w * h * 3];
        for y in 0..h {
            for x in 0..w {
                img[3 * (y * w + x)] = (x % 256) as u8;
                img[3 * (y * w + x) + 1] = (y % 256) as u8;
            }
        }
        let config = DepthToCloudConfig {
            voxel_size_m: 0.0,
            target_crop_radius_m: 0.0,
            ..Default::default()
        };
        let c = depth_to_cloud(&depth, 40, 30, &camera(), Some((&img, 100, 75)), &config).unwrap();
        let colors = c.colors.unwrap();
        let mean = |a: usize, b: usize| (a..b).sum::<usize>() as f32 / (b - a) as f32 / 255.0;
        // Depth pixel (1, 0): image columns 2..5 (x = 2, 3, 4), rows 0..2.
        assert_eq!(colors[1][0], mean(2, 5));
        assert_eq!(colors[1][1], mean(0, 2));
        // Depth pixel (39, 29): columns 97..100, rows 72..75.
        assert_eq!(colors[40 * 30 - 1][0], mean(97, 100));
        assert_eq!(colors[40 * 30 - 1][1], mean(72, 75));
    }

    #[test]
    fn bad_input_is_an_error() {
        let cam = camera();
        let cfg = DepthToCloudConfig::default();
        let nan = vec![f32::NAN; 40 * 30];
        assert!(matches!(
            depth_to_cloud(&nan, 40, 30, &cam, None, &cfg),
            Err(RegisterError::Empty(_))
        ));
        assert!(depth_to_cloud(&nan[..10], 40, 30, &cam, None, &cfg).is_err());
        assert!(depth_to_cloud(&[], 0, 0, &cam, None, &cfg).is_err());
        let bad = DepthToCloudConfig {
            min_depth_m: 1.0,
            max_depth_m: 0.5,
            ..cfg
        };
        assert!(depth_to_cloud(&nan, 40, 30, &cam, None, &bad).is_err());
    }
}
