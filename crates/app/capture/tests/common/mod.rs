//! Shared helpers of the capture tests: a server on an ephemeral loopback
//! port, a synthetic recording written by f2e_io, the Python interpreter.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use f2e_capture::{CaptureConfig, RunningServer, ServeOptions};

/// A server running on its own runtime thread.
pub struct TestServer {
    pub url: String,
    pub token: String,
    pub data: PathBuf,
    pub app: std::sync::Arc<f2e_capture::app::App>,
    rt: tokio::runtime::Runtime,
    server: Option<RunningServer>,
}

impl TestServer {
    pub fn start(
        data: &Path,
        config: CaptureConfig,
        robot: Option<f2e_capture::RobotSettings>,
    ) -> Self {
        Self::start_with_exe(data, config, robot, None)
    }

    /// [`TestServer::start`] with a `fit2ear` binary for the page's reconstruct button.
    pub fn start_with_exe(
        data: &Path,
        config: CaptureConfig,
        robot: Option<f2e_capture::RobotSettings>,
        fit2ear_exe: Option<PathBuf>,
    ) -> Self {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap();
        let options = ServeOptions {
            data_dir: data.to_path_buf(),
            bind: "127.0.0.1:0".parse().unwrap(),
            allow_remote: false,
            token: None,
            config,
            robot,
            fit2ear_exe,
        };
        let server = rt.block_on(f2e_capture::start(options)).unwrap();
        Self {
            url: format!("http://{}", server.addr),
            token: server.token.clone(),
            data: server.app.data_dir.clone(),
            app: server.app.clone(),
            rt,
            server: Some(server),
        }
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        if let Some(s) = self.server.take() {
            self.rt.block_on(s.shutdown());
        }
    }
}

/// The Python of the venv, or None (then the caller skips unless CI requires it).
pub fn python() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("F2E_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../bench/.venv/bin/python");
    if p.exists() {
        return Some(p);
    }
    assert!(
        std::env::var("F2E_REQUIRE_EXTERNAL").as_deref() != Ok("1"),
        "no Python venv but F2E_REQUIRE_EXTERNAL=1"
    );
    None
}

/// Writes a small recording with f2e_io: `frames` 64x48 frames (real JPEGs,
/// float32 depth at the JPEG size), 10 IMU rows per frame, a joint log if
/// `robot`, and a meta.json.
pub fn make_recording(dir: &Path, frames: u32, robot: bool) {
    let mut w = f2e_io::RecordingWriter::create(dir).unwrap();
    let (width, height) = (64u32, 48u32);
    let t0 = 5_000_000_000i64;
    for n in 0..frames {
        let mut img = image::RgbImage::new(width, height);
        for (x, y, p) in img.enumerate_pixels_mut() {
            *p = image::Rgb([(x * 4) as u8, (y * 5) as u8, (n * 30) as u8]);
        }
        let mut jpeg = std::io::Cursor::new(Vec::new());
        image::DynamicImage::ImageRgb8(img)
            .write_to(&mut jpeg, image::ImageFormat::Jpeg)
            .unwrap();
        let depth: Vec<u8> = (0..width * height)
            .flat_map(|i| {
                if i % 17 == 0 {
                    f32::NAN
                } else {
                    0.2 + 1e-4 * (i + n) as f32
                }
                .to_le_bytes()
            })
            .collect();
        let k: Vec<u8> = [40.0f32, 0.0, 0.0, 0.0, 40.0, 0.0, 32.0, 24.0, 1.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let t = t0 + n as i64 * 100_000_000;
        w.write_frame_files(n, jpeg.get_ref(), &depth, &k, &t.to_le_bytes())
            .unwrap();
    }
    let rows: Vec<[f64; 17]> = (0..frames as i64 * 10)
        .map(|i| {
            let mut r = [0.0f64; 17];
            r[0] = f64::from_bits((t0 + i * 10_000_000) as u64);
            r[3] = -1.0;
            r[4] = 0.01 * i as f64;
            r[13] = 1.0;
            r
        })
        .collect();
    w.append_imu_rows(&rows).unwrap();
    if robot {
        let joints: Vec<f2e_io::JointSample> = (0..frames as i64)
            .map(|i| f2e_io::JointSample {
                timestamp_ns: 9_000 + i * 100_000_000,
                joints_rad: [0.1 * i as f64, 0.5, -1.25, 0.0, 0.0, 0.3],
            })
            .collect();
        w.append_joints(&joints).unwrap();
    }
    let meta = serde_json::json!({
        "format": "fit2ear-recording/1",
        "device": "synthetic",
        "depth": {"width": width, "height": height, "encoding": "float32", "unit": "m"},
        "time_unit": "ns",
    });
    w.finish(&meta).unwrap();
}

/// Every file of a folder (relative name -> bytes), recursively.
pub fn files_of(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().to_string();
        if p.is_dir() {
            for (k, v) in files_of(&p) {
                out.insert(format!("{name}/{k}"), v);
            }
        } else {
            out.insert(name, std::fs::read(&p).unwrap());
        }
    }
    out
}
