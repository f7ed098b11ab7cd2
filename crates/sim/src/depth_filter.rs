//! iOS depth filtering (`AVCaptureDepthDataOutput.isFilteringEnabled`, on by
//! default in AVFoundation): the model of [`DepthFilterConfig`] applied to
//! a stream of sensed depth maps, in the order they are taken. Apple says
//! only that filtering fills holes and smooths spatially and temporally,
//! guided by the colour image, and that it "may not suit computer vision";
//! what it does at a depth edge, in a hole or on a moving surface is our
//! guess (UNVERIFIED), made to be as unkind as a plausible filter would be:
//! filled holes take a colour-weighted mix of the depths around them, so a
//! hole between a rim and the skin behind it becomes a surface that is not
//! there.

use crate::config::DepthFilterConfig;
use f2e_io::RgbImage;
use rayon::prelude::*;

/// The filter's state across frames: the previous output and how many
/// frames each pixel has been held without a measurement.
pub struct DepthFilter {
    cfg: DepthFilterConfig,
    width: usize,
    height: usize,
    previous: Option<Vec<f32>>,
    held_frames: Vec<u32>,
}

impl DepthFilter {
    /// A filter for `width x height` depth maps.
    pub fn new(cfg: &DepthFilterConfig, width: u32, height: u32) -> Self {
        let (width, height) = (width as usize, height as usize);
        Self {
            cfg: cfg.clone(),
            width,
            height,
            previous: None,
            held_frames: vec![0; width * height],
        }
    }

    /// Filters the next depth map of the stream (`NaN` = no depth), guided
    /// by its colour image when given (any size covering the depth map).
    /// A map of another size passes through unchanged.
    pub fn apply(&mut self, depth: &[f32], guide: Option<&RgbImage>) -> Vec<f32> {
        let (w, h) = (self.width, self.height);
        if depth.len() != w * h {
            return depth.to_vec();
        }
        let scale = w as f64 / 640.0;
        let colours = guide_colours(guide, w, h);
        let smoothing_radius = (self.cfg.smoothing_radius_px * scale).round() as usize;
        let smoothed = self.smooth(depth, &colours, smoothing_radius);
        let blended = self.blend_with_previous(&smoothed);
        let rings = (self.cfg.fill_rings_px * scale).round() as usize;
        let out = self.fill_holes(blended, &colours, rings);
        self.previous = Some(out.clone());
        out
    }

    fn colour_weight(&self, colours: &Option<Vec<[f32; 3]>>, a: usize, b: usize) -> f32 {
        let Some(c) = colours else { return 1.0 };
        let s = self.cfg.colour_sigma_levels.max(1e-3) as f32;
        let d2: f32 = (0..3).map(|k| (c[a][k] - c[b][k]).powi(2)).sum();
        (-d2 / (2.0 * s * s)).exp()
    }

    /// Edge-preserving joint bilateral smoothing of the valid pixels.
    fn smooth(&self, depth: &[f32], colours: &Option<Vec<[f32; 3]>>, radius: usize) -> Vec<f32> {
        let (w, h) = (self.width, self.height);
        if radius == 0 {
            return depth.to_vec();
        }
        let sigma_s = (radius as f32 / 1.5).max(0.5);
        let frac = self.cfg.smoothing_range_fraction as f32;
        let mut out = vec![f32::NAN; w * h];
        out.par_chunks_mut(w).enumerate().for_each(|(r, row)| {
            for (c, px) in row.iter_mut().enumerate() {
                let i = r * w + c;
                let z = depth[i];
                if !z.is_finite() {
                    continue;
                }
                let (mut sum, mut weight) = (0.0f32, 0.0f32);
                for rr in r.saturating_sub(radius)..(r + radius + 1).min(h) {
                    for cc in c.saturating_sub(radius)..(c + radius + 1).min(w) {
                        let j = rr * w + cc;
                        let zn = depth[j];
                        if !zn.is_finite() || (zn - z).abs() > frac * z.max(zn) {
                            continue;
                        }
                        let d2 = ((rr as f32 - r as f32).powi(2) + (cc as f32 - c as f32).powi(2))
                            / (2.0 * sigma_s * sigma_s);
                        let wgt = (-d2).exp() * self.colour_weight(colours, i, j);
                        sum += wgt * zn;
                        weight += wgt;
                    }
                }
                *px = sum / weight;
            }
        });
        out
    }

