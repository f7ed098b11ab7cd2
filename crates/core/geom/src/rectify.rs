//! Rectification: a depth map or colour image resampled as the pinhole
//! camera of its intrinsics would have seen it, so that everything
//! downstream (depth to cloud, TSDF fusion, colour lookups) needs the
//! pinhole model alone. Apple's recipe: walk the rectilinear output and read
//! the distorted input where [`LensDistortion::distort`] puts each pixel.
//!
//! Depth is read bilinearly from the four pixels around that point where
//! they are all valid and agree (a smooth surface: second-order exact), and
//! from the nearest pixel otherwise, so that a depth edge stays an edge and
//! no depth is invented between a foreground and a background.

use crate::error::GeomError;
use crate::lens_distortion::LensDistortion;
use rayon::prelude::*;

/// Default largest spread of the four depths read bilinearly, relative to
/// the nearest of them (2 %: 5 mm at 25 cm, what a surface at 80° from the
/// view shows between neighbouring TrueDepth pixels; a depth edge is more).
pub const DEFAULT_MAX_RELATIVE_DEPTH_STEP: f32 = 0.02;

/// For each pixel of a rectified `width` x `height` image, where in the
/// distorted image it reads: precomputed once, so that rectifying a frame is
/// four loads and a blend per pixel.
#[derive(Clone, Debug)]
pub struct RectifyMap {
    width: u32,
    height: u32,
    /// Row-major, one per rectified pixel.
    samples: Vec<Sample>,
}

/// Where one rectified pixel reads.
#[derive(Clone, Copy, Debug)]
struct Sample {
    /// The distorted pixel whose square holds the point (`NONE` outside).
    nearest: u32,
    /// The top-left of the four pixel centres around it (`NONE` where the
    /// four are not all inside the image).
    cell: u32,
    /// Fractions towards the right and lower centres.
    fx: f32,
    fy: f32,
}

/// No pixel.
const NONE: u32 = u32::MAX;

