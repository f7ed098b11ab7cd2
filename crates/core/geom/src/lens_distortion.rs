//! Apple's radial lens distortion model (`AVCameraCalibrationData`).
//!
//! TrueDepth depth maps and the colour images they come with are *not*
//! rectified: both carry the colour camera's lens distortion (domain-facts
//! §1). iOS describes it with a distortion centre and two tables of radial
//! magnifications `m`, sampled evenly from radius 0 to `r_max`, the distance
//! from the centre to the farthest image corner; between samples `m` is
//! linear, beyond `r_max` it is the last sample; a point `p` maps to
//! `c + (p − c)(1 + m(|p − c|))`. Which table does what (Apple's header):
//!
//! - `lensDistortionLookupTable` ([`LensDistortion::lookup_table`]) takes a
//!   point of the rectilinear (undistorted, pinhole) image to where the lens
//!   puts it in the distorted image: [`LensDistortion::distort`]. Rectifying
//!   an image walks the rectilinear output and reads the distorted input there.
//! - `inverseLensDistortionLookupTable` ([`LensDistortion::inverse_lookup_table`])
//!   takes a point of the distorted image (a depth pixel as captured) to the
//!   rectilinear image, where the pinhole intrinsics hold: [`LensDistortion::undistort`].
//!
//! Pixel coordinates are Apple's corner-origin ones (see [`crate::camera`]),
//! and the centre is given at a reference size (the intrinsics'
//! `intrinsicMatrixReferenceDimensions`), so the model scales with the image
//! as the intrinsics do ([`LensDistortion::scaled_to`]).

use crate::error::GeomError;

/// A radially symmetric lens distortion at an image of `width` x `height`
/// pixels.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LensDistortion {
    /// Distortion centre `(x, y)`, pixels from the image's top-left corner
    /// (`lensDistortionCenter`).
    pub center_px: [f64; 2],
    /// Width of the image the centre refers to, pixels.
    pub width: f64,
    /// Height of the image the centre refers to, pixels.
    pub height: f64,
    /// Magnifications from the rectilinear image to the distorted one
    /// (`lensDistortionLookupTable`), at radii `i / (n − 1) · r_max`.
    pub lookup_table: Vec<f64>,
    /// Magnifications from the distorted image to the rectilinear one
    /// (`inverseLensDistortionLookupTable`), at the same radii.
    pub inverse_lookup_table: Vec<f64>,
}

/// Radii the numeric inversion of a table bisects to: far below a
/// micro-pixel on any real image.
const INVERSION_STEPS: usize = 60;

impl LensDistortion {
    /// Builds and validates a model. `inverse_lookup_table` may be `None`
    /// (an app that saved one table): it is then computed from
    /// `lookup_table` by inverting the radial map at each sample radius.
    pub fn new(
        center_px: [f64; 2],
        width: f64,
        height: f64,
        lookup_table: Vec<f64>,
        inverse_lookup_table: Option<Vec<f64>>,
    ) -> Result<Self, GeomError> {
        check_table("lens distortion lookup table", &lookup_table)?;
        let mut model = Self {
            center_px,
            width,
            height,
            inverse_lookup_table: Vec::new(),
            lookup_table,
        };
        model.check_geometry()?;
        model.inverse_lookup_table = match inverse_lookup_table {
            Some(t) => t,
            None => model.invert(&model.lookup_table),
        };
        check_table(
            "inverse lens distortion lookup table",
            &model.inverse_lookup_table,
        )?;
        Ok(model)
    }

    /// Checks what [`Self::new`] enforces: a centre inside a non-empty image,
    /// tables of at least 2 finite samples, each describing a radial map
    /// that grows with the radius (no fold-over: `r (1 + m(r))` increasing
    /// from sample to sample, `m > −1`).
    pub fn validate(&self) -> Result<(), GeomError> {
        self.check_geometry()?;
        check_table("lens distortion lookup table", &self.lookup_table)?;
        check_table(
            "inverse lens distortion lookup table",
            &self.inverse_lookup_table,
        )
    }