    /// The per-pixel blend with the previous output (no motion
    /// compensation) and the hold of pixels that dropped out.
    fn blend_with_previous(&mut self, current: &[f32]) -> Vec<f32> {
        let Some(previous) = &self.previous else {
            return current.to_vec();
        };
        let alpha = self.cfg.temporal_weight.clamp(0.0, 0.95) as f32;
        let frac = self.cfg.temporal_max_change_fraction as f32;
        let hold = self.cfg.hold_frames;
        current
            .iter()
            .zip(previous)
            .zip(self.held_frames.iter_mut())
            .map(|((&z, &zp), held)| {
                if z.is_finite() {
                    *held = 0;
                    if zp.is_finite() && (zp - z).abs() <= frac * z {
                        alpha * zp + (1.0 - alpha) * z
                    } else {
                        z
                    }
                } else if zp.is_finite() && *held < hold {
                    *held += 1;
                    zp
                } else {
                    f32::NAN
                }
            })
            .collect()
    }

    /// Grows holes shut one ring at a time: each pixel without depth next to
    /// one with takes the colour-weighted mean of its valid 8-neighbours.
    /// The region beyond range is no exception: silhouettes grow by as many
    /// rings into it (filtered TrueDepth maps have no holes at all).
    fn fill_holes(
        &self,
        mut depth: Vec<f32>,
        colours: &Option<Vec<[f32; 3]>>,
        rings: usize,
    ) -> Vec<f32> {
        let (w, h) = (self.width, self.height);
        for _ in 0..rings {
            let current = &depth;
            let next: Vec<f32> = (0..w * h)
                .into_par_iter()
                .map(|i| {
                    let z = current[i];
                    if z.is_finite() {
                        return z;
                    }
                    let (r, c) = (i / w, i % w);
                    let (mut sum, mut weight) = (0.0f32, 0.0f32);
                    for rr in r.saturating_sub(1)..(r + 2).min(h) {
                        for cc in c.saturating_sub(1)..(c + 2).min(w) {
                            let j = rr * w + cc;
                            if current[j].is_finite() {
                                let wgt = self.colour_weight(colours, i, j).max(1e-6);
                                sum += wgt * current[j];
                                weight += wgt;
                            }
                        }
                    }
                    if weight > 0.0 { sum / weight } else { f32::NAN }
                })
                .collect();
            let changed = next
                .iter()
                .zip(&depth)
                .any(|(a, b)| a.is_finite() != b.is_finite());
            depth = next;
            if !changed {
                break;
            }
        }
        depth
    }
}

