//! The simulated Ned against two clients: ours, and the real pyniryo from PyPI.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use f2e_niryo::{NiryoClient, ScanTrajectoryConfig, SimRobot, SimRobotConfig, run_scan_trajectory};
use f2e_robot::RobotModel;

fn sim(config: SimRobotConfig) -> f2e_niryo::SimRobotHandle {
    SimRobot::bind("127.0.0.1:0", Arc::new(RobotModel::Ned), config)
        .unwrap()
        .spawn()
        .unwrap()
}

fn python() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("F2E_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../bench/.venv/bin/python");
    p.exists().then_some(p)
}

#[test]
fn pyniryo_drives_the_simulator() {
    let Some(py) = python() else {
        assert!(
            std::env::var("F2E_REQUIRE_EXTERNAL").as_deref() != Ok("1"),
            "no Python venv but F2E_REQUIRE_EXTERNAL=1"
        );
        eprintln!("skipped: no Python venv with pyniryo");
        return;
    };
    let robot = sim(SimRobotConfig {
        motion_time_scale: 0.0,
        ..Default::default()
    });
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/pyniryo_check.py");
    let out = std::process::Command::new(py)
        .arg(script)
        .arg(robot.addr.port().to_string())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if stderr.contains("No module named 'pyniryo'")
        && std::env::var("F2E_REQUIRE_EXTERNAL").as_deref() != Ok("1")
    {
        eprintln!("skipped: pyniryo not installed");
        return;
    }
    assert!(
        out.status.success() && stdout.contains("ALL OK"),
        "stdout:\n{stdout}\nstderr:\n{stderr}"
    );
}

#[test]
fn our_client_runs_the_sweep_and_logs_every_waypoint() {
    let robot = sim(SimRobotConfig {
        motion_time_scale: 0.0,
        ..Default::default()
    });
    let mut client = NiryoClient::connect(robot.addr, Duration::from_secs(2)).unwrap();
    let config = ScanTrajectoryConfig {
        duration_s: 1.0,
        sample_rate_hz: 20.0,
        ..Default::default()
    };
    let planned = config.waypoints().unwrap();
    let mut log = Vec::new();
    let report = run_scan_trajectory(&mut client, &config, &AtomicBool::new(false), |q| {
        log.push(q)
    })
    .unwrap();
    assert_eq!(report.waypoints_done, planned.len());
    assert!(!report.stopped_early);
    // Each logged reading is the waypoint the arm was sent to.
    for (got, want) in log.iter().zip(&planned) {
        for (a, b) in got.iter().zip(want) {
            assert!((a - b).abs() < 1e-9);
        }
    }
    // Back home afterwards.
    let q = client.get_joints().unwrap();
    assert!((q[1] - 0.5).abs() < 1e-12 && (q[2] + 1.25).abs() < 1e-12);
}

#[test]
fn moves_take_the_time_the_velocity_limits_imply() {
    let robot = sim(SimRobotConfig {
        motion_time_scale: 1.0,
        start_uncalibrated: false,
        ..Default::default()
    });
    let mut client = NiryoClient::connect(robot.addr, Duration::from_secs(2)).unwrap();
    let mut q = client.get_joints().unwrap();
    q[0] += 0.44; // joint 1 at 2.2 rad/s: 0.2 s
    let t = std::time::Instant::now();
    client.move_joints(&q).unwrap();
    let dt = t.elapsed().as_secs_f64();
    assert!((0.19..0.6).contains(&dt), "move took {dt} s");
}

#[test]
fn uncalibrated_moves_and_bad_requests_are_refused() {
    let robot = sim(SimRobotConfig {
        motion_time_scale: 0.0,
        ..Default::default()
    });
    let mut client = NiryoClient::connect(robot.addr, Duration::from_secs(2)).unwrap();
    let err = client.move_joints(&[0.0; 6]).unwrap_err().to_string();
    assert!(err.contains("calibrated"), "{err}");
    let err = client
        .call("NOT_A_COMMAND", vec![])
        .unwrap_err()
        .to_string();
    assert!(err.contains("Unknown command"), "{err}");
    assert!(client.move_joints(&[f64::NAN; 6]).is_err());
}
