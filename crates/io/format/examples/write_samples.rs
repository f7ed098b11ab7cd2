//! Writes one sample of every output format into a folder, to open in
//! MeshLab, a slicer, Open3D or evo: `octahedron_{binary,ascii}.ply`,
//! `cloud.ply`, `octahedron.stl`, `octahedron.3mf`, `trajectory.tum`.
//!
//! `cargo run -p f2e_io --example write_samples -- <folder>`

use f2e_geom::{PointCloud, Se3, So3, TriangleMesh, Vec3};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .ok_or("usage: write_samples <folder>")?,
    );
    std::fs::create_dir_all(&dir)?;
    let r = 0.012;
    let vertices = vec![
        Vec3::new(r, 0.0, 0.0),
        Vec3::new(-r, 0.0, 0.0),
        Vec3::new(0.0, r, 0.0),
        Vec3::new(0.0, -r, 0.0),
        Vec3::new(0.0, 0.0, r),
        Vec3::new(0.0, 0.0, -r),
    ];
    let triangles = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    let mut mesh = TriangleMesh::new(vertices, triangles);
    mesh.compute_vertex_normals();
    mesh.colors = Some(
        (0..6)
            .map(|i| [i as f32 / 5.0, 0.5, 1.0 - i as f32 / 5.0])
            .collect(),
    );
    f2e_io::write_ply_mesh(&dir.join("octahedron_binary.ply"), &mesh, true)?;
    f2e_io::write_ply_mesh(&dir.join("octahedron_ascii.ply"), &mesh, false)?;
    let cloud = PointCloud {
        points: mesh.vertices.clone(),
        normals: mesh.normals.clone(),
        colors: mesh.colors.clone(),
    };
    f2e_io::write_ply_cloud(&dir.join("cloud.ply"), &cloud, true)?;
    f2e_io::write_stl(&dir.join("octahedron.stl"), &mesh)?;
    f2e_io::write_3mf(&dir.join("octahedron.3mf"), &[("octahedron", &mesh)])?;
    let poses: Vec<(f64, Se3)> = (0..10)
        .map(|i| {
            (
                i as f64 * 0.1,
                Se3::new(
                    So3::rot_z(0.1 * i as f64),
                    Vec3::new(0.01 * i as f64, 0.0, 0.3),
                ),
            )
        })
        .collect();
    f2e_io::write_tum(&dir.join("trajectory.tum"), &poses)?;
    println!("wrote samples to {}", dir.display());
    Ok(())
}
