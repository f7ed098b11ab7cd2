//! Per-phase timing of TSDF fusion on the benchmark's analytic scene, as a
//! table: `cargo run --release -p f2e_surface --example tsdf_timing` (`F2E_COLOR=1`: with colour images).
//! (The criterion bench `benches/tsdf.rs` is the measurement of record.)

use f2e_geom::{Mat3, PinholeCamera, Se3, So3, Vec3};
use f2e_surface::{TsdfConfig, TsdfVolume};
use std::time::Instant;

fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Se3 {
    let z = (target - eye).normalize();
    let x = (-up).cross(&z).normalize();
    let y = z.cross(&x);
    Se3::new(
        So3::from_matrix_orthonormalized(&Mat3::from_columns(&[x, y, z])),
        eye,
    )
}

fn main() {
    let cam = PinholeCamera {
        fx: 437.0,
        fy: 437.0,
        cx: 320.0,
        cy: 240.0,
        width: 640,
        height: 480,
    };
    let spheres = [(Vec3::zeros(), 0.08), (Vec3::new(0.085, 0.0, 0.0), 0.02)];
    let ear = Vec3::new(0.1, 0.0, 0.0);
    // `tsdf_timing 0.5 30` fuses only the first 30 frames (for valgrind).
    let count: usize = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(100);
    let frames: Vec<(Vec<f32>, Se3)> = (0..100)
        .take(count)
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
                    let mut best = f64::INFINITY;
                    for (c, r) in &spheres {
                        let oc = pose.translation - c;
                        let bb = oc.dot(&d);
                        let disc = bb * bb - (oc.norm_squared() - r * r);
                        if disc >= 0.0 && -bb - disc.sqrt() > 0.0 {
                            best = best.min(-bb - disc.sqrt());
                        }
                    }
                    if best.is_finite() {
                        depth[col + 640 * row] = (best / ray.norm()) as f32;
                    }
                }
            }
            (depth, pose)
        })
        .collect();
    // `F2E_COLOR=1`: every frame also carries a colour image (a gradient).
    let color: Option<Vec<u8>> = std::env::var("F2E_COLOR").is_ok().then(|| {
        (0..640 * 480)
            .flat_map(|i| [(i % 640 / 3) as u8, (i / 640 / 2) as u8, (i % 251) as u8])
            .collect()
    });
    println!("| voxel | frames | integrate s | mesh s | blocks | memory MB | triangles |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    // `tsdf_timing 0.5` runs one voxel size (for CPU-time measurements).
    let sizes: Vec<f64> = match std::env::args().nth(1).and_then(|a| a.parse().ok()) {
        Some(v) => vec![v],
        None => vec![0.5, 0.25],
    };
    for voxel_mm in sizes {
        let config = TsdfConfig {
            voxel_size_m: voxel_mm * 1e-3,
            ..TsdfConfig::default()
        };
        let mut volume = TsdfVolume::new(&config).expect("config");
        let t0 = Instant::now();
        for (depth, pose) in &frames {
            let rgb = color.as_ref().map(|c| (c.as_slice(), 640, 480));
            volume
                .integrate(depth, 640, 480, &cam, pose, rgb)
                .expect("frame");
        }
        let t_int = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let mesh = volume.extract_mesh();
        let t_mesh = t1.elapsed().as_secs_f64();
        println!(
            "| {voxel_mm} mm | {} | {t_int:.3} | {t_mesh:.3} | {} | {:.1} | {} |",
            frames.len(),
            volume.block_count(),
            volume.memory_bytes() as f64 / 1e6,
            mesh.triangles.len()
        );
        // A checksum of the mesh, to compare implementations bit for bit.
        let sum: f64 = mesh
            .vertices
            .iter()
            .map(|v| v.x + 2.0 * v.y + 3.0 * v.z)
            .sum();
        println!("vertex checksum {sum:.12e}");
    }
}
