//! Synthetic recordings for the tests (shared through `mod common;`).
#![allow(dead_code, missing_docs)]

use f2e_geom::{PinholeCamera, Vec3};
use f2e_io::{DepthMap, Frame, ImuSample, JointSample, Recording, RecordingMeta, RgbImage};

pub const T0_NS: i64 = 1_700_000_000_000_000_000;

/// A smooth colour image.
pub fn image(w: u32, h: u32, seed: u32) -> RgbImage {
    let mut rgb = Vec::with_capacity((w * h * 3) as usize);
    for r in 0..h {
        for c in 0..w {
            rgb.push(((c * 255) / w) as u8);
            rgb.push(((r * 255) / h) as u8);
            rgb.push(((seed * 40 + (c + r) / 8) % 256) as u8);
        }
    }
    RgbImage {
        width: w,
        height: h,
        rgb,
    }
}

/// A tilted plane 0.25-0.35 m away with a few invalid pixels.
pub fn depth(w: u32, h: u32, seed: u32) -> DepthMap {
    let mut d = Vec::with_capacity((w * h) as usize);
    for r in 0..h {
        for c in 0..w {
            let v =
                0.25 + 0.1 * (c as f32 / w as f32) + 0.001 * seed as f32 + 0.0001 * (r % 7) as f32;
            d.push(if (r * w + c).is_multiple_of(97) {
                f32::NAN
            } else {
                v
            });
        }
    }
    DepthMap {
        width: w,
        height: h,
        depth_m: d,
    }
}

pub fn camera(w: u32, h: u32) -> PinholeCamera {
    let s = w as f64 / 640.0;
    PinholeCamera::new(500.0 * s, 502.0 * s, 321.5 * s, 239.25 * s, w, h).expect("camera")
}

pub fn imu(n: usize, t0: i64, step_ns: i64) -> Vec<ImuSample> {
    (0..n)
        .map(|i| {
            let t = i as f64 * 0.01;
            ImuSample {
                timestamp_ns: t0 + i as i64 * step_ns,
                accel_mps2: Vec3::new(0.1 * t.sin(), 0.05, 9.81),
                gyro_radps: Vec3::new(0.01, -0.02 * t.cos(), 0.03),
                magnetic_ut: Vec3::new(20.0, -3.0, 41.0),
                attitude_xyzw: [0.0, 0.0, 0.0, 1.0],
                user_accel_mps2: Vec3::new(0.1 * t.sin(), 0.05, 0.0),
            }
        })
        .collect()
}

pub fn joints(n: usize, t0: i64) -> Vec<JointSample> {
    (0..n)
        .map(|i| JointSample {
            timestamp_ns: t0 + i as i64 * 100_000_000,
            joints_rad: [0.1 * i as f64, 0.5, -1.25, 0.0, 0.3, -0.123456789],
        })
        .collect()
}

/// `frames` frames at `rate_hz` with depth `dw x dh` under a 640x480 image.
pub fn recording(frames: u32, rate_hz: f64, dw: u32, dh: u32, robot: bool) -> Recording {
    let step = (1e9 / rate_hz).round() as i64;
    let frames = (0..frames)
        .map(|i| Frame {
            index: i,
            timestamp_ns: T0_NS + i as i64 * step,
            camera: camera(dw, dh),
            depth: depth(dw, dh, i),
            image: Some(image(640, 480, i)),
        })
        .collect::<Vec<_>>();
    let n = frames.len();
    Recording {
        name: None,
        frames,
        imu: imu(n * 10 + 5, T0_NS - 20_000_000, 10_000_000),
        joints: robot.then(|| joints(n, T0_NS)),
        meta: RecordingMeta::default(),
        warnings: Vec::new(),
    }
}

/// NaN-aware equality of depth maps.
pub fn same_depth(a: &DepthMap, b: &DepthMap) -> bool {
    a.width == b.width
        && a.height == b.height
        && a.depth_m
            .iter()
            .zip(&b.depth_m)
            .all(|(x, y)| (x.is_nan() && y.is_nan()) || x == y)
}

pub fn mean_abs_diff(a: &[u8], b: &[u8]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x as f64 - *y as f64).abs())
        .sum::<f64>()
        / a.len().max(1) as f64
}

/// Asserts `got` equals `want` up to JPEG loss and float32 intrinsics.
pub fn assert_same_recording(got: &Recording, want: &Recording) {
    assert_eq!(got.frames.len(), want.frames.len());
    for (g, w) in got.frames.iter().zip(&want.frames) {
        assert_eq!(g.index, w.index);
        assert_eq!(g.timestamp_ns, w.timestamp_ns);
        assert!(same_depth(&g.depth, &w.depth), "depth of frame {}", g.index);
        let (gc, wc) = (g.camera, w.camera);
        assert_eq!((gc.width, gc.height), (wc.width, wc.height));
        for (a, b) in [
            (gc.fx, wc.fx),
            (gc.fy, wc.fy),
            (gc.cx, wc.cx),
            (gc.cy, wc.cy),
        ] {
            assert!((a - b).abs() < 1e-4, "intrinsics {a} vs {b}");
        }
        if let (Some(gi), Some(wi)) = (&g.image, &w.image) {
            assert_eq!((gi.width, gi.height), (wi.width, wi.height));
            assert!(mean_abs_diff(&gi.rgb, &wi.rgb) < 3.0);
        }
    }
    assert_eq!(got.imu.len(), want.imu.len());
    for (g, w) in got.imu.iter().zip(&want.imu) {
        assert_eq!(g.timestamp_ns, w.timestamp_ns);
        assert!((g.accel_mps2 - w.accel_mps2).norm() < 1e-9);
        assert!((g.gyro_radps - w.gyro_radps).norm() < 1e-9);
        assert!((g.user_accel_mps2 - w.user_accel_mps2).norm() < 1e-9);
        assert!((g.magnetic_ut - w.magnetic_ut).norm() < 1e-9);
    }
    assert_eq!(got.joints, want.joints);
}
