//! The operator's web app and its JSON API, served by the same binary: the
//! page and script are embedded (`include_str!`), so nothing is built at run
//! time. Every route here answers loopback clients only; phones use the
//! Socket.IO endpoint, which has its own token check.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::Ordering;

use axum::Json;
use axum::extract::{ConnectInfo, Path, Request, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::middleware::Next;
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use serde_json::json;

use crate::app::{App, lock};
use crate::token::token_matches;

const INDEX_HTML: &str = include_str!("../static/index.html");
const APP_JS: &str = include_str!("../static/app.js");

/// The routes (without the Socket.IO layer).
pub fn router(app: Arc<App>) -> axum::Router {
    axum::Router::new()
        .route("/", get(index))
        .route(
            "/app.js",
            get(|| async {
                (
                    [(header::CONTENT_TYPE, "text/javascript; charset=utf-8")],
                    APP_JS,
                )
            }),
        )
        .route("/qr.svg", get(qr_svg))
        .route("/api/status", get(status))
        .route("/api/recordings", get(recordings))
        .route("/api/preview/{folder}", get(preview))
        .route("/api/start", post(start))
        .route("/api/stop", post(stop))
        .route("/api/reconstruct/{folder}", post(reconstruct))
        .nest_service(
            "/data",
            tower_http::services::ServeDir::new(app.data_dir.clone()),
        )
        .layer(axum::middleware::from_fn(loopback_only))
        .with_state(app)
}

async fn loopback_only(
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    req: Request,
    next: Next,
) -> Response {
    if !peer.ip().is_loopback() {
        tracing::warn!(%peer, path = %req.uri().path(), "refused: the operator page answers loopback clients only");
        return (
            StatusCode::FORBIDDEN,
            "the operator page is only served to this computer\n",
        )
            .into_response();
    }
    next.run(req).await
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

async fn index(State(app): State<Arc<App>>) -> Html<String> {
    Html(
        INDEX_HTML
            .replace("{{TOKEN}}", &html_escape(&app.token))
            .replace("{{URL}}", &html_escape(&app.public_url))
            .replace(
                "{{DATA_DIR}}",
                &html_escape(&app.data_dir.display().to_string()),
            ),
    )
}

/// What the QR code says: the server URL and the token.
pub fn pairing_uri(app: &App) -> String {
    format!("{}/#token={}", app.public_url, app.token)
}

async fn qr_svg(State(app): State<Arc<App>>) -> Response {
    match qrcode::QrCode::new(pairing_uri(&app).as_bytes()) {
        Ok(code) => {
            let svg = code
                .render::<qrcode::render::svg::Color<'_>>()
                .min_dimensions(220, 220)
                .build();
            ([(header::CONTENT_TYPE, "image/svg+xml")], svg).into_response()
        }
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, format!("QR code: {e}")).into_response(),
    }
}

async fn status(State(app): State<Arc<App>>) -> Json<serde_json::Value> {
    let phones: Vec<serde_json::Value> = lock(&app.sessions)
        .iter()
        .map(|(sid, s)| {
            let scan = s.scan.as_ref().map(|sc| {
                json!({
                    "folder": sc.folder,
                    "frames": sc.frames.load(Ordering::Relaxed),
                    "imu_rows": sc.imu_rows.load(Ordering::Relaxed),
                    "imu_rate_hz": sc.imu_rate_hz(),
                    "drops": sc.busy_refusals.load(Ordering::Relaxed),
                    "errors": sc.errors.load(Ordering::Relaxed),
                    "elapsed_s": sc.started.elapsed().as_secs_f64(),
                    "robot": *lock(&sc.robot_state),
                    "preview_n": lock(&sc.preview).as_ref().map(|p| p.n),
                })
            });
            json!({"session": sid, "device": s.device, "peer": s.peer, "scan": scan})
        })
        .collect();
    let events: Vec<String> = lock(&app.events).iter().cloned().collect();
    Json(json!({
        "phones": phones,
        "events": events,
        "refusals": app.refusals.load(Ordering::Relaxed),
        "robot": app.robot.as_ref().map(|r| r.addr.clone()),
        "reconstructions": *lock(&app.reconstructions),
    }))
}

async fn recordings(State(app): State<Arc<App>>) -> Json<serde_json::Value> {
    let dir = app.data_dir.clone();
    let list = tokio::task::spawn_blocking(move || crate::recordings::list_facts(&dir))
        .await
        .unwrap_or_default();
    Json(json!(list))
}

async fn preview(State(app): State<Arc<App>>, Path(folder): Path<String>) -> Response {
    let p = lock(&app.sessions)
        .values()
        .filter_map(|s| s.scan.as_ref())
        .find(|s| s.folder == folder)
        .and_then(|s| lock(&s.preview).clone());
    let Some(p) = p else {
        return (StatusCode::NOT_FOUND, "no depth frame yet").into_response();
    };
    match tokio::task::spawn_blocking(move || p.to_png()).await {
        Ok(Ok(png)) => (
            [
                (header::CONTENT_TYPE, "image/png"),
                (header::CACHE_CONTROL, "no-store"),
            ],
            png,
        )
            .into_response(),
        _ => (StatusCode::INTERNAL_SERVER_ERROR, "preview failed").into_response(),
    }
}

/// API calls that change something need the token in `X-Fit2ear-Token`
/// (a custom header, so another web site cannot forge the request).
fn authorised(app: &App, headers: &HeaderMap) -> Result<(), Response> {
    let given = headers
        .get("x-fit2ear-token")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    if token_matches(given, &app.token) {
        Ok(())
    } else {
        app.refuse("web API call without the token header");
        Err((
            StatusCode::UNAUTHORIZED,
            Json(json!({"ok": false, "error": "missing or wrong X-Fit2ear-Token"})),
        )
            .into_response())
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct StartRequest {
    label: String,
    side: String,
    capture: String,
    #[serde(default)]
    feature_card: bool,
    #[serde(default)]
    session: Option<String>,
}

async fn start(
    State(app): State<Arc<App>>,
    headers: HeaderMap,
    Json(req): Json<StartRequest>,
) -> Response {
    if let Err(r) = authorised(&app, &headers) {
        return r;
    }
    if let Err(e) =
        crate::scan_name::ScanName::new(&req.label, &req.side, &req.capture, req.feature_card)
    {
        app.refuse(format!("start from the web page: {e}"));
        return (
            StatusCode::BAD_REQUEST,
            Json(json!({"ok": false, "error": e.to_string()})),
        )
            .into_response();
    }
    let target = {
        let sessions = lock(&app.sessions);
        sessions
            .iter()
            .find(|(sid, s)| s.scan.is_none() && req.session.as_ref().is_none_or(|w| w == *sid))
            .map(|(_, s)| s.sid)
    };
    let Some(sid) = target else {
        return (
            StatusCode::CONFLICT,
            Json(json!({"ok": false, "error": "no paired phone is free to start a scan"})),
        )
            .into_response();
    };
    let Some(socket) = app.io.get().and_then(|io| io.get_socket(sid)) else {
        return (
            StatusCode::CONFLICT,
            Json(json!({"ok": false, "error": "the phone has gone"})),
        )
            .into_response();
    };
    let body = json!({"label": req.label, "side": req.side, "capture": req.capture, "feature_card": req.feature_card});
    let _ = socket.emit("start_request", &body);
    app.event(format!(
        "start requested on {sid} for {}_{}_{}",
        req.label, req.side, req.capture
    ));
    Json(json!({"ok": true, "session": sid.to_string()})).into_response()
}

async fn stop(State(app): State<Arc<App>>, headers: HeaderMap) -> Response {
    if let Err(r) = authorised(&app, &headers) {
        return r;
    }
    let sids: Vec<_> = lock(&app.sessions)
        .values()
        .filter(|s| s.scan.is_some())
        .map(|s| s.sid)
        .collect();
    for sid in &sids {
        if let Some(socket) = app.io.get().and_then(|io| io.get_socket(*sid)) {
            let _ = socket.emit("stop_request", &json!({}));
        }
    }
    app.event(format!("stop requested on {} phone(s)", sids.len()));
    Json(json!({"ok": true, "phones": sids.len()})).into_response()
}

async fn reconstruct(
    State(app): State<Arc<App>>,
    headers: HeaderMap,
    Path(folder): Path<String>,
) -> Response {
    if let Err(r) = authorised(&app, &headers) {
        return r;
    }
    let Some(exe) = app.fit2ear_exe.clone() else {
        return (
            StatusCode::NOT_IMPLEMENTED,
            Json(json!({"ok": false, "error": "no fit2ear binary configured"})),
        )
            .into_response();
    };
    let valid = f2e_io::parse_recording_name(&folder).is_some()
        && !folder.contains(['/', '\\'])
        && folder != ".."
        && folder != ".";
    let dir = app.data_dir.join(&folder);
    // A real folder, not a symlink: the reconstruction is written into it,
    // and nothing may be written outside DIR.
    let real_dir = std::fs::symlink_metadata(&dir).is_ok_and(|m| m.is_dir());
    if !valid || !real_dir {
        app.refuse(format!(
            "reconstruct of unknown recording {:?}",
            folder.escape_debug().to_string()
        ));
        return (
            StatusCode::NOT_FOUND,
            Json(json!({"ok": false, "error": "no such recording"})),
        )
            .into_response();
    }
    if lock(&app.reconstructions)
        .get(&folder)
        .is_some_and(|s| s == "running")
    {
        return (
            StatusCode::CONFLICT,
            Json(json!({"ok": false, "error": "already running"})),
        )
            .into_response();
    }
    lock(&app.reconstructions).insert(folder.clone(), "running".into());
    app.event(format!("reconstruct started: {folder}"));
    let app2 = app.clone();
    std::thread::spawn(move || {
        let out = dir.join("reconstruction");
        let result = std::process::Command::new(&exe)
            .arg("reconstruct")
            .arg(&dir)
            .arg("--out")
            .arg(&out)
            .output();
        let state = match result {
            Ok(o) if o.status.success() => "done".to_string(),
            Ok(o) => {
                let err = String::from_utf8_lossy(&o.stderr);
                format!("failed: {}", err.lines().last().unwrap_or("no message"))
            }
            Err(e) => format!("failed: {e}"),
        };
        app2.event(format!("reconstruct {folder}: {state}"));
        lock(&app2.reconstructions).insert(folder, state);
    });
    Json(json!({"ok": true})).into_response()
}
