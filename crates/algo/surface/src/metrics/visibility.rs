//! Which reference triangles the cameras could see: in front of a camera,
//! inside its image and depth range, facing it, and not occluded (a ray cast
//! from the camera reaches the triangle before anything else).

use crate::triangle_bvh::TriangleBvh;
use f2e_geom::{PinholeCamera, Se3, TriangleMesh, Vec3};
use rayon::prelude::*;

/// Settings of the visibility test.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VisibilityConfig {
    /// Nearest depth a camera measures, m.
    pub min_depth_m: f64,
    /// Farthest depth a camera measures, m.
    pub max_depth_m: f64,
    /// A triangle must face the camera with at least this cosine between its
    /// normal and the direction to the camera (the sensor drops grazing views).
    pub min_view_cosine: f64,
    /// An occluder must be at least this much nearer than the triangle, m.
    pub occlusion_tolerance_m: f64,
}

impl Default for VisibilityConfig {
    fn default() -> Self {
        Self {
            min_depth_m: 0.1,
            max_depth_m: 0.6,
            min_view_cosine: 0.15,
            occlusion_tolerance_m: 1e-5,
        }
    }
}

/// One flag per triangle of `reference`: true if at least one of the
/// `views` (camera, world_from_camera) sees its centroid. Triangles whose
/// centroid is outside `region` (centre, radius) are false.
pub fn visible_triangles(
    reference: &TriangleMesh,
    views: &[(PinholeCamera, Se3)],
    region: Option<(Vec3, f64)>,
    config: &VisibilityConfig,
) -> Vec<bool> {
    let bvh = TriangleBvh::new(reference);
    let camera_from_world: Vec<Se3> = views.iter().map(|(_, p)| p.inverse()).collect();
    (0..reference.triangles.len())
        .into_par_iter()
        .map(|t| {
            let [a, b, c] = reference.triangle_vertices(t);
            let centroid = (a + b + c) / 3.0;
            if let Some((center, radius)) = region
                && (centroid - center).norm() > radius
            {
                return false;
            }
            let normal = (b - a).cross(&(c - a));
            let len = normal.norm();
            if len <= 0.0 {
                return false;
            }
            let normal = normal / len;
            views
                .iter()
                .zip(&camera_from_world)
                .any(|((cam, world_from_camera), cfw)| {
                    let eye = world_from_camera.translation;
                    let to_eye = eye - centroid;
                    let dist = to_eye.norm();
                    if dist <= 0.0 || normal.dot(&to_eye) < config.min_view_cosine * dist {
                        return false;
                    }
                    let p = cfw.transform_point(&centroid);
                    if p.z < config.min_depth_m
                        || p.z > config.max_depth_m
                        || cam.project_to_pixel(&p).is_none()
                    {
                        return false;
                    }
                    let dir = -to_eye / dist;
                    !bvh.any_hit(&eye, &dir, 0.0, dist - config.occlusion_tolerance_m)
                })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scenes::{camera, look_at};

    fn quad(z: f64, half: f64, flip: bool) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let v = vec![
            Vec3::new(-half, -half, z),
            Vec3::new(half, -half, z),
            Vec3::new(half, half, z),
            Vec3::new(-half, half, z),
        ];
        let t = if flip {
            vec![[0, 2, 1], [0, 3, 2]]
        } else {
            vec![[0, 1, 2], [0, 2, 3]]
        };
        (v, t)
    }

    #[test]
    fn occluded_and_back_facing_triangles_are_not_visible() {
        // Camera at z = 0.3 looking down -z. A small quad at z = 0.05 facing
        // up hides the middle of a big quad at z = 0; a third quad faces away.
        let (mut v, mut t) = quad(0.0, 0.05, false);
        let (v2, t2) = quad(0.05, 0.01, false);
        let (v3, t3) = quad(-0.01, 0.2, true);
        for (vs, ts) in [(v2, t2), (v3, t3)] {
            let base = v.len() as u32;
            v.extend(vs);
            t.extend(ts.into_iter().map(|tri| tri.map(|i| i + base)));
        }
        // Split the big quad finely so that some centroids are hidden.
        let mesh = subdivide(&TriangleMesh::new(v, t), 4);
        let cam = camera(320);
        let pose = look_at(Vec3::new(0.0, 0.0, 0.3), Vec3::zeros(), Vec3::y());
        let vis = visible_triangles(&mesh, &[(cam, pose)], None, &VisibilityConfig::default());
        let mut seen_hidden = (0, 0);
        for (i, &flag) in vis.iter().enumerate() {
            let [a, b, c] = mesh.triangle_vertices(i);
            let g = (a + b + c) / 3.0;
            let facing_up = (b - a).cross(&(c - a)).z > 0.0;
            if !facing_up {
                assert!(!flag, "back-facing triangle {i} seen");
            } else if g.z.abs() < 1e-9 && g.x.abs() < 0.009 && g.y.abs() < 0.009 {
                // Under the occluder, well inside its shadow.
                assert!(!flag, "occluded triangle {i} seen");
                seen_hidden.1 += 1;
            } else if g.z.abs() < 1e-9 && (g.x.abs() > 0.02 || g.y.abs() > 0.02) {
                assert!(flag, "open triangle {i} not seen");
                seen_hidden.0 += 1;
            }
        }
        assert!(seen_hidden.0 > 10 && seen_hidden.1 > 2, "{seen_hidden:?}");
    }

    /// Splits every triangle into 4, `levels` times.
    fn subdivide(mesh: &TriangleMesh, levels: usize) -> TriangleMesh {
        let mut m = mesh.clone();
        for _ in 0..levels {
            let mut v = m.vertices.clone();
            let mut t = Vec::new();
            for tri in &m.triangles {
                let [a, b, c] = tri.map(|i| m.vertices[i as usize]);
                let base = v.len() as u32;
                v.extend([(a + b) / 2.0, (b + c) / 2.0, (c + a) / 2.0]);
                let (ab, bc, ca) = (base, base + 1, base + 2);
                t.extend([
                    [tri[0], ab, ca],
                    [ab, tri[1], bc],
                    [ca, bc, tri[2]],
                    [ab, bc, ca],
                ]);
            }
            m = TriangleMesh::new(v, t);
        }
        m
    }
}
