//! Replaying a recording through the protocol reproduces it byte for byte,
//! and a robot scan logs the simulated arm's joints.
#![allow(clippy::unwrap_used)]

mod common;

use std::sync::Arc;

use common::{TestServer, files_of, make_recording};
use f2e_capture::{CaptureConfig, ReplayConfig, replay_recording};

#[test]
fn replay_is_byte_identical_and_never_overwrites() {
    let src_root = tempfile::tempdir().unwrap();
    let src = src_root.path().join("S07_R_R_F");
    make_recording(&src, 12, true);
    let data = tempfile::tempdir().unwrap();
    let server = TestServer::start(data.path(), CaptureConfig::default(), None);
    let config = ReplayConfig {
        speed: 0.0,
        ..Default::default()
    };
    let report = replay_recording(&src, &server.url, &server.token, &config).unwrap();
    assert_eq!(report.scan, "S07_R_R_F");
    assert_eq!((report.frames_sent, report.frames_acked), (12, 12));
    assert_eq!(report.imu_rows_sent, 120);
    assert_eq!(report.joint_lines_sent, 12);

    let want = files_of(&src);
    let got = files_of(&server.data.join("S07_R_R_F"));
    assert_eq!(
        want.keys().collect::<Vec<_>>(),
        got.keys().collect::<Vec<_>>(),
        "same file names"
    );
    for (name, bytes) in &want {
        assert!(got[name] == *bytes, "{name} differs");
    }
    assert_eq!(want.len(), 12 * 4 + 3);

    // The same scan again goes to a new folder; the first is untouched.
    let again = replay_recording(&src, &server.url, &server.token, &config).unwrap();
    assert_eq!(again.scan, "S07-2_R_R_F");
    assert_eq!(files_of(&server.data.join("S07_R_R_F")), got);
}

#[test]
fn paced_replay_takes_the_recording_time() {
    let src_root = tempfile::tempdir().unwrap();
    let src = src_root.path().join("P2_L_H");
    make_recording(&src, 6, false); // 0.5 s of frames, IMU to 0.59 s
    let data = tempfile::tempdir().unwrap();
    let server = TestServer::start(data.path(), CaptureConfig::default(), None);
    let config = ReplayConfig {
        speed: 2.0,
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let report = replay_recording(&src, &server.url, &server.token, &config).unwrap();
    let dt = t.elapsed().as_secs_f64();
    assert!((0.25..3.0).contains(&dt), "took {dt} s");
    assert_eq!(report.frames_acked, 6);
    assert_eq!(files_of(&src), files_of(&server.data.join("P2_L_H")));
}

#[test]
fn robot_scan_logs_the_arm_joints() {
    let robot = f2e_niryo::SimRobot::bind(
        "127.0.0.1:0",
        Arc::new(f2e_robot::RobotModel::Ned),
        f2e_niryo::SimRobotConfig {
            motion_time_scale: 0.0,
            ..Default::default()
        },
    )
    .unwrap()
    .spawn()
    .unwrap();
    let trajectory = f2e_niryo::ScanTrajectoryConfig {
        duration_s: 0.5,
        sample_rate_hz: 20.0,
        return_home: false,
        ..Default::default()
    };
    let trajectory_copy = trajectory.clone();
    let settings = f2e_capture::RobotSettings {
        addr: robot.addr.to_string(),
        trajectory,
    };
    let src_root = tempfile::tempdir().unwrap();
    let src = src_root.path().join("R1_L_R"); // a robot scan without joints.txt
    make_recording(&src, 10, false);
    let data = tempfile::tempdir().unwrap();
    let server = TestServer::start(data.path(), CaptureConfig::default(), Some(settings));
    // Paced at 1x (1 s), longer than the 0.5 s sweep at 20 Hz (11 waypoints).
    let report =
        replay_recording(&src, &server.url, &server.token, &ReplayConfig::default()).unwrap();
    assert_eq!(report.frames_acked, 10);
    let text = std::fs::read_to_string(server.data.join("R1_L_R/joints.txt")).unwrap();
    let lines: Vec<Vec<f64>> = text
        .lines()
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(lines.len(), 11, "{text}");
    assert!(lines.iter().all(|l| l.len() == 7));
    // The readings are the planned sweep's waypoints; timestamps increase.
    let planned = trajectory_copy.waypoints().unwrap();
    assert_eq!(planned.len(), 11);
    for (line, q) in lines.iter().zip(&planned) {
        for (a, b) in line[1..].iter().zip(q) {
            assert!((a - b).abs() < 1e-9);
        }
    }
    assert!(lines.windows(2).all(|w| w[1][0] > w[0][0]));
}
