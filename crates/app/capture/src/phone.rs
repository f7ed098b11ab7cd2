//! The Socket.IO side: pairing, `scan_start`, `frame`, `imu`, `joints`,
//! `scan_stop`, disconnects. Each message is checked, stored through
//! [`crate::storage`] off the async threads, and acknowledged once on disk.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use bytes::Bytes;
use serde_json::json;
use socketioxide::extract::{AckSender, SocketRef, State, TryData};
use socketioxide::handler::ConnectHandler;
use socketioxide::socket::DisconnectReason;

use crate::CaptureError;
use crate::app::{ActiveScan, App, Session, lock};
use crate::depth_layout::{DeclaredDepth, ScanDepth, ScanMeta};
use crate::preview::DepthPreview;
use crate::protocol::{
    FrameHeader, ImuHeader, JointsHeader, PROTOCOL_VERSION, ScanStart, check_frame, check_imu,
    check_joint_text, check_meta, default_meta,
};
use crate::scan_name::ScanName;
use crate::storage::ScanWriter;
use crate::token::token_matches;

/// The pairing payload (`auth` of the Socket.IO connection).
#[derive(Debug, Default, serde::Deserialize)]
struct Auth {
    #[serde(default)]
    token: Option<String>,
    #[serde(default)]
    device: Option<String>,
}

/// Why a connection was refused (sent to the client as `connect_error`).
#[derive(Debug)]
struct Refused(String);

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Registers the namespace `/` on `io`.
pub fn register(io: &socketioxide::SocketIo) {
    io.ns("/", on_connect.with(check_token));
}

async fn check_token(
    s: SocketRef,
    TryData(auth): TryData<Auth>,
    State(app): State<Arc<App>>,
) -> Result<(), Refused> {
    let peer = peer_of(&s);
    let auth = auth.unwrap_or_default();
    match auth.token.as_deref() {
        None | Some("") => {
            app.refuse(format!("connection from {peer} without a pairing token"));
            Err(Refused(
                "missing pairing token: connect with auth {\"token\": \"<TOKEN>\"}".into(),
            ))
        }
        Some(t) if !token_matches(t, &app.token) => {
            app.refuse(format!("connection from {peer} with a wrong pairing token"));
            Err(Refused("wrong pairing token".into()))
        }
        Some(_) => Ok(()),
    }
}

fn peer_of(s: &SocketRef) -> String {
    s.req_parts()
        .extensions
        .get::<axum::extract::ConnectInfo<std::net::SocketAddr>>()
        .map_or_else(|| "unknown peer".to_string(), |c| c.0.to_string())
}

async fn on_connect(s: SocketRef, TryData(auth): TryData<Auth>, State(app): State<Arc<App>>) {
    let device = auth.ok().and_then(|a| a.device).map(|d| {
        d.chars()
            .filter(|c| !c.is_control())
            .take(64)
            .collect::<String>()
    });
    let peer = peer_of(&s);
    app.event(format!(
        "phone paired: {} ({peer}, {})",
        s.id,
        device.as_deref().unwrap_or("unnamed device")
    ));
    lock(&app.sessions).insert(
        s.id.to_string(),
        Session {
            sid: s.id,
            device: device.clone(),
            peer,
            scan: None,
        },
    );
    let _ = s.emit(
        "paired",
        &json!({
            "protocol": PROTOCOL_VERSION,
            "session": s.id.to_string(),
            "max_unacked_frames": app.config.max_unacked_frames,
            "max_message_bytes": app.config.max_message_bytes,
            "imu_columns": 17,
        }),
    );
    s.on("scan_start", on_scan_start);
    s.on("frame", on_frame);
    s.on("imu", on_imu);
    s.on("joints", on_joints);
    s.on("scan_stop", on_scan_stop);
    s.on_disconnect(on_disconnect);
}

/// Acknowledges an error (and emits `error` for clients that asked no ack).
fn fail(s: &SocketRef, ack: AckSender, app: &App, event: &str, err: &CaptureError) {
    app.refuse(format!("{event} from {}: {err}", s.id));
    let body = json!({"ok": false, "error": err.to_string()});
    let _ = s.emit("error", &json!({"event": event, "error": err.to_string()}));
    let _ = ack.send(&body);
}

