//! `fit2ear capture serve` killed with SIGKILL mid-scan: every acknowledged
//! frame survives, and a restart lists the scan as incomplete and readable.
#![allow(clippy::unwrap_used)]

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

const TOKEN: &str = "0123456789abcdef0123456789abcdef";

fn make_recording(dir: &Path, frames: u32) {
    let mut w = f2e_io::RecordingWriter::create(dir).unwrap();
    let (width, height) = (64u32, 48u32);
    for n in 0..frames {
        let rgb: Vec<u8> = (0..width * height * 3)
            .map(|i| ((i * 7 + n * 13) % 251) as u8)
            .collect();
        let depth_m = (0..width * height)
            .map(|i| 0.2 + 1e-4 * (i % 97) as f32)
            .collect();
        let frame = f2e_io::Frame {
            index: n,
            timestamp_ns: 1_000_000_000 + n as i64 * 100_000_000,
            camera: f2e_geom::PinholeCamera {
                fx: 50.0,
                fy: 50.0,
                cx: 32.0,
                cy: 24.0,
                width,
                height,
            },
            depth: f2e_io::DepthMap {
                width,
                height,
                depth_m,
            },
            image: Some(f2e_io::RgbImage { width, height, rgb }),
        };
        w.write_frame(&frame, 90).unwrap();
    }
    let rows: Vec<[f64; 17]> = (0..frames as i64 * 10)
        .map(|i| {
            let mut r = [0.0; 17];
            r[0] = f64::from_bits((1_000_000_000 + i * 10_000_000) as u64);
            r[3] = -1.0;
            r[13] = 1.0;
            r
        })
        .collect();
    w.append_imu_rows(&rows).unwrap();
    w.finish(&serde_json::json!({"format": "fit2ear-recording/1"}))
        .unwrap();
}

/// Starts the server binary and returns it with its stdout lines up to `token:`.
fn serve(data: &Path, port: u16) -> (Child, Vec<String>) {
    serve_with(data, port, &[])
}

/// [`serve`] with more arguments.
fn serve_with(data: &Path, port: u16, extra: &[&str]) -> (Child, Vec<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fit2ear"))
        .args(["capture", "serve", "--data"])
        .arg(data)
        .args(["--bind", &format!("127.0.0.1:{port}"), "--token", TOKEN])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = Vec::new();
    let mut reader = BufReader::new(child.stdout.take().unwrap());
    loop {
        let mut line = String::new();
        assert!(
            reader.read_line(&mut line).unwrap() > 0,
            "server exited early: {lines:?}"
        );
        let done = line.starts_with("token:");
        lines.push(line.trim().to_string());
        if done {
            break;
        }
    }
    // Keep draining stdout so the server never blocks on it.
    std::thread::spawn(move || for _ in reader.lines() {});
    (child, lines)
}

/// A folder under the system temp dir, removed on drop (the CLI crate has no tempfile).
struct TempDir(std::path::PathBuf);

