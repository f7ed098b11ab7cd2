//! Casting one ray per pixel of a pinhole camera into the [`Scene`]
//! (rayon over rows). Rays go through pixel centres (Apple's corner-origin
//! convention), so the hit's z in the camera frame is the exact z-depth.

use crate::scene::Scene;
use f2e_geom::{LensDistortion, PinholeCamera, Se3, Vec3};
use rayon::prelude::*;

/// What one pixel's ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelHit {
    /// Exact z-depth, m.
    pub depth_m: f64,
    /// Hit point, world frame.
    pub p_in_world: Vec3,
    /// Triangle index in the scene mesh.
    pub triangle: u32,
    /// Barycentric coordinates of the hit.
    pub bary: (f64, f64),
    /// |cos| of the angle between the ray and the face normal.
    pub cos_incidence: f64,
}

/// One ray-cast image.
#[derive(Clone, Debug)]
pub struct RayImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Row-major hits (`None` where the ray escapes).
    pub hits: Vec<Option<PixelHit>>,
}

/// Casts the rays of `camera` at `world_from_camera` into `scene`, out to `max_depth_m`.
pub fn cast_image(
    scene: &Scene,
    camera: &PinholeCamera,
    world_from_camera: &Se3,
    max_depth_m: f64,
) -> RayImage {
    cast_image_through(scene, camera, None, world_from_camera, max_depth_m)
}

/// [`cast_image`] through a distorting lens: the pixel at `q` of the
/// captured (distorted) image sees along the pinhole ray of
/// `distortion.undistort(q)` (`distortion` at the camera's image size).
pub fn cast_image_through(
    scene: &Scene,
    camera: &PinholeCamera,
    distortion: Option<&LensDistortion>,
    world_from_camera: &Se3,
    max_depth_m: f64,
) -> RayImage {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let origin = world_from_camera.translation;
    let rot = world_from_camera.rotation;
    let mut hits = vec![None; w * h];
    hits.par_chunks_mut(w).enumerate().for_each(|(row, out)| {
        for (col, px) in out.iter_mut().enumerate() {
            let (u, v) = (col as f64 + 0.5, row as f64 + 0.5);
            let (u, v) = distortion.map_or((u, v), |d| d.undistort(u, v));
            let ray_c = camera.ray(u, v);
            let dir = rot * ray_c;
            if let Some(hit) = scene.bvh.intersect(&origin, &dir, 1e-4, max_depth_m) {
                let p = origin + dir * hit.t;
                let n = scene.face_normal(hit.triangle);
                let cos = (n.dot(&dir) / dir.norm()).abs();
                *px = Some(PixelHit {
                    depth_m: hit.t,
                    p_in_world: p,
                    triangle: hit.triangle,
                    bary: hit.bary,
                    cos_incidence: cos,
                });
            }
        }
    });
    RayImage {
        width: camera.width,
        height: camera.height,
        hits,
    }
}
