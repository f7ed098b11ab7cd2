//! The server's shared state: paired phones, their running scans, recent
//! events for the web page, reconstructions started from it.

use std::collections::{BTreeMap, VecDeque};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

use socketioxide::SocketIo;
use socketioxide::socket::Sid;

use crate::depth_layout::{ScanDepth, ScanMeta};
use crate::preview::DepthPreview;
use crate::protocol::CaptureConfig;
use crate::storage::ScanWriter;

/// How the server reaches the arm, when it drives one.
#[derive(Clone, Debug)]
pub struct RobotSettings {
    /// `host:port` of the arm's TCP server (40001 on a real Ned).
    pub addr: String,
    /// The sweep to run during robot scans.
    pub trajectory: f2e_niryo::ScanTrajectoryConfig,
}

/// Everything the handlers share.
pub struct App {
    /// Where scans are written.
    pub data_dir: PathBuf,
    /// The pairing token.
    pub token: String,
    /// Limits.
    pub config: CaptureConfig,
    /// The URL phones use (shown in the QR code).
    pub public_url: String,
    /// The arm, if any.
    pub robot: Option<RobotSettings>,
    /// The `fit2ear` binary used for "reconstruct" (None: the button is off).
    pub fit2ear_exe: Option<PathBuf>,
    /// Paired phones by socket id.
    pub sessions: Mutex<BTreeMap<String, Session>>,
    /// Recent events, newest last (bounded).
    pub events: Mutex<VecDeque<String>>,
    /// Reconstruction state by recording folder name.
    pub reconstructions: Mutex<BTreeMap<String, String>>,
    /// The Socket.IO handle (set once the layer is built).
    pub io: OnceLock<SocketIo>,
    /// Refused connections and messages since start.
    pub refusals: AtomicU64,
}

/// Events kept for the web page.
const MAX_EVENTS: usize = 50;

impl App {
    /// Logs an event (tracing and the page's list).
    pub fn event(&self, text: impl Into<String>) {
        let text = text.into();
        tracing::info!("{text}");
        let mut ev = lock(&self.events);
        ev.push_back(text);
        while ev.len() > MAX_EVENTS {
            ev.pop_front();
        }
    }

    /// Logs a refusal (warning level, counted).
    pub fn refuse(&self, text: impl Into<String>) {
        let text = text.into();
        tracing::warn!("refused: {text}");
        self.refusals.fetch_add(1, Ordering::Relaxed);
        let mut ev = lock(&self.events);
        ev.push_back(format!("refused: {text}"));
        while ev.len() > MAX_EVENTS {
            ev.pop_front();
        }
    }

    /// The active scan of a socket, if any.
    pub fn scan_of(&self, sid: &str) -> Option<Arc<ActiveScan>> {
        lock(&self.sessions).get(sid).and_then(|s| s.scan.clone())
    }
}

/// One paired phone.
pub struct Session {
    /// Socket.IO id.
    pub sid: Sid,
    /// Device name from the auth payload.
    pub device: Option<String>,
    /// Peer address.
    pub peer: String,
    /// The running scan.
    pub scan: Option<Arc<ActiveScan>>,
}

/// A scan being recorded.
pub struct ActiveScan {
    /// Folder name inside the data folder.
    pub folder: String,
    /// Capture kind (`R`/`H`).
    pub capture: char,
    /// The writer (taken out when the scan ends).
    pub writer: Mutex<Option<ScanWriter>>,
    /// One permit per frame in flight (back-pressure).
    pub permits: Arc<tokio::sync::Semaphore>,
    /// The scan's `meta.json` (final text, provisional state).
    pub meta: Mutex<ScanMeta>,
    /// The scan's depth layout (declared, or fixed by its first frame).
    pub depth: Mutex<ScanDepth>,
    /// Whether an IMU or joints block is being written (they must be sequential).
    pub append_busy: AtomicBool,
    /// Frames stored.
    pub frames: AtomicU64,
    /// IMU rows stored.
    pub imu_rows: AtomicU64,
    /// Messages refused because the window was full (the phone resends them).
    pub busy_refusals: AtomicU64,
    /// Messages refused as invalid.
    pub errors: AtomicU64,
    /// When the scan started.
    pub started: Instant,
    /// Latest depth map.
    pub preview: Mutex<Option<DepthPreview>>,
    /// Set to stop the arm.
    pub robot_stop: Arc<AtomicBool>,
    /// What the arm is doing (shown on the page).
    pub robot_state: Arc<Mutex<String>>,
    /// The arm's thread.
    pub robot_thread: Mutex<Option<std::thread::JoinHandle<()>>>,
}

impl ActiveScan {
    /// IMU rows per second since the start.
    pub fn imu_rate_hz(&self) -> f64 {
        let t = self.started.elapsed().as_secs_f64();
        if t > 0.0 {
            self.imu_rows.load(Ordering::Relaxed) as f64 / t
        } else {
            0.0
        }
    }
}

/// Locks, ignoring poisoning (the data are counters and plain values).
pub fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}
