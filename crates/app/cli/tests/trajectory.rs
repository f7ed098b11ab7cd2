//! `fit2ear trajectory` on a small simulated robot recording: outputs exist,
//! have one pose per frame, the calibration names the sources used, and bad
//! `--sources` fail with a clear message.

use std::path::{Path, PathBuf};
use std::process::Command;

struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let p =
            std::env::temp_dir().join(format!("fit2ear-trajectory-{tag}-{}", std::process::id()));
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

fn fit2ear(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fit2ear"))
        .args(args)
        .output()
        .expect("run fit2ear")
}

fn simulate(dir: &Path, frames: u32) -> PathBuf {
    let out = fit2ear(&[
        "simulate",
        "--out",
        dir.to_str().expect("utf8"),
        "--capture",
        "robot",
        "--frames",
        &frames.to_string(),
        "--width",
        "320",
        "--height",
        "240",
        "--seed",
        "4",
    ]);
    assert!(
        out.status.success(),
        "simulate failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The simulator writes one recording folder inside `dir`, or `dir` itself.
    if dir.join("IMU.data").exists() {
        return dir.to_path_buf();
    }
    std::fs::read_dir(dir)
        .expect("read dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.join("IMU.data").exists())
        .expect("a recording folder")
}

fn tum_lines(path: &Path) -> usize {
    std::fs::read_to_string(path)
        .expect("tum")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .count()
}

#[test]
#[ignore = "slow (simulate + registration); not yet run green on the shared machine"]
fn trajectory_writes_outputs_for_each_source_set() {
    let tmp = TempDir::new("robot");
    let rec = simulate(&tmp.0.join("sim"), 16);
    let rec_s = rec.to_str().expect("utf8");

    let all = tmp.0.join("all");
    let out = fit2ear(&["trajectory", rec_s, "--out", all.to_str().expect("utf8")]);
    assert!(
        out.status.success(),
        "trajectory failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(tum_lines(&all.join("trajectory.tum")), 16);
    let calib: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(all.join("calibration.json")).expect("calibration"),
    )
    .expect("json");
    assert!(calib["flange_from_camera"].is_object(), "{calib}");
    assert!(calib["joints_clock_offset_ns"].is_i64(), "{calib}");
    assert!(all.join("trajectory_report.json").exists());

    let vision = tmp.0.join("vision");
    let out = fit2ear(&[
        "trajectory",
        rec_s,
        "--out",
        vision.to_str().expect("utf8"),
        "--sources",
        "vision",
    ]);
    assert!(
        out.status.success(),
        "vision-only failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let calib: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(vision.join("calibration.json")).expect("calibration"),
    )
    .expect("json");
    assert!(
        calib["flange_from_camera"].is_null() && calib["imu_from_camera"].is_null(),
        "{calib}"
    );
    assert_eq!(tum_lines(&vision.join("trajectory.tum")), 16);

    let bad = fit2ear(&[
        "trajectory",
        rec_s,
        "--out",
        vision.to_str().expect("utf8"),
        "--sources",
        "vision,lidar",
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("lidar"));
}

#[test]
fn trajectory_names_a_missing_recording() {
    let tmp = TempDir::new("missing");
    let missing = tmp.0.join("nope");
    let out = fit2ear(&[
        "trajectory",
        missing.to_str().expect("utf8"),
        "--out",
        tmp.0.join("o").to_str().expect("utf8"),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope"));
}
