//! TSDF integration + marching cubes of 100 frames of 640x480 depth.
//!
//! * `recording/...`: the work of `fit2ear reconstruct`'s tsdf stage on a
//!   simulated robot recording (f2e_sim, default noise, with colour): the
//!   frames at their true poses, fused only in the ball around the ear the
//!   pipeline fuses (`estimate_ear_region` at 35 mm plus a 10 mm margin), at
//!   the default 0.5 mm voxels, then meshed.
//! * `tsdf_100_frames_640x480/...`: a stress case, an analytic "head + ear"
//!   scene (spheres) filling the frames, no ball, at 0.5 and 0.25 mm.
//!
//! Run: `cargo bench -p f2e_surface --bench tsdf`. Prints the volume's
//! memory and the mesh size once per case.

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

/// The pipeline's ear ball (`f2e_pipeline::reconstruct`: `EAR_CROP_RADIUS_M`
/// plus `TSDF_REGION_MARGIN_M`), m.
const PIPELINE_BALL_RADIUS_M: f64 = 0.035 + 0.01;

fn bench_recording(c: &mut Criterion) {
    let (rec, truth) =
        f2e_sim::simulate_in_memory(&f2e_sim::SimConfig::robot_default(1)).expect("simulation");
    let poses: Vec<Se3> = truth.world_from_camera.iter().map(|p| p.1).collect();
    let region = f2e_surface::estimate_ear_region(&poses, 0.035).expect("ear region");
    let fuse_recording = || {
        let mut volume = TsdfVolume::new(&TsdfConfig::default()).expect("valid config");
        volume
            .restrict_to_ball(region.center_in_world, PIPELINE_BALL_RADIUS_M)
            .expect("valid ball");
        for (f, pose) in rec.frames.iter().zip(&poses) {
            let rgb = f.rgb_view();
            volume
                .integrate(
                    &f.depth.depth_m,
                    f.depth.width,
                    f.depth.height,
                    &f.camera,
                    pose,
                    rgb,
                )
                .expect("valid frame");
        }
        volume
    };
    let volume = fuse_recording();
    let mesh = volume.extract_mesh();
    eprintln!(
        "recording: {} frames, {} blocks, {:.1} MB, mesh {} vertices {} triangles",
        rec.frames.len(),
        volume.block_count(),
        volume.memory_bytes() as f64 / 1e6,
        mesh.vertices.len(),
        mesh.triangles.len()
    );
    let mut group = c.benchmark_group("recording");
    group.sample_size(10);
    group.bench_function("integrate_and_mesh/robot_seed1_voxel_0.5mm", |b| {
        b.iter(|| black_box(fuse_recording().extract_mesh()))
    });
    group.finish();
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

criterion_group!(benches, bench_recording, bench);
criterion_main!(benches);