async fn on_scan_start(
    s: SocketRef,
    TryData(start): TryData<ScanStart>,
    ack: AckSender,
    State(app): State<Arc<App>>,
) {
    let result = begin_scan(
        &s,
        start.map_err(|e| CaptureError::Protocol(format!("scan_start: {e}"))),
        &app,
    )
    .await;
    match result {
        Ok(scan) => {
            app.event(format!("scan started: {} by {}", scan.folder, s.id));
            let _ = ack.send(&json!({"ok": true, "scan": scan.folder, "max_unacked_frames": app.config.max_unacked_frames}));
        }
        Err(e) => fail(&s, ack, &app, "scan_start", &e),
    }
}

async fn begin_scan(
    s: &SocketRef,
    start: Result<ScanStart, CaptureError>,
    app: &Arc<App>,
) -> Result<Arc<ActiveScan>, CaptureError> {
    let start = start?;
    let sid = s.id.to_string();
    let device = {
        let sessions = lock(&app.sessions);
        let session = sessions
            .get(&sid)
            .ok_or_else(|| CaptureError::Protocol("not paired".into()))?;
        if let Some(scan) = &session.scan {
            return Err(CaptureError::Protocol(format!(
                "scan {} is still running: send scan_stop first",
                scan.folder
            )));
        }
        session.device.clone()
    };
    let name = ScanName::new(
        &start.label,
        &start.side,
        &start.capture,
        start.feature_card,
    )?;
    let (meta, meta_text) = check_meta(&start, &app.config)?;
    let meta = if meta_text.is_none() && meta.is_empty() {
        default_meta(name.capture, device.as_deref())
    } else {
        meta
    };
    let declared = DeclaredDepth::from_meta(&meta)?;
    let scan_meta = ScanMeta {
        map: meta,
        text: meta_text,
        provisional_stale: false,
    };
    let meta = scan_meta.map.clone();
    let data_dir = app.data_dir.clone();
    let writer = tokio::task::spawn_blocking(move || -> Result<ScanWriter, CaptureError> {
        // Two phones starting the same name at once: the loser of the
        // create_dir race takes the next free suffix.
        let mut attempts = 0;
        loop {
            let dir = name.free_folder(&data_dir)?;
            match ScanWriter::create(&dir, &meta) {
                Err(CaptureError::Io { source, .. })
                    if source.kind() == std::io::ErrorKind::AlreadyExists && attempts < 16 =>
                {
                    attempts += 1;
                }
                r => return r,
            }
        }
    })
    .await
    .map_err(|e| CaptureError::Protocol(format!("storage task failed: {e}")))??;
    let folder = writer
        .dir()
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_default();
    let scan = Arc::new(ActiveScan {
        folder,
        capture: start
            .capture
            .chars()
            .next()
            .map_or('H', |c| c.to_ascii_uppercase()),
        writer: Mutex::new(Some(writer)),
        permits: Arc::new(tokio::sync::Semaphore::new(app.config.max_unacked_frames)),
        meta: Mutex::new(scan_meta),
        depth: Mutex::new(ScanDepth {
            declared,
            layout: None,
        }),
        append_busy: AtomicBool::new(false),
        frames: AtomicU64::new(0),
        imu_rows: AtomicU64::new(0),
        busy_refusals: AtomicU64::new(0),
        errors: AtomicU64::new(0),
        started: Instant::now(),
        preview: Mutex::new(None),
        robot_stop: Arc::new(AtomicBool::new(false)),
        robot_state: Arc::new(Mutex::new(if app.robot.is_some() {
            "idle".into()
        } else {
            "no arm configured".into()
        })),
        robot_thread: Mutex::new(None),
    });
    if scan.capture == 'R'
        && let Some(robot) = app.robot.clone()
    {
        match crate::robot::start_sweep(robot, scan.clone()) {
            Ok(t) => *lock(&scan.robot_thread) = Some(t),
            Err(e) => *lock(&scan.robot_state) = format!("error: {e}"),
        }
    }
    if let Some(session) = lock(&app.sessions).get_mut(&sid) {
        session.scan = Some(scan.clone());
    }
    Ok(scan)
}

/// Checks a frame's depth layout against its scan's; the scan's first frame
/// fixes the layout (where `meta.json` did not) and brings the metadata in
/// line with it.
fn fix_depth_layout(
    scan: &ActiveScan,
    h: &FrameHeader,
    jpeg: &[u8],
    depth_len: usize,
) -> Result<(), CaptureError> {
    let mut depth = lock(&scan.depth);
    if depth.accept(h.n, h.depth)? {
        let declared = depth.declared;
        lock(&scan.meta).first_frame(
            &declared,
            &h.depth,
            depth_len,
            crate::replay::jpeg_size(jpeg),
        );
    }
    Ok(())
}

