//! A synthetic ear for tests: a pinna mound with a deep concha bowl and a
//! canal tube closed by a cap, as the open skin surface (normals skin to air).
#![allow(dead_code, clippy::unwrap_used)]

use f2e_earplug::SdfGrid;
use f2e_geom::{TriangleMesh, Vec3};

/// Landmarks of the synthetic ear (ear frame: z out of the head).
pub struct SyntheticEar {
    pub mesh: TriangleMesh,
    pub canal_entrance: Vec3,
    pub canal_axis: Vec3,
    pub canal_radius_m: f64,
    pub concha_center_xy: (f64, f64),
    /// Exact tissue field (negative inside the tissue, approximately a distance near the skin).
    pub tissue: fn(&Vec3) -> f64,
}

const MOUND_M: f64 = 0.012;
const FLOOR_M: f64 = 0.002;
const BOWL_R_M: f64 = 0.009;
const CANAL_R_M: f64 = 0.0035;

fn smooth_min(a: f64, b: f64, k: f64) -> f64 {
    let h = (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0);
    b + (a - b) * h - k * h * (1.0 - h)
}

fn height(x: f64, y: f64) -> f64 {
    let r = x.hypot(y);
    let mound = MOUND_M * (1.0 - ((r - 0.02) / 0.006).clamp(0.0, 1.0));
    let bowl = FLOOR_M + (MOUND_M - FLOOR_M + 0.001) * (r / BOWL_R_M).powi(2);
    smooth_min(mound, bowl, 0.002)
}

fn entrance() -> Vec3 {
    Vec3::new(0.004, 0.0, height(0.004, 0.0))
}

fn axis() -> Vec3 {
    Vec3::new(0.25, 0.0, -1.0).normalize()
}

/// The height field's vertical gap, scaled by its slope to approximate a
/// distance (negative below the skin).
fn skin_field(p: &Vec3) -> f64 {
    let e = 1e-5;
    let h = height(p.x, p.y);
    let gx = (height(p.x + e, p.y) - height(p.x - e, p.y)) / (2.0 * e);
    let gy = (height(p.x, p.y + e) - height(p.x, p.y - e)) / (2.0 * e);
    (p.z - h) / (1.0 + gx * gx + gy * gy).sqrt()
}

fn tissue(p: &Vec3) -> f64 {
    let skin = skin_field(p);
    let a = entrance() - axis() * 0.004;
    let b = entrance() + axis() * 0.014;
    let canal = f2e_earplug::primitives::capsule(p, &a, &b, CANAL_R_M);
    skin.max(-canal)
}

/// Depth of the bent canal's bend past the entrance, m.
pub const BEND_DEPTH_M: f64 = 0.012;

/// The inner canal's direction past the bend: 56 degrees from the outer one.
fn inner_axis() -> Vec3 {
    Vec3::new(-0.9, 0.0, -1.0).normalize()
}

/// [`tissue`] with a canal bent at [`BEND_DEPTH_M`] and seen 12 mm beyond,
/// to its cap, as a scan straight into a canal sees it.
fn tissue_bent(p: &Vec3) -> f64 {
    let skin = skin_field(p);
    let a = entrance() - axis() * 0.004;
    let bend = entrance() + axis() * BEND_DEPTH_M;
    let end = bend + inner_axis() * 0.012;
    let outer = f2e_earplug::primitives::capsule(p, &a, &bend, CANAL_R_M);
    let inner = f2e_earplug::primitives::capsule(p, &bend, &end, CANAL_R_M);
    skin.max(-outer.min(inner))
}

/// Builds the synthetic ear at `voxel_m` resolution.
pub fn synthetic_ear(voxel_m: f64) -> SyntheticEar {
    synthetic_ear_of(voxel_m, tissue)
}

/// The synthetic ear with its canal bent (see [`tissue_bent`]); the
/// landmarks are the outer canal's.
pub fn synthetic_ear_bent(voxel_m: f64) -> SyntheticEar {
    let mut ear = synthetic_ear_of(voxel_m, tissue_bent);
    // The outer canal as a scan from outside sees it: its far wall only.
    let (e, a) = (entrance(), axis());
    let m = &ear.mesh;
    let triangles = m
        .triangles
        .iter()
        .copied()
        .filter(|t| {
            let c = t.iter().map(|&i| m.vertices[i as usize]).sum::<Vec3>() / 3.0;
            let depth = (c - e).dot(&a);
            !(depth > 0.001 && depth < BEND_DEPTH_M && c.y > 0.0)
        })
        .collect();
    ear.mesh = TriangleMesh::new(ear.mesh.vertices.clone(), triangles);
    compact(&mut ear.mesh);
    ear
}

fn synthetic_ear_of(voxel_m: f64, tissue: fn(&Vec3) -> f64) -> SyntheticEar {
    let lo = Vec3::new(-0.028, -0.028, -0.024);
    let hi = Vec3::new(0.028, 0.028, 0.02);
    let mut grid = SdfGrid::sample(&lo, &hi, voxel_m, 0, tissue).unwrap();
    let closed = grid.extract().unwrap();
    // Keep the skin: drop triangles touching the box faces.
    let margin = 1.5 * voxel_m;
    let keep = |p: &Vec3| (0..3).all(|k| p[k] > lo[k] + margin && p[k] < hi[k] - margin);
    let triangles: Vec<[u32; 3]> = closed
        .triangles
        .iter()
        .copied()
        .filter(|t| t.iter().all(|&i| keep(&closed.vertices[i as usize])))
        .collect();
    let mut mesh = TriangleMesh::new(closed.vertices.clone(), triangles);
    compact(&mut mesh);
    SyntheticEar {
        mesh,
        canal_entrance: entrance(),
        canal_axis: axis(),
        canal_radius_m: CANAL_R_M,
        concha_center_xy: (0.0, 0.0),
        tissue,
    }
}

/// Drops unused vertices.
pub fn compact(mesh: &mut TriangleMesh) {
    let mut map = vec![u32::MAX; mesh.vertices.len()];
    let mut verts = Vec::new();
    for t in &mut mesh.triangles {
        for i in t.iter_mut() {
            if map[*i as usize] == u32::MAX {
                map[*i as usize] = verts.len() as u32;
                verts.push(mesh.vertices[*i as usize]);
            }
            *i = map[*i as usize];
        }
    }
    mesh.vertices = verts;
    mesh.normals = None;
}

/// Brute-force unsigned distance from `p` to `mesh`, m.
pub fn brute_distance(p: &Vec3, mesh: &TriangleMesh) -> f64 {
    (0..mesh.triangles.len())
        .map(|t| {
            let tri = mesh.triangle_vertices(t);
            (f2e_earplug::closest_point_triangle::closest_point_triangle(p, &tri).0 - p).norm()
        })
        .fold(f64::INFINITY, f64::min)
}
