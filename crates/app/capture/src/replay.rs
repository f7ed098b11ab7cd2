//! The phone stand-in: streams an existing recording through the phone
//! protocol, sending each file's exact bytes, paced by the frame timestamps
//! (`speed` 1 is real time, 0 is as fast as the acks allow). Used for demos,
//! the tests and the load benchmark.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use crate::CaptureError;
use crate::depth_layout::DeclaredDepth;
use crate::protocol::DepthEncoding;
use crate::sio_client::{Arg, Incoming, SioClient};
use crate::storage::IMU_ROW_BYTES;

/// Replay settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReplayConfig {
    /// Playback speed: 1 real time, 2 twice as fast, 0 no pacing.
    pub speed: f64,
    /// IMU rows per `imu` message.
    pub imu_rows_per_message: usize,
    /// Joint log lines per `joints` message.
    pub joint_lines_per_message: usize,
    /// Wait for the server's `start_request` (the web page's Start button)
    /// and use its label/side/capture instead of the folder name; stop at
    /// `stop_request`.
    pub wait_for_start: bool,
    /// Label to use instead of the folder's (e.g. to run several copies).
    pub label: Option<String>,
    /// Start over when the recording ends, until `stop_request` (with
    /// `wait_for_start`; frame indices keep counting).
    pub repeat: bool,
    /// Socket timeout (connect, ack waits), seconds.
    pub timeout_s: f64,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        Self {
            speed: 1.0,
            imu_rows_per_message: 10,
            joint_lines_per_message: 50,
            wait_for_start: false,
            label: None,
            repeat: false,
            timeout_s: 30.0,
        }
    }
}

/// What a replay did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ReplayReport {
    /// Folder the server wrote.
    pub scan: String,
    /// Frames sent (resends not counted).
    pub frames_sent: u64,
    /// Frames the server acknowledged as stored.
    pub frames_acked: u64,
    /// Frames the server asked to resend (window full).
    pub frames_resent: u64,
    /// IMU rows sent.
    pub imu_rows_sent: u64,
    /// Joint lines sent.
    pub joint_lines_sent: u64,
    /// Payload bytes sent.
    pub bytes_sent: u64,
    /// Wall time from scan start to stop, seconds.
    pub duration_s: f64,
    /// What the server said at `scan_stop`.
    pub stop_ack: Value,
}

/// One frame's files as found in the folder.
#[derive(Clone, Debug)]
struct FrameFiles {
    n: u32,
    timestamp_ns: i64,
}

/// A frame's raw bytes (jpeg, depth, intrinsics) and its depth layout.
type RawFrame = (Vec<u8>, Vec<u8>, Vec<u8>, Value);

/// Reads a frame's raw bytes: jpeg, depth, intrinsics, plus the depth layout.
fn read_frame(dir: &Path, n: u32, declared: &DeclaredDepth) -> Result<RawFrame, CaptureError> {
    let read = |name: String| {
        std::fs::read(dir.join(&name)).map_err(|e| CaptureError::Recording {
            path: dir.join(&name).display().to_string(),
            message: e.to_string(),
        })
    };
    let jpeg = read(format!("image_{n}.jpeg"))?;
    let depth = read(format!("depth_{n}.data"))?;
    let intrinsics = read(format!("intrinsic_{n}.data"))?;
    let layout =
        depth_layout(&jpeg, depth.len(), declared).ok_or_else(|| CaptureError::Recording {
            path: dir.join(format!("depth_{n}.data")).display().to_string(),
            message: format!("{} bytes fit no depth size for the JPEG", depth.len()),
        })?;
    Ok((jpeg, depth, intrinsics, layout))
}

/// The JPEG's (width, height) from its SOF marker.
pub fn jpeg_size(jpeg: &[u8]) -> Option<(u32, u32)> {
    let mut i = 2;
    while i + 9 < jpeg.len() {
        if jpeg[i] != 0xFF {
            i += 1;
            continue;
        }
        let marker = jpeg[i + 1];
        let len = u16::from_be_bytes([jpeg[i + 2], jpeg[i + 3]]) as usize;
        if matches!(marker, 0xC0..=0xCF) && !matches!(marker, 0xC4 | 0xC8 | 0xCC) {
            let h = u16::from_be_bytes([jpeg[i + 5], jpeg[i + 6]]) as u32;
            let w = u16::from_be_bytes([jpeg[i + 7], jpeg[i + 8]]) as u32;
            return Some((w, h));
        }
        i += 2 + len;
    }
    None
}

