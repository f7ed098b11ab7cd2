//! Synthetic scenes for the tests: cameras looking at a point, and depth
//! maps of analytic spheres.

use f2e_geom::{Mat3, PinholeCamera, Se3, So3, Vec3};

/// A camera at `eye` looking at `target`, image y roughly along -`up`.
pub(crate) fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Se3 {
    let z = (target - eye).normalize();
    let x = (-up).cross(&z).normalize();
    let y = z.cross(&x);
    let r = Mat3::from_columns(&[x, y, z]);
    Se3::new(So3::from_matrix_orthonormalized(&r), eye)
}

/// A 4:3 camera with the TrueDepth-like field of view at `width`.
pub(crate) fn camera(width: u32) -> PinholeCamera {
    let height = width * 3 / 4;
    let f = 437.0 * width as f64 / 640.0;
    PinholeCamera {
        fx: f,
        fy: f,
        cx: width as f64 / 2.0,
        cy: height as f64 / 2.0,
        width,
        height,
    }
}

/// Ray length to the first hit of a sphere, if any.
pub(crate) fn ray_sphere(origin: &Vec3, dir: &Vec3, center: &Vec3, radius: f64) -> Option<f64> {
    let oc = origin - center;
    let b = oc.dot(dir);
    let c = oc.norm_squared() - radius * radius;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then_some(t)
}

/// A z-depth map of spheres `(center, radius)`; NaN where nothing is hit.
pub(crate) fn render_spheres(
    cam: &PinholeCamera,
    world_from_camera: &Se3,
    spheres: &[(Vec3, f64)],
) -> Vec<f32> {
    let mut depth = vec![f32::NAN; (cam.width * cam.height) as usize];
    let origin = world_from_camera.translation;
    for row in 0..cam.height {
        for col in 0..cam.width {
            let ray_c = cam.ray(col as f64 + 0.5, row as f64 + 0.5);
            let dir = world_from_camera.transform_vector(&ray_c.normalize());
            let hit = spheres
                .iter()
                .filter_map(|(c, r)| ray_sphere(&origin, &dir, c, *r))
                .fold(f64::INFINITY, f64::min);
            if hit.is_finite() {
                // z-depth = ray length times the cosine to the optical axis.
                depth[(col + cam.width * row) as usize] = (hit / ray_c.norm()) as f32;
            }
        }
    }
    depth
}

/// Cameras on a spherical cap of radius `distance` around `target`, looking at it.
pub(crate) fn cap_cameras(
    target: Vec3,
    axis: Vec3,
    distance: f64,
    half_angle_rad: f64,
    n: usize,
) -> Vec<Se3> {
    let axis = axis.normalize();
    let helper = if axis.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let e1 = axis.cross(&helper).normalize();
    let e2 = axis.cross(&e1);
    (0..n)
        .map(|i| {
            // A golden-angle spiral over the cap.
            let f = (i as f64 + 0.5) / n as f64;
            let theta = half_angle_rad * f.sqrt();
            let phi = i as f64 * 2.399_963;
            let dir = axis * theta.cos() + (e1 * phi.cos() + e2 * phi.sin()) * theta.sin();
            let up = if dir.cross(&e2).norm() > 0.1 { e2 } else { e1 };
            look_at(target + dir * distance, target, up)
        })
        .collect()
}
