//! `fit2ear info` on recordings written by f2e_io's writer in several variants.

use f2e_geom::{PinholeCamera, Vec3};
use f2e_io::{DepthMap, Frame, ImuSample, JointSample, RecordingWriter, RgbImage};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A temporary folder removed on drop (the CLI crate has no tempfile dev-dependency).
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("fit2ear-info-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("mkdir");
        Self(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Writes a recording: `frames` frames at `rate_hz`, depth `dw x dh` under
/// a 640x480 JPEG, 100 Hz IMU, joints for robot captures, time written in
/// `time_div` units (1 = ns, 1_000_000 = ms).
fn write(dir: &Path, frames: u32, rate_hz: f64, dw: u32, dh: u32, joints: bool, time_div: i64) {
    let t0 = 1_700_000_000_000_000_000i64;
    let step = (1e9 / rate_hz) as i64;
    let mut w = RecordingWriter::create(dir).expect("create");
    for n in 0..frames {
        let depth_m = (0..dw * dh)
            .map(|i| {
                // A quarter of the pixels without depth, each alone (raw
                // depth's small holes: no filtering warning).
                if (i + i / dw).is_multiple_of(4) {
                    f32::NAN
                } else {
                    0.2 + 0.1 * (i % dw) as f32 / dw as f32
                }
            })
            .collect();
        let frame = Frame {
            index: n,
            timestamp_ns: t0 + n as i64 * step,
            camera: PinholeCamera::new(500.0, 500.0, 320.0, 240.0, 640, 480)
                .expect("cam")
                .scaled_to(dw, dh),
            depth: DepthMap {
                width: dw,
                height: dh,
                depth_m,
            },
            image: Some(RgbImage {
                width: 640,
                height: 480,
                rgb: vec![128; 640 * 480 * 3],
            }),
        };
        w.write_frame(&frame, 90).expect("frame");
        if time_div != 1 {
            let t = (frame.timestamp_ns / time_div).to_le_bytes();
            std::fs::write(dir.join(format!("time_{n}.data")), t).expect("time");
        }
    }
    let span_ns = (frames as i64 - 1).max(0) * step;
    let imu: Vec<ImuSample> = (0..=span_ns / 10_000_000 + 2)
        .map(|i| ImuSample {
            timestamp_ns: t0 - 10_000_000 + i * 10_000_000,
            accel_mps2: Vec3::new(0.0, 0.0, 9.81),
            gyro_radps: Vec3::zeros(),
            magnetic_ut: Vec3::zeros(),
            attitude_xyzw: [0.0, 0.0, 0.0, 1.0],
            user_accel_mps2: Vec3::zeros(),
        })
        .collect();
    w.append_imu(&imu).expect("imu");
    if joints {
        let j: Vec<JointSample> = (0..frames)
            .map(|n| JointSample {
                timestamp_ns: t0 + n as i64 * 100_000_000,
                joints_rad: [0.0, 0.5, -1.25, 0.0, 0.0, 0.0],
            })
            .collect();
        w.append_joints(&j).expect("joints");
    }
    w.finish(&serde_json::Value::Null).expect("finish");
}

fn fit2ear(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fit2ear"))
        .args(args)
        .output()
        .expect("run fit2ear");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn json_of_a_robot_recording_has_every_key() {
    let tmp = TempDir::new("json");
    let dir = tmp.0.join("S01_L_R_F");
    write(&dir, 6, 10.0, 640, 480, true, 1);
    let (ok, out, err) = fit2ear(&["info", dir.to_str().expect("utf8"), "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["frames"], 6);
    assert_eq!(
        (v["depth_width"].as_u64(), v["depth_height"].as_u64()),
        (Some(640), Some(480))
    );
    assert_eq!(
        (v["image_width"].as_u64(), v["image_height"].as_u64()),
        (Some(640), Some(480))
    );
    assert_eq!(v["joint_samples"], 6);
    assert!(v["imu_samples"].as_u64().expect("imu") >= 50);
    assert!((v["duration_s"].as_f64().expect("duration") - 0.5).abs() < 1e-9);
    assert!((v["frame_rate_hz"].as_f64().expect("rate") - 10.0).abs() < 1e-6);
    assert!((v["imu_rate_hz"].as_f64().expect("imu rate") - 100.0).abs() < 1e-6);
    assert!((v["valid_depth_fraction"].as_f64().expect("valid") - 0.75).abs() < 1e-9);
    assert_eq!(v["time_unit"], "ns");
    assert_eq!(v["side"], "left");
    assert_eq!(v["capture"], "robot");
    assert_eq!(v["feature_card"], true);
    assert!(
        v["warnings"].as_array().expect("warnings").is_empty(),
        "{}",
        v["warnings"]
    );
}

#[test]
fn human_output_of_a_30_hz_hand_recording_in_ms_with_small_depth_and_a_gap() {
    let tmp = TempDir::new("human");
    let dir = tmp.0.join("anna_R_H");
    write(&dir, 8, 30.0, 320, 240, false, 1_000_000);
    // A gap: drop frame 4 entirely, and make frame 6 incomplete.
    for f in [
        "image_4.jpeg",
        "depth_4.data",
        "intrinsic_4.data",
        "time_4.data",
        "depth_6.data",
    ] {
        std::fs::remove_file(dir.join(f)).expect("rm");
    }
    let (ok, out, err) = fit2ear(&["info", dir.to_str().expect("utf8")]);
    assert!(ok, "{err}");
    for needle in [
        "subject anna, right ear, hand capture, feature card no",
        "6 (1 skipped)",
        "depth 320x240",
        "image 640x480",
        "frames ms",
        "gap",
        "frame 6 skipped: missing depth_6.data",
        "divided by 2",
    ] {
        assert!(out.contains(needle), "missing {needle:?} in\n{out}");
    }
    let (_, json, _) = fit2ear(&["info", dir.to_str().expect("utf8"), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).expect("json");
    assert_eq!(v["time_unit"], "ms");
    assert_eq!(v["capture"], "hand");
    assert!(
        (v["frame_rate_hz"].as_f64().expect("rate") - 1000.0 / 33.0).abs() < 0.1,
        "{}",
        v["frame_rate_hz"]
    );
}

#[test]
fn dataset_folder_lists_every_recording_and_reports_broken_ones() {
    let tmp = TempDir::new("dataset");
    write(&tmp.0.join("S01_L_R"), 3, 10.0, 160, 120, true, 1);
    write(&tmp.0.join("S01_R_H_F"), 3, 10.0, 640, 480, false, 1);
    let (ok, out, err) = fit2ear(&["info", tmp.0.to_str().expect("utf8")]);
    assert!(ok, "{err}");
    assert!(
        out.contains("S01_L_R ") && out.contains("S01_R_H_F"),
        "{out}"
    );
    let (ok, json, _) = fit2ear(&["info", tmp.0.to_str().expect("utf8"), "--json"]);
    assert!(ok);
    let v: serde_json::Value = serde_json::from_str(&json).expect("json");
    assert_eq!(v.as_array().expect("array").len(), 2);
    assert_eq!(v[0]["capture"], "robot");
    // One damaged frame: skipped, the recording still listed.
    let broken = tmp.0.join("S01_R_H_F");
    std::fs::write(broken.join("intrinsic_1.data"), [0u8; 12]).expect("break");
    let (ok, out, err) = fit2ear(&["info", tmp.0.to_str().expect("utf8")]);
    assert!(ok, "{err}");
    assert!(out.contains("S01_R_H_F"), "{out}");
    // Every frame damaged: a broken recording, listed with its error
    // (the first frame's), non-zero exit.
    for n in [0, 2] {
        std::fs::write(broken.join(format!("intrinsic_{n}.data")), [0u8; 12]).expect("break");
    }
    let (ok, out, err) = fit2ear(&["info", tmp.0.to_str().expect("utf8")]);
    assert!(!ok);
    assert!(out.contains("intrinsic_0.data"), "{out}");
    assert!(err.contains("1 of 2 recordings could not be read"), "{err}");
}

#[test]
fn bad_paths_fail_cleanly() {
    let tmp = TempDir::new("bad");
    let (ok, _, err) = fit2ear(&["info", tmp.0.join("missing").to_str().expect("utf8")]);
    assert!(!ok && err.contains("not a folder"), "{err}");
    let (ok, _, err) = fit2ear(&["info", tmp.0.to_str().expect("utf8")]);
    assert!(
        !ok && err.contains("neither a recording nor a dataset"),
        "{err}"
    );
    let dir = tmp.0.join("x_L_H");
    write(&dir, 2, 10.0, 160, 120, false, 1);
    for n in [0, 1] {
        std::fs::write(dir.join(format!("depth_{n}.data")), [0u8; 10]).expect("break");
    }
    let (ok, _, err) = fit2ear(&["info", dir.to_str().expect("utf8")]);
    assert!(
        !ok && err.contains("depth_0.data") && !err.contains("panicked"),
        "{err}"
    );
}
