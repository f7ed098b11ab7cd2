//! The simulated world: head, ear and card as one mesh in the world (head)
//! frame, with its BVH, materials and the ground-truth landmarks.
//!
//! **World frame** (the head frame of `groundtruth/`): origin at the centre
//! of the head ellipsoid, x forward (towards the nose), y to the subject's
//! left, z up; gravity is −z. The right ear's outward normal is about −y,
//! the left ear's about +y. The left ear is the mirror image (y → −y) of a
//! right ear built with the left ear's own parameters.

use crate::bvh::Bvh;
use crate::ear_shape::{EarGeometry, EarShape};
use crate::head_mesh::{CardLayout, Material, build_ear_scene};
use f2e_geom::{TriangleMesh, Vec3};
use f2e_io::Side;

/// A ready-to-render scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The visible surface, world frame, with vertex normals.
    pub mesh: TriangleMesh,
    /// Material of each triangle.
    pub materials: Vec<Material>,
    /// Ray-casting hierarchy over `mesh`.
    pub bvh: Bvh,
    /// Landmarks and frames.
    pub landmarks: Landmarks,
    /// The card, if any, and how ear-frame points map to it.
    pub card: Option<CardLayout>,
    /// Which ear (for mapping world points back to the ear frame).
    pub side: Side,
    /// Ear-frame to world: `p_world = rotation · (p_ear − head_center_in_ear)` with y mirrored for the left ear.
    head_center_in_ear: Vec3,
    /// Skin tone, linear RGB.
    pub skin_rgb: [f64; 3],
}

/// Ground-truth landmarks of the ear, world frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Landmarks {
    /// Centre of the pinna on the head skin.
    pub ear_center: Vec3,
    /// Outward direction of the ear (unit).
    pub ear_outward: Vec3,
    /// Upward direction of the ear frame (unit, = world z).
    pub ear_up: Vec3,
    /// Anterior direction of the ear frame (unit, = world x).
    pub ear_forward: Vec3,
    /// Centre of the canal entrance.
    pub canal_entrance: Vec3,
    /// Canal axis, unit, pointing into the head.
    pub canal_axis: Vec3,
}

fn ear_to_world_vec(side: Side, v: &Vec3) -> Vec3 {
    // Right ear: ear x → world x, ear y → world z, ear z → world −y.
    let y = match side {
        Side::Right => -v.z,
        Side::Left => v.z,
    };
    Vec3::new(v.x, y, v.y)
}

fn world_to_ear_vec(side: Side, v: &Vec3) -> Vec3 {
    let z = match side {
        Side::Right => -v.y,
        Side::Left => v.y,
    };
    Vec3::new(v.x, v.z, z)
}

impl Scene {
    /// Builds the scene of one ear.
    pub fn build(
        shape: &EarShape,
        side: Side,
        card: bool,
        ear_edge_m: f64,
        head_edge_m: f64,
        skin_rgb: [f64; 3],
    ) -> Self {
        let geom = EarGeometry::new(shape);
        let layout = card.then(|| CardLayout::around(&geom));
        let parts = build_ear_scene(&geom, ear_edge_m, head_edge_m, layout.as_ref());
        let hc = geom.head_center;
        let to_world = |p: &Vec3| ear_to_world_vec(side, &(p - hc));
        let vertices: Vec<Vec3> = parts.vertices.iter().map(to_world).collect();
        let triangles: Vec<[u32; 3]> = match side {
            // The ear-to-world map is a rotation for the right ear ...
            Side::Right => parts.triangles.clone(),
            // ... and a reflection for the left one, which flips the winding.
            Side::Left => parts.triangles.iter().map(|t| [t[0], t[2], t[1]]).collect(),
        };
        let mut mesh = TriangleMesh::new(vertices, triangles);
        mesh.compute_vertex_normals();
        let bvh = Bvh::build(&mesh);
        let landmarks = Landmarks {
            ear_center: to_world(&Vec3::zeros()),
            ear_outward: ear_to_world_vec(side, &Vec3::z()),
            ear_up: ear_to_world_vec(side, &Vec3::y()),
            ear_forward: ear_to_world_vec(side, &Vec3::x()),
            canal_entrance: to_world(&geom.canal_entrance),
            canal_axis: ear_to_world_vec(side, &geom.canal_axis()),
        };
        Self {
            mesh,
            materials: parts.materials,
            bvh,
            landmarks,
            card: layout,
            side,
            head_center_in_ear: hc,
            skin_rgb,
        }
    }

    /// A scene from an external mesh (already in metres, world frame), with
    /// the ear's centre and outward direction given by the user.
    pub fn from_mesh(
        mut mesh: TriangleMesh,
        side: Side,
        ear_center: Vec3,
        ear_outward: Vec3,
        skin_rgb: [f64; 3],
    ) -> Self {
        mesh.compute_vertex_normals();
        let bvh = Bvh::build(&mesh);
        let out = ear_outward.normalize();
        let up0 = Vec3::z() - out * out.z;
        let up = if up0.norm() > 1e-6 {
            up0.normalize()
        } else {
            Vec3::x()
        };
        let forward = up.cross(&out);
        let forward = if side == Side::Left {
            -forward
        } else {
            forward
        };
        let materials = vec![Material::Skin; mesh.triangles.len()];
        Self {
            landmarks: Landmarks {
                ear_center,
                ear_outward: out,
                ear_up: up,
                ear_forward: forward,
                canal_entrance: ear_center,
                canal_axis: -out,
            },
            mesh,
            materials,
            bvh,
            card: None,
            side,
            head_center_in_ear: Vec3::zeros(),
            skin_rgb,
        }
    }

    /// The triangles of one material as a mesh of their own (unused vertices
    /// dropped), normals recomputed.
    pub fn mesh_of(&self, material: Material) -> TriangleMesh {
        let mut remap = vec![u32::MAX; self.mesh.vertices.len()];
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for (t, m) in self.mesh.triangles.iter().zip(&self.materials) {
            if *m != material {
                continue;
            }
            let mut tri = [0u32; 3];
            for (k, &v) in t.iter().enumerate() {
                let r = &mut remap[v as usize];
                if *r == u32::MAX {
                    *r = vertices.len() as u32;
                    vertices.push(self.mesh.vertices[v as usize]);
                }
                tri[k] = *r;
            }
            triangles.push(tri);
        }
        let mut mesh = TriangleMesh::new(vertices, triangles);
        mesh.compute_vertex_normals();
        mesh
    }

    /// A world point in the ear frame (for texturing the card).
    pub fn world_to_ear(&self, p: &Vec3) -> Vec3 {
        world_to_ear_vec(self.side, p) + self.head_center_in_ear
    }

    /// The interpolated unit normal of a hit.
    pub fn hit_normal(&self, triangle: u32, bary: (f64, f64)) -> Vec3 {
        let t = self.mesh.triangles[triangle as usize];
        match &self.mesh.normals {
            Some(n) => {
                let (u, v) = bary;
                let m =
                    n[t[0] as usize] * (1.0 - u - v) + n[t[1] as usize] * u + n[t[2] as usize] * v;
                m.try_normalize(1e-12).unwrap_or(Vec3::z())
            }
            None => self.face_normal(triangle),
        }
    }

    /// The geometric unit normal of a triangle.
    pub fn face_normal(&self, triangle: u32) -> Vec3 {
        let [a, b, c] = self.mesh.triangle_vertices(triangle as usize);
        (b - a)
            .cross(&(c - a))
            .try_normalize(1e-30)
            .unwrap_or(Vec3::z())
    }
}
