//! The pinhole camera model of the TrueDepth depth and colour streams.
//!
//! Pixel coordinates follow Apple's `intrinsicMatrix` convention: the origin is
//! the top-left corner of the top-left pixel, so the centre of the pixel in
//! column `i`, row `j` is at `(u, v) = (i + 0.5, j + 0.5)`. With that
//! convention intrinsics scale linearly with the image size, which is how
//! iOS refers them to `intrinsicMatrixReferenceDimensions`.
//!
//! Camera frame: x right, y down, z forward (the optical axis), metres.

use crate::error::GeomError;
use crate::types::{Mat3, Vec3};

/// Pinhole intrinsics for an image of `width` x `height` pixels.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PinholeCamera {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels from the left edge of the image.
    pub cx: f64,
    /// Principal point y, pixels from the top edge of the image.
    pub cy: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl PinholeCamera {
    /// Builds and validates intrinsics: finite positive focal lengths, a
    /// principal point inside the image, a non-empty image.
    pub fn new(
        fx: f64,
        fy: f64,
        cx: f64,
        cy: f64,
        width: u32,
        height: u32,
    ) -> Result<Self, GeomError> {
        let cam = Self {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
        };
        cam.validate()?;
        Ok(cam)
    }

    /// Checks the invariants [`PinholeCamera::new`] enforces.
    pub fn validate(&self) -> Result<(), GeomError> {
        let vals = [self.fx, self.fy, self.cx, self.cy];
        if !vals.iter().all(|v| v.is_finite()) {
            return Err(GeomError::NonFinite("camera intrinsics"));
        }
        if self.width == 0 || self.height == 0 {
            return Err(GeomError::InvalidIntrinsics(format!(
                "empty image {}x{}",
                self.width, self.height
            )));
        }
        if self.fx <= 0.0 || self.fy <= 0.0 {
            return Err(GeomError::InvalidIntrinsics(format!(
                "focal lengths fx={} fy={}",
                self.fx, self.fy
            )));
        }
        if self.cx <= 0.0
            || self.cx >= self.width as f64
            || self.cy <= 0.0
            || self.cy >= self.height as f64
        {
            return Err(GeomError::InvalidIntrinsics(format!(
                "principal point ({}, {}) outside the {}x{} image",
                self.cx, self.cy, self.width, self.height
            )));
        }
        Ok(())
    }

    /// The 3x3 matrix `K`.
    pub fn matrix(&self) -> Mat3 {
        Mat3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// The same camera for an image of `width` x `height` (intrinsics scale
    /// linearly in Apple's corner-origin convention).
    pub fn scaled_to(&self, width: u32, height: u32) -> Self {
        let sx = width as f64 / self.width as f64;
        let sy = height as f64 / self.height as f64;
        Self {
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: self.cx * sx,
            cy: self.cy * sy,
            width,
            height,
        }
    }

    /// The point at z-depth `depth_m` seen at continuous pixel coordinates `(u, v)`.
    pub fn back_project(&self, u: f64, v: f64, depth_m: f64) -> Vec3 {
        Vec3::new(
            (u - self.cx) * depth_m / self.fx,
            (v - self.cy) * depth_m / self.fy,
            depth_m,
        )
    }

    /// The point at z-depth `depth_m` seen through the centre of pixel
    /// (`col`, `row`).
    pub fn back_project_pixel(&self, col: u32, row: u32, depth_m: f64) -> Vec3 {
        self.back_project(col as f64 + 0.5, row as f64 + 0.5, depth_m)
    }

    /// The unit-z ray direction `(x/z, y/z, 1)` through continuous `(u, v)`.
    pub fn ray(&self, u: f64, v: f64) -> Vec3 {
        Vec3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0)
    }

    /// Continuous pixel coordinates of a point in the camera frame, or `None`
    /// if it is not in front of the camera.
    pub fn project(&self, p_in_camera: &Vec3) -> Option<(f64, f64)> {
        if p_in_camera.z <= 0.0 || !p_in_camera.z.is_finite() {
            return None;
        }
        Some((
            self.fx * p_in_camera.x / p_in_camera.z + self.cx,
            self.fy * p_in_camera.y / p_in_camera.z + self.cy,
        ))
    }

    /// The pixel (`col`, `row`) a point falls in, if inside the image.
    pub fn project_to_pixel(&self, p_in_camera: &Vec3) -> Option<(u32, u32)> {
        let (u, v) = self.project(p_in_camera)?;
        if u < 0.0 || v < 0.0 || u >= self.width as f64 || v >= self.height as f64 {
            return None;
        }
        Some((u as u32, v as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn project_back_project_round_trip() {
        let cam = PinholeCamera::new(437.0, 437.5, 320.2, 239.7, 640, 480).unwrap();
        for (u, v, z) in [(0.5, 0.5, 0.2), (320.0, 240.0, 0.25), (639.5, 479.5, 0.4)] {
            let p = cam.back_project(u, v, z);
            let (u2, v2) = cam.project(&p).unwrap();
            assert_relative_eq!(u, u2, epsilon = 1e-9);
            assert_relative_eq!(v, v2, epsilon = 1e-9);
            assert_relative_eq!(p.z, z);
        }
    }

    #[test]
    fn scaling_preserves_rays() {
        let cam = PinholeCamera::new(437.0, 437.0, 320.0, 240.0, 640, 480).unwrap();
        let small = cam.scaled_to(320, 240);
        assert_relative_eq!(small.fx, 218.5);
        // Pixel (10, 20) at 320x240 covers pixels (20..22, 40..42) at 640x480:
        // its centre (10.5, 20.5) maps to (21, 41), the shared corner.
        let a = small.ray(10.5, 20.5);
        let b = cam.ray(21.0, 41.0);
        assert_relative_eq!(a, b, epsilon = 1e-12);
    }

    #[test]
    fn rejects_bad_intrinsics() {
        assert!(PinholeCamera::new(f64::NAN, 1.0, 1.0, 1.0, 2, 2).is_err());
        assert!(PinholeCamera::new(-1.0, 1.0, 1.0, 1.0, 2, 2).is_err());
        assert!(PinholeCamera::new(1.0, 1.0, 5.0, 1.0, 2, 2).is_err());
        assert!(PinholeCamera::new(1.0, 1.0, 1.0, 1.0, 0, 2).is_err());
        assert!(
            PinholeCamera::new(437.0, 437.0, 320.0, 240.0, 640, 480)
                .unwrap()
                .project(&Vec3::new(0.0, 0.0, -1.0))
                .is_none()
        );
    }
}
