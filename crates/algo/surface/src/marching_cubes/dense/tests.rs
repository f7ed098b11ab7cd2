use super::*;
use crate::topology::edge_report;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn sphere_grid(n: usize, radius: f64, voxel: f64) -> (Vec<f32>, Vec3) {
    let half = (n as f64 - 1.0) * voxel / 2.0;
    let origin = Vec3::new(-half, -half, -half);
    let mut values = Vec::with_capacity(n * n * n);
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = origin + voxel * Vec3::new(x as f64, y as f64, z as f64);
                values.push((p.norm() - radius) as f32);
            }
        }
    }
    (values, origin)
}

#[test]
fn sphere_is_watertight_outward_and_accurate() {
    let (voxel, radius) = (0.001, 0.0123);
    let (values, origin) = sphere_grid(32, radius, voxel);
    let mesh = marching_cubes_dense(&values, [32; 3], origin, voxel, 0.0).unwrap();
    assert!(mesh.validate().is_ok());
    assert!(
        edge_report(&mesh).watertight_oriented(),
        "{:?}",
        edge_report(&mesh)
    );
    let volume = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
    let rel = (mesh.signed_volume_m3() - volume).abs() / volume;
    assert!(rel < 0.02, "volume off by {rel}");
    for p in &mesh.vertices {
        assert!(
            (p.norm() - radius).abs() < 0.05 * voxel,
            "vertex off the sphere by {}",
            p.norm() - radius
        );
    }
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.triangle_vertices(t);
        let n = (b - a).cross(&(c - a));
        assert!(
            n.dot(&((a + b + c) / 3.0)) > 0.0,
            "triangle {t} faces inwards"
        );
    }
}

#[test]
fn random_fields_give_closed_oriented_meshes() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for trial in 0..40 {
        let n = 4 + trial % 9;
        let dims = [n, n + 1, n + 2];
        let mut values = vec![1.0f32; dims[0] * dims[1] * dims[2]];
        for z in 1..dims[2] - 1 {
            for y in 1..dims[1] - 1 {
                for x in 1..dims[0] - 1 {
                    // Include exact zeros: they are the degenerate cases.
                    let v: f32 = rng.random_range(-1.0..1.0);
                    values[x + dims[0] * (y + dims[1] * z)] =
                        if rng.random_bool(0.1) { 0.0 } else { v };
                }
            }
        }
        let mesh = marching_cubes_dense(&values, dims, Vec3::zeros(), 0.5, 0.0).unwrap();
        let report = edge_report(&mesh);
        assert!(report.watertight_oriented(), "trial {trial}: {report:?}");
        assert!(
            mesh.signed_volume_m3() > 0.0,
            "trial {trial}: inward volume"
        );
    }
}

#[test]
fn bad_input_is_an_error() {
    let values = vec![0.0f32; 7];
    assert!(matches!(
        marching_cubes_dense(&values, [2, 2, 2], Vec3::zeros(), 1.0, 0.0),
        Err(SurfaceError::LengthMismatch { .. })
    ));
    assert!(marching_cubes_dense(&values, [7, 1, 1], Vec3::zeros(), 1.0, 0.0).is_err());
    let values = vec![0.0f32; 8];
    assert!(marching_cubes_dense(&values, [2, 2, 2], Vec3::zeros(), -1.0, 0.0).is_err());
    assert!(
        marching_cubes_dense(&values, [2, 2, 2], Vec3::new(f64::NAN, 0.0, 0.0), 1.0, 0.0).is_err()
    );
}

#[test]
fn empty_and_all_inside_grids_have_no_triangles() {
    let values = vec![1.0f32; 27];
    assert!(
        marching_cubes_dense(&values, [3; 3], Vec3::zeros(), 1.0, 0.0)
            .unwrap()
            .triangles
            .is_empty()
    );
    let values = vec![-1.0f32; 27];
    assert!(
        marching_cubes_dense(&values, [3; 3], Vec3::zeros(), 1.0, 0.0)
            .unwrap()
            .triangles
            .is_empty()
    );
}
