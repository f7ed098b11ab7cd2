//! Our FPFH against Open3D 0.20's `compute_fpfh_feature` on the same cloud and
//! normals (fixture written by `bench/register/make_fpfh_fixture.py`).
#![allow(clippy::unwrap_used)]

use f2e_geom::{PointCloud, Vec3};
use f2e_register::{FpfhConfig, compute_fpfh};

#[derive(serde::Deserialize)]
struct Fixture {
    radius_m: f64,
    max_nn: usize,
    points: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    fpfh: Vec<Vec<f64>>,
}

#[test]
fn fpfh_matches_open3d() {
    let text = include_str!("fixtures/fpfh_open3d.json");
    let fx: Fixture = serde_json::from_str(text).unwrap();
    let cloud = PointCloud {
        points: fx.points.iter().map(|p| Vec3::from(*p)).collect(),
        normals: Some(fx.normals.iter().map(|n| Vec3::from(*n)).collect()),
        colors: None,
    };
    let ours = compute_fpfh(
        &cloud,
        &FpfhConfig {
            radius_m: fx.radius_m,
            max_neighbors: fx.max_nn,
        },
    )
    .unwrap();
    assert_eq!(ours.len(), fx.fpfh.len());
    let mut worst = 0.0f64;
    for (a, b) in ours.0.iter().zip(&fx.fpfh) {
        for (x, y) in a.iter().zip(b) {
            worst = worst.max((*x as f64 - y).abs());
        }
    }
    // Features are sums of 100-scaled bins; f32 storage gives ~1e-5 relative.
    assert!(worst < 1e-3, "largest bin difference {worst}");
}