/// Depth layout from the file length and the JPEG size: what the
/// recording's `meta.json` declares, the rest inferred (the JPEG's size
/// divided by an integer factor, float32 or float16).
fn depth_layout(jpeg: &[u8], depth_len: usize, declared: &DeclaredDepth) -> Option<Value> {
    let enc_name = |e: DepthEncoding| match e {
        DepthEncoding::Float32 => "float32",
        DepthEncoding::Float16 => "float16",
    };
    let encodings: Vec<DepthEncoding> = match declared.encoding {
        Some(e) => vec![e],
        None => vec![DepthEncoding::Float32, DepthEncoding::Float16],
    };
    if let Some((w, h)) = declared.size {
        let e = encodings
            .into_iter()
            .find(|e| w as usize * h as usize * e.bytes_per_pixel() == depth_len)?;
        return Some(json!({"width": w, "height": h, "encoding": enc_name(e)}));
    }
    let (w, h) = jpeg_size(jpeg)?;
    for k in 1..=8u32 {
        if w % k != 0 || h % k != 0 {
            continue;
        }
        let px = (w / k) as usize * (h / k) as usize;
        for e in &encodings {
            if px * e.bytes_per_pixel() == depth_len {
                return Some(json!({"width": w / k, "height": h / k, "encoding": enc_name(*e)}));
            }
        }
    }
    None
}