    fn check_geometry(&self) -> Result<(), GeomError> {
        let [cx, cy] = self.center_px;
        if ![cx, cy, self.width, self.height]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(GeomError::NonFinite("lens distortion centre or size"));
        }
        if !(self.width > 0.0 && self.height > 0.0) {
            return Err(GeomError::InvalidIntrinsics(format!(
                "lens distortion image size {}x{}",
                self.width, self.height
            )));
        }
        if !(cx > 0.0 && cx < self.width && cy > 0.0 && cy < self.height) {
            return Err(GeomError::InvalidIntrinsics(format!(
                "lens distortion centre ({cx}, {cy}) outside the {}x{} image",
                self.width, self.height
            )));
        }
        Ok(())
    }

    /// The same distortion for an image of `width` x `height` pixels (the
    /// centre scales with the image; the tables are relative to `r_max`).
    pub fn scaled_to(&self, width: u32, height: u32) -> Self {
        let (sx, sy) = (width as f64 / self.width, height as f64 / self.height);
        Self {
            center_px: [self.center_px[0] * sx, self.center_px[1] * sy],
            width: width as f64,
            height: height as f64,
            lookup_table: self.lookup_table.clone(),
            inverse_lookup_table: self.inverse_lookup_table.clone(),
        }
    }

    /// Distance from the centre to the farthest image corner, pixels.
    pub fn max_radius_px(&self) -> f64 {
        let [cx, cy] = self.center_px;
        let dx = cx.max(self.width - cx);
        let dy = cy.max(self.height - cy);
        dx.hypot(dy)
    }

    /// Where the lens puts the rectilinear point `(u, v)`: its place in the
    /// distorted image (the lookup table).
    pub fn distort(&self, u: f64, v: f64) -> (f64, f64) {
        self.apply(&self.lookup_table, u, v)
    }

    /// The rectilinear point a point `(u, v)` of the distorted image (a
    /// pixel as captured) shows (the inverse lookup table): back-project
    /// this with the pinhole intrinsics.
    pub fn undistort(&self, u: f64, v: f64) -> (f64, f64) {
        self.apply(&self.inverse_lookup_table, u, v)
    }

    /// The largest displacement the distortion makes inside the image,
    /// pixels (at the sample radii up to the farthest corner).
    pub fn max_displacement_px(&self) -> f64 {
        let r_max = self.max_radius_px();
        let last = self.lookup_table.len().saturating_sub(1).max(1) as f64;
        self.lookup_table
            .iter()
            .enumerate()
            .map(|(i, m)| (r_max * i as f64 / last * m).abs())
            .fold(0.0, f64::max)
    }

    /// How far apart the two tables are from being each other's inverse:
    /// the largest distance, pixels, between a point and where undistorting
    /// its distorted place puts it, along a radius from the centre, where
    /// both tables are sampled (both radii within `r_max`). Tables iOS gives agree to a small fraction of a
    /// pixel; a pair from two devices or sizes does not.
    pub fn round_trip_error_px(&self) -> f64 {
        let r_max = self.max_radius_px();
        let [cx, cy] = self.center_px;
        let steps = 4 * self.lookup_table.len().max(self.inverse_lookup_table.len());
        // Only where both tables are sampled: radii up to r_max on both sides.
        (0..=steps)
            .filter_map(|i| {
                let r = r_max * i as f64 / steps as f64;
                let (u, v) = self.distort(cx + r, cy);
                ((u - cx).hypot(v - cy) <= r_max).then(|| {
                    let (u, v) = self.undistort(u, v);
                    (u - cx - r).hypot(v - cy)
                })
            })
            .fold(0.0, f64::max)
    }

    fn apply(&self, table: &[f64], u: f64, v: f64) -> (f64, f64) {
        let [cx, cy] = self.center_px;
        let (dx, dy) = (u - cx, v - cy);
        let m = magnification(table, dx.hypot(dy), self.max_radius_px());
        (cx + dx * (1.0 + m), cy + dy * (1.0 + m))
    }

    /// The table of the inverse radial map of `table`'s: at each sample
    /// radius `s` of the mapped image, the magnification `r / s − 1` of the
    /// radius `r` that `table` maps to `s` (bisection; the map increases,
    /// as [`check_table`] ensures). At `s = 0`, the limit `1 / (1 + m(0)) − 1`.
    fn invert(&self, table: &[f64]) -> Vec<f64> {
        let r_max = self.max_radius_px();
        let n = table.len();
        let forward = |r: f64| r * (1.0 + magnification(table, r, r_max));
        (0..n)
            .map(|i| {
                if i == 0 {
                    return 1.0 / (1.0 + table[0]) - 1.0;
                }
                let s = r_max * i as f64 / (n - 1) as f64;
                // Beyond r_max the magnification is constant: the map is
                // linear there, so a bracket always exists.
                let (mut lo, mut hi) = (0.0, s);
                while forward(hi) < s {
                    hi *= 2.0;
                }
                for _ in 0..INVERSION_STEPS {
                    let mid = 0.5 * (lo + hi);
                    if forward(mid) < s {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                0.5 * (lo + hi) / s - 1.0
            })
            .collect()
    }
}

/// Apple's lookup: the table's value at `r / r_max` of its length, linearly
/// interpolated; the last value at and beyond `r_max`.
fn magnification(table: &[f64], r: f64, r_max: f64) -> f64 {
    // A model built by hand (public fields) may hold fewer than the 2
    // samples `new` requires: none is no distortion, one a constant.
    let Some(last) = table.len().checked_sub(1) else {
        return 0.0;
    };
    if last == 0 {
        return table[0];
    }
    // At or beyond r_max, or a NaN radius: the last value.
    if r.partial_cmp(&r_max) != Some(std::cmp::Ordering::Less) {
        return table[last];
    }
    let x = r * last as f64 / r_max;
    let i = (x as usize).min(last - 1);
    let f = x - i as f64;
    (1.0 - f) * table[i] + f * table[i + 1]
}

fn check_table(what: &'static str, table: &[f64]) -> Result<(), GeomError> {
    if table.len() < 2 {
        return Err(GeomError::InvalidIntrinsics(format!(
            "{what}: {} samples, at least 2 needed",
            table.len()
        )));
    }
    if !table.iter().all(|m| m.is_finite()) {
        return Err(GeomError::NonFinite(what));
    }
    // The radial map r (1 + m(r)) at the sample radii i (in units of
    // r_max / (n − 1)) must increase, and m > −1 (no flip through the centre).
    let mapped = |i: usize| i as f64 * (1.0 + table[i]);
    if table.iter().any(|&m| m <= -1.0) || (1..table.len()).any(|i| mapped(i) <= mapped(i - 1)) {
        return Err(GeomError::InvalidIntrinsics(format!(
            "{what}: the radial map folds over (it must grow with the radius)"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A barrel distortion of 1.5 % at the corner, centred off the middle.
    fn barrel() -> LensDistortion {
        let table = (0..42)
            .map(|i| -0.015 * (i as f64 / 41.0).powi(2))
            .collect();
        LensDistortion::new([322.1, 236.4], 640.0, 480.0, table, None).expect("model")
    }

    #[test]
    fn the_computed_inverse_undoes_the_distortion() {
        for model in [barrel(), {
            let t = (0..20).map(|i| 0.02 * (i as f64 / 19.0).powi(3)).collect();
            LensDistortion::new([300.0, 250.0], 640.0, 480.0, t, None).expect("pincushion")
        }] {
            let mut worst: f64 = 0.0;
            for (u, v) in [
                (0.5, 0.5),
                (639.5, 479.5),
                (320.0, 240.0),
                (10.0, 400.0),
                (600.0, 30.0),
            ] {
                let (du, dv) = model.distort(u, v);
                let (uu, vv) = model.undistort(du, dv);
                worst = worst.max((uu - u).hypot(vv - v));
            }
            // The inverse table is itself piecewise linear: exact at its
            // samples, within a small fraction of a pixel between them.
            assert!(worst < 0.02, "round trip off by {worst} px");
            // Out to the corner radius, between samples: under 0.1 px.
            assert!(
                model.round_trip_error_px() < 0.1,
                "{}",
                model.round_trip_error_px()
            );
        }
        // Tables of two different lenses: far from each other's inverse.
        let mut mixed = barrel();
        mixed.inverse_lookup_table = vec![0.0; 8];
        assert!(mixed.round_trip_error_px() > 1.0);
    }

    #[test]
    fn the_lookup_follows_apples_reference_implementation() {
        let model = barrel();
        let r_max = model.max_radius_px();
        // r_max: the farthest corner from (322.1, 236.4) is (0, 480).
        assert!((r_max - 322.1f64.hypot(480.0 - 236.4)).abs() < 1e-12);
        // A point at 0.5 r_max straight right of the centre: between samples
        // 20 and 21 of 42.
        let r = 0.5 * r_max;
        let x = r * 41.0 / r_max;
        let (i, f) = (x.floor() as usize, x - x.floor());
        let m = (1.0 - f) * model.lookup_table[i] + f * model.lookup_table[i + 1];
        let (u, v) = model.distort(322.1 + r, 236.4);
        assert!((u - (322.1 + r * (1.0 + m))).abs() < 1e-9 && (v - 236.4).abs() < 1e-12);
        // Beyond r_max: the last value.
        let (u, _) = model.distort(322.1 + 2.0 * r_max, 236.4);
        assert!((u - (322.1 + 2.0 * r_max * (1.0 - 0.015))).abs() < 1e-9);
        // The centre stays put.
        assert_eq!(model.distort(322.1, 236.4), (322.1, 236.4));
    }

    #[test]
    fn scaling_moves_points_with_the_image() {
        let model = barrel();
        let half = model.scaled_to(320, 240);
        let (u, v) = model.distort(100.0, 80.0);
        let (uh, vh) = half.distort(50.0, 40.0);
        assert!((uh - 0.5 * u).abs() < 1e-9 && (vh - 0.5 * v).abs() < 1e-9);
        assert!((half.max_displacement_px() - 0.5 * model.max_displacement_px()).abs() < 1e-9);
    }

    #[test]
    fn bad_models_are_errors() {
        let ok = || (0..5).map(|i| -0.01 * i as f64 / 4.0).collect::<Vec<_>>();
        assert!(LensDistortion::new([320.0, 240.0], 640.0, 480.0, vec![0.0], None).is_err());
        assert!(
            LensDistortion::new([320.0, 240.0], 640.0, 480.0, vec![0.0, f64::NAN], None).is_err()
        );
        assert!(LensDistortion::new([700.0, 240.0], 640.0, 480.0, ok(), None).is_err());
        assert!(LensDistortion::new([320.0, 240.0], 0.0, 480.0, ok(), None).is_err());
        // A map that folds over: the radius shrinks from one sample to the next.
        let fold = vec![0.0, 0.0, -0.6, -0.7];
        assert!(LensDistortion::new([320.0, 240.0], 640.0, 480.0, fold, None).is_err());
        assert!(LensDistortion::new([320.0, 240.0], 640.0, 480.0, ok(), Some(vec![0.1])).is_err());
        assert!(LensDistortion::new([320.0, 240.0], 640.0, 480.0, ok(), None).is_ok());
    }
}