fn no_scan() -> CaptureError {
    CaptureError::Protocol("no scan running: send scan_start first".into())
}

async fn on_frame(
    s: SocketRef,
    TryData(data): TryData<(FrameHeader, Bytes, Bytes, Bytes)>,
    ack: AckSender,
    State(app): State<Arc<App>>,
) {
    let Some(scan) = app.scan_of(&s.id.to_string()) else {
        return fail(&s, ack, &app, "frame", &no_scan());
    };
    let (h, jpeg, depth, intrinsics) = match data {
        Ok(d) => d,
        Err(e) => {
            scan.errors.fetch_add(1, Ordering::Relaxed);
            let e = CaptureError::Protocol(format!(
                "frame: expected [header, jpeg, depth, intrinsics] ({e})"
            ));
            return fail(&s, ack, &app, "frame", &e);
        }
    };
    let Ok(permit) = scan.permits.clone().try_acquire_owned() else {
        scan.busy_refusals.fetch_add(1, Ordering::Relaxed);
        let _ = ack.send(&json!({"ok": false, "error": "busy: too many unacknowledged frames", "retry": true, "n": h.n}));
        return;
    };
    if let Err(e) = check_frame(&h, &jpeg, &depth, &intrinsics, &app.config)
        .and_then(|()| fix_depth_layout(&scan, &h, &jpeg, depth.len()))
    {
        scan.errors.fetch_add(1, Ordering::Relaxed);
        return fail(&s, ack, &app, "frame", &e);
    }
    let n = h.n;
    let scan2 = scan.clone();
    let depth2 = depth.clone();
    let stored = tokio::task::spawn_blocking(move || -> Result<(), CaptureError> {
        let time = h.timestamp_ns.ns().to_le_bytes();
        let mut guard = lock(&scan2.writer);
        let w = guard.as_mut().ok_or_else(no_scan)?;
        {
            // The first frame fixed the layout: say so before storing frames.
            let mut meta = lock(&scan2.meta);
            if meta.provisional_stale {
                w.rewrite_provisional_meta(&meta.map)?;
                meta.provisional_stale = false;
            }
        }
        w.write_frame_files(n, &jpeg, &depth2, &intrinsics, &time)?;
        *lock(&scan2.preview) = Some(DepthPreview {
            n,
            width: h.depth.width,
            height: h.depth.height,
            encoding: h.depth.encoding,
            bytes: depth2,
        });
        Ok(())
    })
    .await
    .map_err(|e| CaptureError::Protocol(format!("storage task failed: {e}")))
    .and_then(|r| r);
    drop(permit);
    match stored {
        Ok(()) => {
            let frames = scan.frames.fetch_add(1, Ordering::Relaxed) + 1;
            let _ = ack.send(&json!({"ok": true, "n": n, "frames": frames}));
        }
        Err(e) => {
            scan.errors.fetch_add(1, Ordering::Relaxed);
            fail(&s, ack, &app, "frame", &e);
        }
    }
}

/// Runs an append (IMU or joints) if none is running for this scan.
async fn sequential_append(
    scan: &Arc<ActiveScan>,
    work: impl FnOnce(&mut ScanWriter) -> Result<(), CaptureError> + Send + 'static,
) -> Result<(), CaptureError> {
    if scan
        .append_busy
        .compare_exchange(false, true, Ordering::SeqCst, Ordering::SeqCst)
        .is_err()
    {
        return Err(CaptureError::Busy(
            "the previous imu/joints block is not acknowledged yet; send them one at a time".into(),
        ));
    }
    let scan2 = scan.clone();
    let r = tokio::task::spawn_blocking(move || {
        let mut guard = lock(&scan2.writer);
        let w = guard.as_mut().ok_or_else(no_scan)?;
        work(w)
    })
    .await
    .map_err(|e| CaptureError::Protocol(format!("storage task failed: {e}")))
    .and_then(|r| r);
    scan.append_busy.store(false, Ordering::SeqCst);
    r
}

