//! `fit2ear mesh` and `fit2ear eval-surface` end to end on a small
//! synthetic recording: a sphere "ear" seen by 30 noise-free 320x240 depth
//! frames from a cap of cameras, with its ground truth beside it.

#![allow(clippy::unwrap_used)]

mod common;

use common::{Scratch, fit2ear_ok as fit2ear};
use f2e_geom::{Mat3, PinholeCamera, Se3, So3, Vec3};
use f2e_io::{DepthMap, Frame, Recording, RgbImage};
use std::path::Path;
use std::process::Command;

const RADIUS_M: f64 = 0.015;

fn look_at(eye: Vec3, target: Vec3, up: Vec3) -> Se3 {
    let z = (target - eye).normalize();
    let x = (-up).cross(&z).normalize();
    let y = z.cross(&x);
    Se3::new(
        So3::from_matrix_orthonormalized(&Mat3::from_columns(&[x, y, z])),
        eye,
    )
}

fn write_scene(dir: &Path) -> Vec<(f64, Se3)> {
    let cam = PinholeCamera {
        fx: 218.5,
        fy: 218.5,
        cx: 160.0,
        cy: 120.0,
        width: 320,
        height: 240,
    };
    let mut rec = Recording::default();
    let mut poses = Vec::new();
    for i in 0..30 {
        let theta = 0.6 * ((i as f64 + 0.5) / 30.0).sqrt();
        let phi = i as f64 * 2.4;
        let dir = Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        );
        let pose = look_at(dir * 0.22, Vec3::zeros(), Vec3::y());
        let mut depth = vec![f32::NAN; 320 * 240];
        for row in 0..240 {
            for col in 0..320 {
                let ray = cam.ray(col as f64 + 0.5, row as f64 + 0.5);
                let d = pose.transform_vector(&ray.normalize());
                let o = pose.translation;
                let b = o.dot(&d);
                let disc = b * b - (o.norm_squared() - RADIUS_M * RADIUS_M);
                if disc >= 0.0 {
                    depth[col + 320 * row] = ((-b - disc.sqrt()) / ray.norm()) as f32;
                }
            }
        }
        let timestamp_ns = 1_000_000_000 + i as i64 * 100_000_000;
        rec.frames.push(Frame {
            index: i,
            timestamp_ns,
            camera: cam,
            depth: DepthMap {
                width: 320,
                height: 240,
                depth_m: depth,
            },
            image: Some(RgbImage {
                width: 320,
                height: 240,
                rgb: [200u8, 140, 120].repeat(320 * 240),
            }),
        });
        poses.push((timestamp_ns as f64 * 1e-9, pose));
    }
    f2e_io::write_recording(dir, &rec).unwrap();
    // The true surface: a finely meshed sphere.
    let n = 80;
    let voxel = 2.2 * RADIUS_M / (n - 1) as f64;
    let origin = Vec3::repeat(-1.1 * RADIUS_M);
    let mut values = Vec::new();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                values.push(
                    ((origin + voxel * Vec3::new(x as f64, y as f64, z as f64)).norm() - RADIUS_M)
                        as f32,
                );
            }
        }
    }
    let surface = f2e_surface::marching_cubes_dense(&values, [n; 3], origin, voxel, 0.0).unwrap();
    let truth = serde_json::json!({ "ear_center_in_world": [0.0, 0.0, 0.0], "ear_outward_in_world": [0.0, 0.0, 1.0] });
    f2e_io::write_groundtruth(dir, &poses, &surface, None, &truth).unwrap();
    poses
}

#[test]
fn mesh_then_eval_surface_on_a_synthetic_sphere() {
    let tmp = Scratch::new("sphere");
    let rec = tmp.path().join("sphere_L_R");
    write_scene(&rec);
    let out = tmp.path().join("out");
    let (rec_s, out_s) = (rec.to_str().unwrap(), out.to_str().unwrap());
    let traj = rec.join("groundtruth/trajectory.tum");
    fit2ear(&[
        "mesh",
        rec_s,
        "--trajectory",
        traj.to_str().unwrap(),
        "--out",
        out_s,
        "--voxel-mm",
        "0.5",
    ]);
    for f in ["mesh.ply", "ear.ply", "ear.stl", "mesh_report.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // ear.stl is in millimetres, ear.ply in metres.
    let ply = f2e_io::read_ply_mesh(&out.join("ear.ply")).unwrap();
    let stl = f2e_io::read_stl(&out.join("ear.stl")).unwrap();
    let extent = |m: &f2e_geom::TriangleMesh| m.bounds().map(|(lo, hi)| (hi - lo).norm()).unwrap();
    let (e_ply, e_stl) = (extent(&ply), extent(&stl));
    assert!(e_ply > 0.02 && e_ply < 0.05, "ear.ply extent {e_ply} m");
    assert!(
        ((e_stl / 1e3) / e_ply - 1.0).abs() < 0.02 || (e_stl / e_ply - 1.0).abs() < 0.02,
        "STL {e_stl} vs PLY {e_ply}"
    );

    // The centre comes from groundtruth/truth.json; completeness is measured
    // on what the 30 cameras saw.
    let json = tmp.path().join("metrics.json");
    let printed = fit2ear(&[
        "eval-surface",
        out.join("ear.ply").to_str().unwrap(),
        rec.join("groundtruth/surface.ply").to_str().unwrap(),
        "--radius-mm",
        "25",
        "--recording",
        rec_s,
        "--json",
        json.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&printed.stdout);
    assert!(
        text.contains("chamfer") && text.contains("0.50 mm"),
        "{text}"
    );
    let value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let m = &value["metrics"];
    let chamfer = m["chamfer_m"].as_f64().unwrap();
    assert!(chamfer < 0.00015, "chamfer {chamfer} m\n{text}");
    let complete_1mm = m["thresholds"][2]["completeness"].as_f64().unwrap();
    assert!(
        complete_1mm > 0.9,
        "completeness at 1 mm {complete_1mm}\n{text}"
    );
}

#[test]
fn mesh_reports_missing_inputs_clearly() {
    let tmp = Scratch::new("missing");
    let out = Command::new(env!("CARGO_BIN_EXE_fit2ear"))
        .args([
            "mesh",
            tmp.path().join("nope").to_str().unwrap(),
            "--trajectory",
            "t.tum",
            "--out",
            "o",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope"));
}