/// The frames of a folder (those with all four files and an 8-byte time).
fn list_frames(dir: &Path) -> Result<Vec<FrameFiles>, CaptureError> {
    let entries = std::fs::read_dir(dir).map_err(|e| CaptureError::Recording {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let mut frames = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Some(num) = name
            .strip_prefix("time_")
            .and_then(|r| r.strip_suffix(".data"))
        else {
            continue;
        };
        let Ok(n) = num.parse::<u32>() else { continue };
        if n.to_string() != num {
            continue; // zero-padded names cannot be reproduced by index
        }
        let Ok(t) = std::fs::read(e.path()) else {
            continue;
        };
        let Ok(t8) = <[u8; 8]>::try_from(t.as_slice()) else {
            continue;
        };
        let complete = ["image_{}.jpeg", "depth_{}.data", "intrinsic_{}.data"]
            .iter()
            .all(|p| dir.join(p.replace("{}", num)).is_file());
        if complete {
            frames.push(FrameFiles {
                n,
                timestamp_ns: i64::from_le_bytes(t8),
            });
        }
    }
    frames.sort_by_key(|f| (f.timestamp_ns, f.n));
    Ok(frames)
}

/// Things to send, in time order.
enum Item {
    Frame(FrameFiles),
    Imu(Vec<u8>),
}

/// Live counters of a replay, readable from another thread (e.g. to see
/// how far it got when the server died).
#[derive(Debug, Default)]
pub struct ReplayProgress {
    /// Frames sent.
    pub frames_sent: std::sync::atomic::AtomicU64,
    /// Frames acknowledged as stored.
    pub frames_acked: std::sync::atomic::AtomicU64,
}

/// Streams `dir` to `server_url`.
pub fn replay_recording(
    dir: &Path,
    server_url: &str,
    token: &str,
    config: &ReplayConfig,
) -> Result<ReplayReport, CaptureError> {
    replay_recording_with_progress(dir, server_url, token, config, &ReplayProgress::default())
}

/// [`replay_recording`], updating `progress` as it goes.
pub fn replay_recording_with_progress(
    dir: &Path,
    server_url: &str,
    token: &str,
    config: &ReplayConfig,
    progress: &ReplayProgress,
) -> Result<ReplayReport, CaptureError> {
    let timeout = Duration::from_secs_f64(config.timeout_s.max(0.1));
    if !(config.speed.is_finite() && config.speed >= 0.0)
        || config.imu_rows_per_message == 0
        || config.joint_lines_per_message == 0
    {
        return Err(CaptureError::Config(
            "speed must be >= 0 and the block sizes > 0".into(),
        ));
    }
    let folder = dir
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_default();
    let parsed = f2e_io::parse_recording_name(&folder);
    let frames = list_frames(dir)?;
    let imu = std::fs::read(dir.join("IMU.data")).unwrap_or_default();
    let imu = &imu[..imu.len() - imu.len() % IMU_ROW_BYTES];
    let joints = std::fs::read_to_string(dir.join("joints.txt")).ok();
    let meta_json = std::fs::read_to_string(dir.join("meta.json")).ok();
    let declared = meta_json
        .as_deref()
        .and_then(|t| serde_json::from_str::<Value>(t).ok())
        .and_then(|v| v.as_object().map(DeclaredDepth::from_meta))
        .transpose()
        .map_err(|e| CaptureError::Recording {
            path: dir.join("meta.json").display().to_string(),
            message: e.to_string(),
        })?
        .unwrap_or_default();

    let auth = json!({"token": token, "device": "fit2ear replay"});
    let mut client = SioClient::connect(server_url, &auth, timeout)?;
    let mut session = Session {
        progress,
        client,
        window: 0,
        pending: BTreeMap::new(),
        report: ReplayReport::default(),
        stop_requested: false,
        start_request: None,
        timeout,
        declared,
    };
    session.wait_for(|s| s.window > 0, Instant::now() + timeout)?;

    let (label, side, capture, card) = if config.wait_for_start {
        session.wait_for(
            |s| s.start_request.is_some(),
            Instant::now() + Duration::from_secs(24 * 3600),
        )?;
        let r = session.start_request.clone().unwrap_or(Value::Null);
        let s = |k: &str| r.get(k).and_then(Value::as_str).unwrap_or("").to_string();
        (
            s("label"),
            s("side"),
            s("capture"),
            r.get("feature_card")
                .and_then(Value::as_bool)
                .unwrap_or(false),
        )
    } else {
        let p = parsed.clone().ok_or_else(|| CaptureError::Recording {
            path: dir.display().to_string(),
            message: "the folder name is not {label}_{side}_{capture}[_F]; pass a label".into(),
        })?;
        let side = match p.side {
            f2e_io::Side::Left => "L",
            f2e_io::Side::Right => "R",
        };
        let capture = match p.capture {
            f2e_io::Capture::Robot => "R",
            f2e_io::Capture::Hand => "H",
        };
        (
            p.label,
            side.to_string(),
            capture.to_string(),
            p.feature_card,
        )
    };
    let label = config.label.clone().unwrap_or(label);
    let mut start = json!({"label": label, "side": side, "capture": capture, "feature_card": card});
    if let Some(m) = &meta_json {
        start["meta_json"] = json!(m);
    }
    let ack = session.call("scan_start", vec![Arg::Json(start)])?;
    if ack.get("ok").and_then(Value::as_bool) != Some(true) {
        return Err(CaptureError::Replay(format!("scan_start refused: {ack}")));
    }
    session.report.scan = ack
        .get("scan")
        .and_then(Value::as_str)
        .unwrap_or("")
        .to_string();
    let t_start = Instant::now();

    // Joint log first (it is on the arm's clock, not the phone's).
    if let Some(text) = &joints {
        let lines: Vec<&str> = text.split_inclusive('\n').collect();
        for chunk in lines.chunks(config.joint_lines_per_message) {
            let block: String = chunk.concat();
            let ack = session.call(
                "joints",
                vec![
                    Arg::Json(json!({"lines": chunk.len()})),
                    Arg::Bin(block.clone().into_bytes()),
                ],
            )?;
            if ack.get("ok").and_then(Value::as_bool) != Some(true) {
                return Err(CaptureError::Replay(format!("joints refused: {ack}")));
            }
            session.report.joint_lines_sent += chunk.len() as u64;
            session.report.bytes_sent += block.len() as u64;
        }
    }

    // Frames and IMU blocks merged by time.
    let mut items: Vec<(i64, Item)> = frames
        .iter()
        .map(|f| (f.timestamp_ns, Item::Frame(f.clone())))
        .collect();
    for block in imu.chunks(IMU_ROW_BYTES * config.imu_rows_per_message) {
        let t = i64::from_le_bytes(std::array::from_fn(|b| block[b]));
        items.push((t, Item::Imu(block.to_vec())));
    }
    items.sort_by_key(|(t, item)| (*t, matches!(item, Item::Frame(_))));
    let t0 = items.first().map_or(0, |(t, _)| *t);
    let mut n_offset = 0u32;
    'outer: loop {
        let pass_start = Instant::now();
        for (t, item) in &items {
            if session.stop_requested {
                break 'outer;
            }
            if config.speed > 0.0 {
                let due = pass_start
                    + Duration::from_secs_f64(((t - t0).max(0) as f64 * 1e-9) / config.speed);
                session.pump_until(due)?;
            }
            match item {
                Item::Frame(f) => session.send_frame(dir, f, n_offset)?,
                Item::Imu(block) => session.send_imu(block)?,
            }
        }
        if !(config.repeat && config.wait_for_start) {
            break;
        }
        n_offset += frames.iter().map(|f| f.n + 1).max().unwrap_or(0);
    }
    session.wait_for(|s| s.pending.is_empty(), Instant::now() + timeout)?;
    if config.wait_for_start && !session.stop_requested {
        session.wait_for(
            |s| s.stop_requested,
            Instant::now() + Duration::from_secs(24 * 3600),
        )?;
    }
    let stop = session.call("scan_stop", vec![Arg::Json(json!({}))])?;
    session.report.duration_s = t_start.elapsed().as_secs_f64();
    session.report.stop_ack = stop.clone();
    client = session.client;
    client.close();
    if stop.get("ok").and_then(Value::as_bool) != Some(true) {
        return Err(CaptureError::Replay(format!("scan_stop refused: {stop}")));
    }
    Ok(session.report)
}