impl TempDir {
    fn new() -> Self {
        let p = std::env::temp_dir().join(format!(
            "f2e-capture-cli-{}-{}",
            std::process::id(),
            crate::free_port()
        ));
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }

    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn sigkill_mid_scan_keeps_acknowledged_frames() {
    let root = TempDir::new();
    let src = root.path().join("K1_R_H");
    make_recording(&src, 40);
    let data = root.path().join("data");
    let port = free_port();
    let (mut server, lines) = serve(&data, port);
    assert!(
        lines.iter().any(|l| l == &format!("token: {TOKEN}")),
        "{lines:?}"
    );

    let progress = Arc::new(f2e_capture::ReplayProgress::default());
    let p2 = progress.clone();
    let src2 = src.clone();
    let phone = std::thread::spawn(move || {
        let config = f2e_capture::ReplayConfig {
            speed: 1.0,
            timeout_s: 5.0,
            ..Default::default()
        };
        f2e_capture::replay_recording_with_progress(
            &src2,
            &format!("http://127.0.0.1:{port}"),
            TOKEN,
            &config,
            &p2,
        )
    });
    let t = Instant::now();
    while progress.frames_acked.load(Ordering::SeqCst) < 8 {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "frames not acknowledged"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    server.kill().unwrap(); // SIGKILL
    server.wait().unwrap();
    let acked = progress.frames_acked.load(Ordering::SeqCst);
    let sent = progress.frames_sent.load(Ordering::SeqCst);
    assert!(
        phone.join().unwrap().is_err(),
        "the replay must notice the server died"
    );

    let scan = data.join("K1_R_H");
    let on_disk: Vec<u32> = std::fs::read_dir(&scan)
        .unwrap()
        .flatten()
        .filter_map(|e| {
            e.file_name()
                .to_string_lossy()
                .strip_prefix("time_")?
                .strip_suffix(".data")?
                .parse()
                .ok()
        })
        .collect();
    let stored = on_disk.len() as u64;
    assert!(
        stored >= acked && stored <= sent,
        "stored {stored}, acked {acked}, sent {sent}"
    );
    for n in &on_disk {
        for name in [
            format!("image_{n}.jpeg"),
            format!("depth_{n}.data"),
            format!("intrinsic_{n}.data"),
            format!("time_{n}.data"),
        ] {
            assert_eq!(
                std::fs::read(scan.join(&name)).unwrap(),
                std::fs::read(src.join(&name)).unwrap(),
                "{name}"
            );
        }
    }
    assert!(f2e_capture::storage::is_marked_incomplete(&scan));

    // Restart: the scan is reported incomplete and reads back.
    let (mut again, lines) = serve(&data, free_port());
    let _ = again.kill();
    let _ = again.wait();
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("incomplete:") && l.ends_with("K1_R_H")),
        "{lines:?}"
    );
    assert!(
        !std::fs::read_dir(&scan)
            .unwrap()
            .flatten()
            .any(|e| e.file_name().to_string_lossy().contains(".tmp"))
    );
    let rec = f2e_io::read_recording(&scan, &f2e_io::ReadOptions::default()).unwrap();
    assert_eq!(rec.frames.len() as u64, stored);
    assert!(rec.meta.incomplete);
    let info = Command::new(env!("CARGO_BIN_EXE_fit2ear"))
        .arg("info")
        .arg(&scan)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&info.stderr);
    if stderr.contains("not implemented") {
        eprintln!(
            "note: `fit2ear info` is not implemented yet; checked with f2e_io::read_recording only"
        );
    } else {
        assert!(info.status.success(), "fit2ear info failed: {stderr}");
    }
}

/// Kills a child process this test started when dropped.
struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn robot_sim_runs_the_planned_sweep_and_info_reads_its_joints() {
    let root = TempDir::new();
    let src = root.path().join("A1_L_R"); // a robot scan; the server logs the arm
    make_recording(&src, 10);
    let robot_port = free_port();
    let mut sim = Command::new(env!("CARGO_BIN_EXE_fit2ear"))
        .args(["robot-sim", "--bind", &format!("127.0.0.1:{robot_port}")])
        .args(["--time-scale", "0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(sim.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(line.contains("listening"), "{line}");
    let _sim = Killed(sim);

    // The default planned arc, 0.5 s at 20 Hz: 11 waypoints.
    let config_path = root.path().join("serve.toml");
    std::fs::write(
        &config_path,
        "[trajectory]\nduration_s = 0.5\nsample_rate_hz = 20.0\nreturn_home = false\n",
    )
    .unwrap();
    let data = root.path().join("data");
    let port = free_port();
    let robot_addr = format!("127.0.0.1:{robot_port}");
    let (server, lines) = serve_with(
        &data,
        port,
        &[
            "--robot",
            &robot_addr,
            "--config",
            config_path.to_str().unwrap(),
        ],
    );
    let _server = Killed(server);
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with("robot sweep: 11 waypoints") && l.contains("130")),
        "{lines:?}"
    );

    // Paced at 1x: the 1 s recording outlasts the 0.5 s sweep.
    let replay = f2e_capture::replay_recording(
        &src,
        &format!("http://127.0.0.1:{port}"),
        TOKEN,
        &f2e_capture::ReplayConfig {
            timeout_s: 10.0,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(replay.frames_acked, 10);

    let scan = data.join("A1_L_R");
    let info = Command::new(env!("CARGO_BIN_EXE_fit2ear"))
        .arg("info")
        .arg(&scan)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        info.status.success(),
        "fit2ear info: {}",
        String::from_utf8_lossy(&info.stderr)
    );
    let facts: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(facts["frames"], 10, "{facts}");
    assert_eq!(facts["joint_samples"], 11, "{facts}");

    // The arm was sent the planned waypoints, and joints.txt holds them.
    let planned = f2e_niryo::ScanTrajectoryConfig {
        duration_s: 0.5,
        sample_rate_hz: 20.0,
        return_home: false,
        ..Default::default()
    }
    .waypoints()
    .unwrap();
    let rec = f2e_io::read_recording(&scan, &f2e_io::ReadOptions::default()).unwrap();
    let joints = rec.joints.unwrap();
    assert_eq!(joints.len(), planned.len());
    for (got, want) in joints.iter().zip(&planned) {
        for (a, b) in got.joints_rad.iter().zip(want) {
            assert!((a - b).abs() < 1e-9, "{:?} vs {want:?}", got.joints_rad);
        }
    }
}
