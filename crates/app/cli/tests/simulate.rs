//! `fit2ear simulate` writes recordings that `fit2ear info` reads back with
//! the right counts, sizes, units and rates.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_fit2ear")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("f2e_cli_sim_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// A coarse mesh keeps the test fast.
fn coarse_config(dir: &Path) -> PathBuf {
    let path = dir.join("sim.toml");
    std::fs::write(&path, "[shape]\near_edge_m = 0.001\nhead_edge_m = 0.006\n").expect("config");
    path
}

fn info_json(dir: &Path) -> serde_json::Value {
    let out = Command::new(bin())
        .args(["info", "--json"])
        .arg(dir)
        .output()
        .expect("run info");
    assert!(
        out.status.success(),
        "info failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("info JSON")
}

#[test]
fn simulate_robot_and_hand_read_back_through_info() {
    let root = scratch("rec");
    let cfg = coarse_config(&root);
    for (capture, extra, name) in [
        ("robot", vec!["--card", "--side", "L"], "t01_L_R_F"),
        ("hand", vec![], "t01_R_H"),
    ] {
        let dir = root.join(name);
        let out = Command::new(bin())
            .args([
                "simulate",
                "--capture",
                capture,
                "--subject",
                "t01",
                "--frames",
                "6",
                "--width",
                "160",
                "--height",
                "120",
                "--seed",
                "4",
            ])
            .args(&extra)
            .arg("--config")
            .arg(&cfg)
            .arg("--out")
            .arg(&dir)
            .output()
            .expect("run simulate");
        assert!(
            out.status.success(),
            "simulate failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let info = info_json(&dir);
        assert_eq!(info["frames"], 6, "{info}");
        assert_eq!(info["depth_width"], 160);
        assert_eq!(info["depth_height"], 120);
        assert_eq!(info["time_unit"], "ns");
        assert_eq!(info["accel_unit"], "g");
        let imu_rate = info["imu_rate_hz"].as_f64().expect("imu rate");
        assert!((imu_rate - 100.0).abs() < 0.5, "IMU rate {imu_rate}");
        let frame_rate = info["frame_rate_hz"].as_f64().expect("frame rate");
        assert!((frame_rate - 10.0).abs() < 0.1, "frame rate {frame_rate}");
        // 0.5 s of IMU before and after the 0.5 s of frames, at 100 Hz.
        let imu = info["imu_samples"].as_u64().expect("imu samples");
        assert!((150..=152).contains(&imu), "IMU samples {imu}");
        let valid = info["valid_depth_fraction"].as_f64().expect("valid");
        assert!(valid > 0.1 && valid < 0.95, "valid depth {valid}");
        let joints = info["joint_samples"].as_u64().expect("joints");
        if capture == "robot" {
            assert!(joints >= 8, "joint samples {joints}");
            assert_eq!(info["feature_card"], true);
            assert_eq!(info["side"], "left");
        } else {
            assert_eq!(joints, 0);
        }
        let truth: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join("groundtruth/truth.json")).expect("truth"),
        )
        .expect("truth JSON");
        for key in [
            "seed",
            "capture",
            "side",
            "feature_card",
            "imu_from_camera",
            "flange_from_camera",
            "world_from_base",
            "robot",
            "joints_clock_offset_ns",
            "imu_time_offset_ns",
            "accel_bias_mps2",
            "gyro_bias_radps",
            "ear_center_in_world",
            "ear_outward_in_world",
            "canal_entrance_in_world",
            "canal_axis_in_world",
            "noise",
            "shape",
        ] {
            assert!(truth.get(key).is_some(), "truth.json lacks {key}");
        }
        let tum = std::fs::read_to_string(dir.join("groundtruth/trajectory.tum")).expect("tum");
        assert_eq!(
            tum.lines()
                .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
                .count(),
            6
        );
        assert!(dir.join("groundtruth/surface.ply").is_file());
    }
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn simulate_rejects_bad_arguments() {
    let root = scratch("bad");
    let out = Command::new(bin())
        .args(["simulate", "--width", "320", "--out"])
        .arg(root.join("x"))
        .output()
        .expect("run");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--height"));
    let out = Command::new(bin())
        .args(["simulate", "--frames", "1", "--out"])
        .arg(root.join("y"))
        .output()
        .expect("run");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("frames"));
    let _ = std::fs::remove_dir_all(&root);
}