async fn on_imu(
    s: SocketRef,
    TryData(data): TryData<(ImuHeader, Bytes)>,
    ack: AckSender,
    State(app): State<Arc<App>>,
) {
    let Some(scan) = app.scan_of(&s.id.to_string()) else {
        return fail(&s, ack, &app, "imu", &no_scan());
    };
    let result = match data {
        Err(e) => Err(CaptureError::Protocol(format!(
            "imu: expected [header, rows] ({e})"
        ))),
        Ok((h, rows)) => match check_imu(&h, &rows, &app.config) {
            Err(e) => Err(e),
            Ok(()) => sequential_append(&scan, move |w| w.append_imu_bytes(&rows))
                .await
                .map(|()| h.rows),
        },
    };
    match result {
        Ok(k) => {
            let total = scan.imu_rows.fetch_add(k as u64, Ordering::Relaxed) + k as u64;
            let _ = ack.send(&json!({"ok": true, "rows": total}));
        }
        Err(e) => {
            scan.errors.fetch_add(1, Ordering::Relaxed);
            fail(&s, ack, &app, "imu", &e);
        }
    }
}

async fn on_joints(
    s: SocketRef,
    TryData(data): TryData<(JointsHeader, Bytes)>,
    ack: AckSender,
    State(app): State<Arc<App>>,
) {
    let Some(scan) = app.scan_of(&s.id.to_string()) else {
        return fail(&s, ack, &app, "joints", &no_scan());
    };
    let result = match data {
        Err(e) => Err(CaptureError::Protocol(format!(
            "joints: expected [header, text] ({e})"
        ))),
        Ok((h, text)) => match check_joint_text(&h, &text, &app.config) {
            Err(e) => Err(e),
            Ok(t) => {
                let t = t.to_string();
                sequential_append(&scan, move |w| w.append_joint_text(&t))
                    .await
                    .map(|()| h.lines)
            }
        },
    };
    match result {
        Ok(k) => {
            let _ = ack.send(&json!({"ok": true, "lines": k}));
        }
        Err(e) => {
            scan.errors.fetch_add(1, Ordering::Relaxed);
            fail(&s, ack, &app, "joints", &e);
        }
    }
}

/// Ends a scan: waits for frames in flight, stops the arm, then either writes
/// the final `meta.json` (`complete`) or leaves it marked incomplete.
pub async fn end_scan(
    app: &App,
    scan: Arc<ActiveScan>,
    complete: bool,
) -> Result<crate::storage::ScanCounts, CaptureError> {
    let window = app.config.max_unacked_frames as u32;
    let _drain = scan.permits.acquire_many(window).await;
    scan.robot_stop.store(true, Ordering::SeqCst);
    let thread = lock(&scan.robot_thread).take();
    let scan2 = scan.clone();
    tokio::task::spawn_blocking(move || {
        if let Some(t) = thread {
            let _ = t.join();
        }
        // Wait for an IMU/joints block in flight.
        while scan2.append_busy.load(Ordering::SeqCst) {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let writer = lock(&scan2.writer).take().ok_or_else(no_scan)?;
        if complete {
            let text = lock(&scan2.meta).final_text();
            writer.finish(&text)
        } else {
            Ok(writer.abandon())
        }
    })
    .await
    .map_err(|e| CaptureError::Protocol(format!("storage task failed: {e}")))?
}

async fn on_scan_stop(s: SocketRef, ack: AckSender, State(app): State<Arc<App>>) {
    let scan = lock(&app.sessions)
        .get_mut(&s.id.to_string())
        .and_then(|x| x.scan.take());
    let Some(scan) = scan else {
        return fail(&s, ack, &app, "scan_stop", &no_scan());
    };
    let folder = scan.folder.clone();
    match end_scan(&app, scan, true).await {
        Ok(c) => {
            app.event(format!(
                "scan finished: {folder} ({} frames, {} IMU rows, {} joint lines)",
                c.frames, c.imu_rows, c.joint_lines
            ));
            let _ = ack.send(&json!({"ok": true, "scan": folder, "frames": c.frames, "imu_rows": c.imu_rows, "joint_lines": c.joint_lines, "complete": true}));
        }
        Err(e) => fail(&s, ack, &app, "scan_stop", &e),
    }
}

async fn on_disconnect(s: SocketRef, reason: DisconnectReason, State(app): State<Arc<App>>) {
    let session = lock(&app.sessions).remove(&s.id.to_string());
    app.event(format!("phone left: {} ({reason:?})", s.id));
    if let Some(scan) = session.and_then(|x| x.scan) {
        let folder = scan.folder.clone();
        match end_scan(&app, scan, false).await {
            Ok(c) => app.event(format!(
                "scan cut off by disconnect: {folder} kept incomplete with {} frames",
                c.frames
            )),
            Err(e) => app.event(format!("scan cut off: {folder}: {e}")),
        }
    }
}
