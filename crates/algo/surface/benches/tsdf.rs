//! TSDF integration + marching cubes of 100 frames of 640x480 depth, at
//! 0.5 mm and 0.25 mm voxels, on an analytic "head + ear" scene (spheres).
//! Run: `cargo bench -p f2e_surface --bench tsdf`. Prints the volume's
//! memory and the mesh size once per voxel size.

use criterion::{Criterion, criterion_group, criterion_main};
use f2e_geom::{Mat3, PinholeCamera, Se3, So3, Vec3};
use f2e_surface::{TsdfConfig, TsdfVolume};
use std::hint::black_box;

fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Se3 {
    let z = (target - eye).normalize();
    let x = (-up).cross(&z).normalize();
    let y = z.cross(&x);
    Se3::new(
        So3::from_matrix_orthonormalized(&Mat3::from_columns(&[x, y, z])),
        eye,
    )
}

fn ray_sphere(o: &Vec3, d: &Vec3, c: &Vec3, r: f64) -> Option<f64> {
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.norm_squared() - r * r);
    (disc >= 0.0).then(|| -b - disc.sqrt()).filter(|t| *t > 0.0)
}

struct Frame {
    depth: Vec<f32>,
    pose: Se3,
}

fn scene() -> (PinholeCamera, Vec<Frame>) {
    let cam = PinholeCamera {
        fx: 437.0,
        fy: 437.0,
        cx: 320.0,
        cy: 240.0,
        width: 640,
        height: 480,
    };
    // A head of radius 8 cm and an "ear" of radius 2 cm on its side.
    let spheres = [(Vec3::zeros(), 0.08), (Vec3::new(0.085, 0.0, 0.0), 0.02)];
    let ear = Vec3::new(0.1, 0.0, 0.0);
    let frames = (0..100)
        .map(|i| {
            let a = (i as f64 / 100.0 - 0.5) * 1.2;
            let b = ((i as f64) * 0.37).sin() * 0.3;
            let dir = Vec3::new(a.cos() * b.cos(), a.sin() * b.cos(), b.sin());
            let pose = look_at(ear + dir * 0.25, ear, Vec3::z());
            let mut depth = vec![f32::NAN; 640 * 480];
            for row in 0..480 {
                for col in 0..640 {
                    let ray = cam.ray(col as f64 + 0.5, row as f64 + 0.5);
                    let d = pose.transform_vector(&ray.normalize());
                    let t = spheres
                        .iter()
                        .filter_map(|(c, r)| ray_sphere(&pose.translation, &d, c, *r))
                        .fold(f64::INFINITY, f64::min);
                    if t.is_finite() {
                        depth[col + 640 * row] = (t / ray.norm()) as f32;
                    }
                }
            }
            Frame { depth, pose }
        })
        .collect();
    (cam, frames)
}

fn fuse(config: &TsdfConfig, cam: &PinholeCamera, frames: &[Frame]) -> TsdfVolume {
    let mut volume = TsdfVolume::new(config).expect("valid config");
    for f in frames {
        volume
            .integrate(&f.depth, 640, 480, cam, &f.pose, None)
            .expect("valid frame");
    }
    volume
}

fn bench(c: &mut Criterion) {
    let (cam, frames) = scene();
    let mut group = c.benchmark_group("tsdf_100_frames_640x480");
    group.sample_size(10);
    for voxel_mm in [0.5, 0.25] {
        let config = TsdfConfig {
            voxel_size_m: voxel_mm * 1e-3,
            ..TsdfConfig::default()
        };
        let volume = fuse(&config, &cam, &frames);
        let mesh = volume.extract_mesh();
        eprintln!(
            "voxel {voxel_mm} mm: {} blocks, {:.1} MB, mesh {} vertices {} triangles",
            volume.block_count(),
            volume.memory_bytes() as f64 / 1e6,
            mesh.vertices.len(),
            mesh.triangles.len()
        );
        group.bench_function(format!("integrate_and_mesh/voxel_{voxel_mm}mm"), |b| {
            b.iter(|| black_box(fuse(&config, &cam, &frames).extract_mesh()))
        });
        group.bench_function(format!("mesh_only/voxel_{voxel_mm}mm"), |b| {
            b.iter(|| black_box(volume.extract_mesh()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