/// The guide's colour at each depth pixel's centre (nearest colour pixel).
fn guide_colours(guide: Option<&RgbImage>, w: usize, h: usize) -> Option<Vec<[f32; 3]>> {
    let g = guide?;
    let (gw, gh) = (g.width as usize, g.height as usize);
    if gw < w || gh < h || g.rgb.len() != gw * gh * 3 {
        return None;
    }
    Some(
        (0..w * h)
            .map(|i| {
                let (r, c) = (i / w, i % w);
                let gx = ((c as f64 + 0.5) * gw as f64 / w as f64) as usize;
                let gy = ((r as f64 + 0.5) * gh as f64 / h as f64) as usize;
                let k = (gy.min(gh - 1) * gw + gx.min(gw - 1)) * 3;
                [g.rgb[k] as f32, g.rgb[k + 1] as f32, g.rgb[k + 2] as f32]
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on() -> DepthFilterConfig {
        DepthFilterConfig {
            enabled: true,
            ..DepthFilterConfig::default()
        }
    }

    /// A 640x24 step (the filter's sizes are pixels at 640 width): the left
    /// half at 0.20 m, the right at 0.25 m, a hole of
    /// `hole` columns on the edge.
    fn step(hole: usize) -> Vec<f32> {
        let (w, h) = (640, 24);
        (0..w * h)
            .map(|i| {
                let c = i % w;
                if c >= 320 && c < 320 + hole {
                    f32::NAN
                } else if c < 320 {
                    0.20
                } else {
                    0.25
                }
            })
            .collect()
    }

    #[test]
    fn holes_are_filled_between_the_surfaces_around_them() {
        let mut f = DepthFilter::new(&on(), 640, 24);
        let out = f.apply(&step(6), None);
        assert!(out.iter().all(|z| z.is_finite()), "a 6-px hole is filled");
        // Rows are alike; the filled columns take the depths of the rims
        // they grow from, the near side's near, the far side's far.
        let row = &out[12 * 640..13 * 640];
        for c in 320..326 {
            assert!(row[c] >= 0.2 && row[c] <= 0.25, "col {c}: {}", row[c]);
            assert!(row[c] <= row[c + 1], "col {c}");
        }
        assert!((row[320] - 0.2).abs() < 1e-6 && (row[325] - 0.25).abs() < 1e-6);
        // An edge without a hole stays an edge (no mixing across 5 cm).
        let mut g = DepthFilter::new(&on(), 640, 24);
        let sharp = g.apply(&step(0), None);
        assert!((sharp[12 * 640 + 319] - 0.20).abs() < 1e-6);
        assert!((sharp[12 * 640 + 320] - 0.25).abs() < 1e-6);
    }

    #[test]
    fn wide_holes_stay_open_and_a_filter_that_is_off_in_rings_fills_none() {
        let cfg = DepthFilterConfig {
            fill_rings_px: 2.0,
            ..on()
        };
        let out = DepthFilter::new(&cfg, 640, 24).apply(&step(10), None);
        let row = &out[12 * 640..13 * 640];
        assert!(row[320].is_finite() && row[321].is_finite());
        assert!(row[324].is_nan(), "the middle of a 10-px hole stays open");
        let none = DepthFilterConfig {
            fill_rings_px: 0.0,
            ..on()
        };
        let out = DepthFilter::new(&none, 640, 24).apply(&step(4), None);
        assert!(out[12 * 640 + 321].is_nan());
    }

    #[test]
    fn smoothing_lowers_the_noise_and_time_blends_and_holds() {
        let (w, h) = (640, 24);
        // A flat wall with alternating +-1 mm noise.
        let noisy: Vec<f32> = (0..w * h)
            .map(|i| {
                0.2 + if (i / w + i % w) % 2 == 0 {
                    1e-3
                } else {
                    -1e-3
                }
            })
            .collect();
        let cfg = DepthFilterConfig {
            temporal_weight: 0.0,
            ..on()
        };
        let out = DepthFilter::new(&cfg, w as u32, h as u32).apply(&noisy, None);
        let i = 12 * w + 20;
        assert!((out[i] - 0.2).abs() < 0.5e-3, "{}", out[i]);
        // Temporal: a small change is blended, a large one taken as is; a
        // dropout is held for `hold_frames`, then filled from the rim only
        // if it is small.
        let mut f = DepthFilter::new(&on(), w as u32, h as u32);
        f.apply(&vec![0.2; w * h], None);
        let out = f.apply(&vec![0.201; w * h], None);
        assert!((out[i] - 0.2005).abs() < 1e-5, "{}", out[i]);
        let out = f.apply(&vec![0.3; w * h], None);
        assert!((out[i] - 0.3).abs() < 1e-6);
        let blank = vec![f32::NAN; w * h];
        assert!((f.apply(&blank, None)[i] - 0.3).abs() < 1e-6);
        assert!((f.apply(&blank, None)[i] - 0.3).abs() < 1e-6);
        assert!(
            f.apply(&blank, None)[i].is_nan(),
            "held for two frames only"
        );
    }

    #[test]
    fn colour_guides_the_fill_towards_the_like_coloured_side() {
        let (w, h) = (640, 24);
        let guide = RgbImage {
            width: w as u32,
            height: h as u32,
            rgb: (0..w * h)
                .flat_map(|i| {
                    if i % w < 324 {
                        [200u8, 150, 130]
                    } else {
                        [40, 40, 40]
                    }
                })
                .collect(),
        };
        // A 7-px hole: its middle column is reached from both rims at once.
        let out = DepthFilter::new(&on(), w as u32, h as u32).apply(&step(7), Some(&guide));
        let unguided = DepthFilter::new(&on(), w as u32, h as u32).apply(&step(7), None);
        let c = 12 * w + 323; // skin-coloured, like the near side
        assert!((unguided[c] - 0.225).abs() < 1e-4, "{}", unguided[c]);
        assert!((out[c] - 0.2).abs() < 1e-3, "{}", out[c]);
    }
}
