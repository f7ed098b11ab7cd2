//! The protocol against python-socketio, a Socket.IO client nobody here wrote:
//! pairing, refusals (token, labels, sizes, malformed messages), frames, IMU,
//! stop; then the files on disk.
#![allow(clippy::unwrap_used)]

mod common;

use common::{TestServer, python};
use f2e_capture::CaptureConfig;

#[test]
fn python_socketio_phone_session() {
    let Some(py) = python() else {
        eprintln!("skipped: no Python venv with python-socketio");
        return;
    };
    let root = tempfile::tempdir().unwrap();
    let data = root.path().join("data");
    let config = CaptureConfig {
        max_jpeg_bytes: 200_000,
        max_message_bytes: 1_000_000,
        ..Default::default()
    };
    let server = TestServer::start(&data, config, None);
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/phone_client.py");
    let jpeg_path = root.path().join("frame.jpeg");
    let mut jpeg = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageRgb8(image::RgbImage::from_pixel(
        8,
        6,
        image::Rgb([90, 120, 200]),
    ))
    .write_to(&mut jpeg, image::ImageFormat::Jpeg)
    .unwrap();
    std::fs::write(&jpeg_path, jpeg.get_ref()).unwrap();
    let out = std::process::Command::new(py)
        .arg(script)
        .arg(&server.url)
        .arg(&server.token)
        .arg(&jpeg_path)
        .output()
        .unwrap();
    std::fs::remove_file(&jpeg_path).unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if stderr.contains("No module named 'socketio'")
        && std::env::var("F2E_REQUIRE_EXTERNAL").as_deref() != Ok("1")
    {
        eprintln!("skipped: python-socketio not installed");
        return;
    }
    assert!(
        out.status.success() && stdout.contains("ALL OK"),
        "stdout:\n{stdout}\nstderr:\n{stderr}"
    );

    // Nothing outside DIR: the temp root holds only the data folder.
    let top: Vec<_> = std::fs::read_dir(root.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(top, vec![std::ffi::OsString::from("data")]);
    let mut scans: Vec<_> = std::fs::read_dir(&data)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    scans.sort();
    assert_eq!(
        scans,
        ["P01-2_L_H", "P01_L_H", "P02_L_H", "P03_L_H", "P05_L_H"]
    );

    // The finished scan: 5 frames, 20 IMU rows, a joint line, final meta.
    let done = data.join("P01_L_H");
    let rec = f2e_io::read_recording(&done, &f2e_io::ReadOptions::default()).unwrap();
    assert_eq!(rec.frames.len(), 5);
    assert_eq!(rec.imu.len(), 20);
    assert!(!f2e_capture::storage::is_marked_incomplete(&done));
    assert_eq!(
        std::fs::read(done.join("time_3.data")).unwrap(),
        (1_000_000_000_000i64 + 300_000_000).to_le_bytes()
    );
    assert_eq!(
        std::fs::read(done.join("joints.txt")).unwrap(),
        b"1 0 0 0 0 0 0\n"
    );

    // P01-2: float16 frames with no meta_json. The meta.json declares what was
    // stored, and f2e_io reads the depth values the phone sent.
    let f16 = data.join("P01-2_L_H");
    assert!(!f2e_capture::storage::is_marked_incomplete(&f16));
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(f16.join("meta.json")).unwrap()).unwrap();
    assert_eq!(
        meta["depth"],
        serde_json::json!({"width": 4, "height": 3, "encoding": "float16", "unit": "m"})
    );
    let check_depth = |dir: &std::path::Path, frames: usize| {
        let rec = f2e_io::read_recording(dir, &f2e_io::ReadOptions::default()).unwrap();
        assert_eq!(rec.frames.len(), frames, "{}", dir.display());
        for (k, f) in rec.frames.iter().enumerate() {
            assert_eq!((f.depth.width, f.depth.height), (4, 3));
            for (i, z) in f.depth.depth_m.iter().enumerate() {
                // What phone_client.py's depth16(k) sent, to float16 precision.
                let want = 0.25 + 0.01 * (i + k) as f32;
                assert!(
                    (z - want).abs() < 2e-4,
                    "frame {k} pixel {i}: {z} vs {want}"
                );
            }
        }
        rec
    };
    check_depth(&f16, 3);
    // The refused float32 frame 3 left nothing behind.
    assert!(!f16.join("depth_3.data").exists());

    // P03: the phone's meta_json lacked the depth keys; they were added to it.
    let p03 = data.join("P03_L_H");
    let rec = check_depth(&p03, 2);
    assert_eq!(rec.meta.device.as_deref(), Some("phone text"));
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(p03.join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["depth"]["encoding"], "float16");

    // P02: declared float16 in its meta_json, stored verbatim.
    let p02 = data.join("P02_L_H");
    check_depth(&p02, 1);
    assert!(
        std::fs::read_to_string(p02.join("meta.json"))
            .unwrap()
            .starts_with(r#"{"format": "fit2ear-recording/1", "depth": {"width": 4"#)
    );

    // P05, cut off by the dropped connection after one float16 frame and no
    // meta_json: kept, marked incomplete, and its provisional meta.json
    // already declares float16, so it reads back.
    let cut = data.join("P05_L_H");
    for _ in 0..100 {
        if server.app.sessions.lock().unwrap().is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(f2e_capture::storage::is_marked_incomplete(&cut));
    assert!(cut.join("time_0.data").exists());
    assert!(check_depth(&cut, 1).meta.incomplete);
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(cut.join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["depth"]["encoding"], "float16");
    // Every refusal was logged (counted).
    assert!(
        server
            .app
            .refusals
            .load(std::sync::atomic::Ordering::Relaxed)
            >= 24
    );
}