/// What an outstanding emit was.
#[derive(Clone, Debug)]
enum Pending {
    Frame(FrameFiles, u32),
    Imu,
    Call,
}

struct Session<'a> {
    progress: &'a ReplayProgress,
    client: SioClient,
    window: usize,
    pending: BTreeMap<u64, Pending>,
    report: ReplayReport,
    stop_requested: bool,
    start_request: Option<Value>,
    timeout: Duration,
    /// What the recording's `meta.json` declares about its depth files.
    declared: DeclaredDepth,
}

impl Session<'_> {
    /// Handles one incoming packet; returns the data of a `Call` ack.
    fn handle(
        &mut self,
        inc: Incoming,
        dir_for_resend: Option<&Path>,
    ) -> Result<Option<(u64, Value)>, CaptureError> {
        match inc {
            Incoming::Event { name, data } => {
                match name.as_str() {
                    "paired" => {
                        self.window = data
                            .get("max_unacked_frames")
                            .and_then(Value::as_u64)
                            .unwrap_or(8)
                            .max(1) as usize;
                    }
                    "start_request" => self.start_request = Some(data),
                    "stop_request" => self.stop_requested = true,
                    "error" => tracing::warn!("server error event: {data}"),
                    _ => {}
                }
                Ok(None)
            }
            Incoming::Ack { id, data } => {
                let Some(p) = self.pending.remove(&id) else {
                    return Ok(None);
                };
                let ok = data.get("ok").and_then(Value::as_bool) == Some(true);
                match p {
                    Pending::Frame(f, off) => {
                        if ok {
                            self.report.frames_acked += 1;
                            self.progress
                                .frames_acked
                                .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                        } else if data.get("retry").and_then(Value::as_bool) == Some(true) {
                            self.report.frames_resent += 1;
                            let dir = dir_for_resend.ok_or_else(|| {
                                CaptureError::Replay("resend without a folder".into())
                            })?;
                            std::thread::sleep(Duration::from_millis(5));
                            self.emit_frame(dir, &f, off)?;
                        } else {
                            return Err(CaptureError::Replay(format!(
                                "frame {} refused: {data}",
                                f.n
                            )));
                        }
                    }
                    Pending::Imu => {
                        if !ok {
                            return Err(CaptureError::Replay(format!("imu refused: {data}")));
                        }
                    }
                    Pending::Call => return Ok(Some((id, data))),
                }
                Ok(None)
            }
        }
    }

    fn wait_for(
        &mut self,
        cond: impl Fn(&Self) -> bool,
        deadline: Instant,
    ) -> Result<(), CaptureError> {
        self.wait_for_in(cond, deadline, None)
    }

    fn wait_for_in(
        &mut self,
        cond: impl Fn(&Self) -> bool,
        deadline: Instant,
        dir: Option<&Path>,
    ) -> Result<(), CaptureError> {
        while !cond(self) {
            let step = (Instant::now() + self.timeout).min(deadline);
            match self.client.poll(step)? {
                Some(inc) => {
                    self.handle(inc, dir)?;
                }
                None if Instant::now() >= deadline => {
                    return Err(CaptureError::Replay(
                        "timed out waiting for the server".into(),
                    ));
                }
                None => {}
            }
        }
        Ok(())
    }

    /// Reads and handles packets until `due`.
    fn pump_until(&mut self, due: Instant) -> Result<(), CaptureError> {
        while Instant::now() < due {
            if let Some(inc) = self.client.poll(due)? {
                self.handle(inc, None)?;
            }
        }
        Ok(())
    }

    /// Emits and waits for this emit's ack.
    fn call(&mut self, event: &str, args: Vec<Arg>) -> Result<Value, CaptureError> {
        let id = self.client.emit(event, args)?;
        self.pending.insert(id, Pending::Call);
        let deadline = Instant::now() + self.timeout;
        loop {
            let Some(inc) = self.client.poll(deadline)? else {
                return Err(CaptureError::Replay(format!("no answer to {event}")));
            };
            if let Some((got, data)) = self.handle(inc, None)?
                && got == id
            {
                return Ok(data);
            }
        }
    }

    fn emit_frame(
        &mut self,
        dir: &Path,
        f: &FrameFiles,
        n_offset: u32,
    ) -> Result<(), CaptureError> {
        let (jpeg, depth, intrinsics, layout) = read_frame(dir, f.n, &self.declared)?;
        let bytes = (jpeg.len() + depth.len() + intrinsics.len() + 8) as u64;
        let header = json!({"n": f.n + n_offset, "timestamp_ns": f.timestamp_ns.to_string(), "depth": layout});
        let id = self.client.emit(
            "frame",
            vec![
                Arg::Json(header),
                Arg::Bin(jpeg),
                Arg::Bin(depth),
                Arg::Bin(intrinsics),
            ],
        )?;
        self.pending.insert(id, Pending::Frame(f.clone(), n_offset));
        self.report.bytes_sent += bytes;
        Ok(())
    }

    fn frames_in_flight(&self) -> usize {
        self.pending
            .values()
            .filter(|p| matches!(p, Pending::Frame(..)))
            .count()
    }

    fn send_frame(
        &mut self,
        dir: &Path,
        f: &FrameFiles,
        n_offset: u32,
    ) -> Result<(), CaptureError> {
        let window = self.window;
        let deadline = Instant::now() + self.timeout;
        self.wait_for_in(|s| s.frames_in_flight() < window, deadline, Some(dir))?;
        self.emit_frame(dir, f, n_offset)?;
        self.report.frames_sent += 1;
        self.progress
            .frames_sent
            .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        Ok(())
    }

    fn send_imu(&mut self, block: &[u8]) -> Result<(), CaptureError> {
        let deadline = Instant::now() + self.timeout;
        self.wait_for(
            |s| !s.pending.values().any(|p| matches!(p, Pending::Imu)),
            deadline,
        )?;
        let rows = block.len() / IMU_ROW_BYTES;
        let id = self.client.emit(
            "imu",
            vec![Arg::Json(json!({"rows": rows})), Arg::Bin(block.to_vec())],
        )?;
        self.pending.insert(id, Pending::Imu);
        self.report.imu_rows_sent += rows as u64;
        self.report.bytes_sent += block.len() as u64;
        Ok(())
    }
}

/// Recording folders of a dataset, for replaying several.
pub fn recordings_in(dataset: &Path) -> Vec<PathBuf> {
    f2e_io::list_recordings(dataset).unwrap_or_default()
}