impl RectifyMap {
    /// The map of `distortion` (at any reference size: it is scaled) for
    /// images of `width` x `height`.
    pub fn new(distortion: &LensDistortion, width: u32, height: u32) -> Self {
        let d = distortion.scaled_to(width, height);
        let (w, h) = (width as usize, height as usize);
        let samples = (0..h * w)
            .into_par_iter()
            .map(|i| {
                let (u, v) = d.distort((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
                sample_at(u, v, w, h)
            })
            .collect();
        Self {
            width,
            height,
            samples,
        }
    }

    /// Image width the map is for, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Image height the map is for, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The rectified depth map (metres; invalid pixels, NaN, infinite or not
    /// positive, read as NaN). Four valid depths whose spread is at most
    /// `max_relative_step` of the smallest are interpolated; otherwise the
    /// nearest pixel's depth is taken as it is.
    pub fn depth(&self, depth_m: &[f32], max_relative_step: f32) -> Result<Vec<f32>, GeomError> {
        self.check_len("depth map", depth_m.len(), 1)?;
        let w = self.width as usize;
        let valid = |z: f32| z.is_finite() && z > 0.0;
        Ok(self
            .samples
            .par_iter()
            .map(|s| {
                if s.nearest == NONE {
                    return f32::NAN;
                }
                let nearest = depth_m[s.nearest as usize];
                let nearest = if valid(nearest) { nearest } else { f32::NAN };
                if s.cell == NONE {
                    return nearest;
                }
                let c = s.cell as usize;
                let z = [
                    depth_m[c],
                    depth_m[c + 1],
                    depth_m[c + w],
                    depth_m[c + w + 1],
                ];
                if !z.iter().all(|&z| valid(z)) {
                    return nearest;
                }
                let lo = z[0].min(z[1]).min(z[2].min(z[3]));
                let hi = z[0].max(z[1]).max(z[2].max(z[3]));
                if hi - lo > max_relative_step * lo {
                    return nearest;
                }
                let top = z[0] + s.fx * (z[1] - z[0]);
                let bottom = z[2] + s.fx * (z[3] - z[2]);
                top + s.fy * (bottom - top)
            })
            .collect())
    }

    /// The rectified colour image (interleaved 8-bit RGB), read bilinearly
    /// (the nearest pixel along the border); black where the rectified view
    /// sees past the distorted image.
    pub fn rgb(&self, rgb: &[u8]) -> Result<Vec<u8>, GeomError> {
        self.check_len("colour image", rgb.len(), 3)?;
        let w = self.width as usize;
        let mut out = vec![0u8; rgb.len()];
        out.par_chunks_mut(3)
            .zip(self.samples.par_iter())
            .for_each(|(px, s)| {
                if s.cell == NONE {
                    if s.nearest != NONE {
                        let n = 3 * s.nearest as usize;
                        px.copy_from_slice(&rgb[n..n + 3]);
                    }
                    return;
                }
                // Fixed point: 8-bit fractions, rounded at the end.
                let c = 3 * s.cell as usize;
                let (top, bottom) = (&rgb[c..c + 6], &rgb[c + 3 * w..c + 3 * w + 6]);
                let (wx, wy) = ((s.fx * 256.0 + 0.5) as u32, (s.fy * 256.0 + 0.5) as u32);
                for (k, out) in px.iter_mut().enumerate() {
                    let t = top[k] as u32 * (256 - wx) + top[k + 3] as u32 * wx;
                    let b = bottom[k] as u32 * (256 - wx) + bottom[k + 3] as u32 * wx;
                    *out = ((t * (256 - wy) + b * wy + (1 << 15)) >> 16) as u8;
                }
            });
        Ok(out)
    }

    fn check_len(&self, what: &'static str, got: usize, channels: usize) -> Result<(), GeomError> {
        let expected = self.samples.len() * channels;
        if got != expected {
            return Err(GeomError::LengthMismatch {
                what,
                got,
                expected,
            });
        }
        Ok(())
    }
}

/// Where the point `(u, v)` of a `w` x `h` image reads: the pixel whose
/// square holds it and the four pixel centres around it, when inside.
fn sample_at(u: f64, v: f64, w: usize, h: usize) -> Sample {
    let inside = u >= 0.0 && v >= 0.0 && u < w as f64 && v < h as f64;
    let nearest = if inside {
        (v as usize * w + u as usize) as u32
    } else {
        NONE
    };
    let (gx, gy) = (u - 0.5, v - 0.5);
    let (c0, r0) = (gx.floor(), gy.floor());
    if inside && c0 >= 0.0 && r0 >= 0.0 && (c0 as usize) + 1 < w && (r0 as usize) + 1 < h {
        Sample {
            nearest,
            cell: (r0 as usize * w + c0 as usize) as u32,
            fx: (gx - c0) as f32,
            fy: (gy - r0) as f32,
        }
    } else {
        Sample {
            nearest,
            cell: NONE,
            fx: 0.0,
            fy: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::PinholeCamera;
    use crate::types::Vec3;

    fn barrel(corner: f64) -> LensDistortion {
        let table = (0..42)
            .map(|i| corner * (i as f64 / 41.0).powi(2))
            .collect();
        LensDistortion::new([321.0, 238.0], 640.0, 480.0, table, None).expect("model")
    }

    /// A tilted plane seen through a distorting lens: the depth each
    /// distorted pixel sees, as a sensor would report it.
    fn distorted_plane(d: &LensDistortion, cam: &PinholeCamera) -> Vec<f32> {
        // Plane n·p = 0.3 with n tilted 30 degrees about y.
        let n = Vec3::new(0.5, 0.0, 0.75f64.sqrt());
        let (w, h) = (cam.width, cam.height);
        (0..h)
            .flat_map(|r| (0..w).map(move |c| (c, r)))
            .map(|(c, r)| {
                let (u, v) = d.undistort(c as f64 + 0.5, r as f64 + 0.5);
                let ray = cam.ray(u, v);
                (0.3 / n.dot(&ray)) as f32
            })
            .collect()
    }

    #[test]
    fn a_rectified_plane_back_projects_onto_the_plane() {
        let cam = PinholeCamera::new(437.0, 437.0, 320.6, 239.2, 640, 480).expect("camera");
        let n = Vec3::new(0.5, 0.0, 0.75f64.sqrt());
        let d = barrel(-0.02);
        let depth = distorted_plane(&d, &cam);
        let map = RectifyMap::new(&d, 640, 480);
        let fixed = map
            .depth(&depth, DEFAULT_MAX_RELATIVE_DEPTH_STEP)
            .expect("depth");
        let off = |z: &[f32]| {
            let mut worst: f64 = 0.0;
            for r in (0..480).step_by(7) {
                for c in (0..640).step_by(7) {
                    let z = z[r * 640 + c];
                    if z.is_finite() {
                        let p = cam.back_project_pixel(c as u32, r as u32, z as f64);
                        worst = worst.max((n.dot(&p) - 0.3).abs());
                    }
                }
            }
            worst
        };
        // Read as pinhole, the raw map bends the plane by millimetres at the
        // corners; rectified, it is flat to float precision and the
        // interpolation's curvature error (micrometres).
        let (raw, rectified) = (off(&depth), off(&fixed));
        assert!(raw > 1e-3, "raw {raw}");
        assert!(rectified < 5e-6, "rectified {rectified}");
        // Barrel: the rectilinear view's corners are inside the captured
        // image (the lens pulls them in); pincushion pushes them out.
        assert!(fixed[0].is_finite() && fixed[640 * 480 - 1].is_finite());
        let pincushion = barrel(0.02);
        let out = RectifyMap::new(&pincushion, 640, 480)
            .depth(
                &distorted_plane(&pincushion, &cam),
                DEFAULT_MAX_RELATIVE_DEPTH_STEP,
            )
            .expect("depth");
        assert!(out[0].is_nan() && out[640 * 240 + 320].is_finite());
    }

    #[test]
    fn a_depth_edge_is_not_interpolated() {
        let d = barrel(-0.01);
        let (w, h) = (64, 48);
        // Left half at 0.25 m, right half at 0.40 m, a hole in the middle.
        let mut depth: Vec<f32> = (0..w * h)
            .map(|i| if i % w < w / 2 { 0.25 } else { 0.40 })
            .collect();
        depth[20 * w + 10] = f32::NAN;
        let map = RectifyMap::new(&d, w as u32, h as u32);
        let fixed = map
            .depth(&depth, DEFAULT_MAX_RELATIVE_DEPTH_STEP)
            .expect("depth");
        for z in fixed.iter().filter(|z| z.is_finite()) {
            assert!(*z == 0.25 || *z == 0.40, "{z} invented at the edge");
        }
        // The hole stays a hole the size of a pixel or two (a pixel whose
        // four neighbours take it in reads its nearest pixel instead); a
        // barrel lens leaves no rectified pixel outside the image.
        let holes = fixed.iter().filter(|z| z.is_nan()).count();
        assert!((1..=4).contains(&holes), "{holes} holes");
        assert!(map.depth(&depth[1..], 0.02).is_err());
    }

    #[test]
    fn no_distortion_changes_nothing() {
        let d = LensDistortion::new([32.0, 24.0], 64.0, 48.0, vec![0.0; 8], None).expect("model");
        let map = RectifyMap::new(&d, 64, 48);
        let depth: Vec<f32> = (0..64 * 48).map(|i| 0.2 + (i % 17) as f32 * 1e-3).collect();
        assert_eq!(map.depth(&depth, 0.02).expect("depth"), depth);
        let rgb: Vec<u8> = (0..64 * 48 * 3).map(|i| (i * 7 % 251) as u8).collect();
        assert_eq!(map.rgb(&rgb).expect("rgb"), rgb);
        assert!(map.rgb(&rgb[3..]).is_err());
    }
}
