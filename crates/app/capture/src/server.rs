//! Starting the capture server: one axum router with the web app, the JSON
//! API and the Socket.IO endpoint (`/socket.io/`), on one address.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicU64;
use std::sync::{Mutex, OnceLock};

use crate::CaptureError;
use crate::app::{App, RobotSettings};
use crate::protocol::CaptureConfig;

/// How to run the server.
#[derive(Clone, Debug)]
pub struct ServeOptions {
    /// The data folder (created if missing).
    pub data_dir: PathBuf,
    /// Address to listen on.
    pub bind: SocketAddr,
    /// Must be true to listen on anything but loopback.
    pub allow_remote: bool,
    /// The pairing token (None: a fresh random one).
    pub token: Option<String>,
    /// Limits.
    pub config: CaptureConfig,
    /// The arm, if the server drives one.
    pub robot: Option<RobotSettings>,
    /// The `fit2ear` binary for the page's "reconstruct" button.
    pub fit2ear_exe: Option<PathBuf>,
}

/// A server running on the current tokio runtime.
pub struct RunningServer {
    /// Where it listens (the real port when 0 was asked).
    pub addr: SocketAddr,
    /// The pairing token.
    pub token: String,
    /// Scans found cut off at start (kept as incomplete).
    pub recovered: Vec<PathBuf>,
    /// Shared state (for tests and status).
    pub app: Arc<App>,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    task: tokio::task::JoinHandle<()>,
}

impl RunningServer {
    /// Stops accepting and waits for the server task.
    pub async fn shutdown(mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        let _ = self.task.await;
    }

    /// Waits until the server ends (it only ends on error or shutdown).
    pub async fn wait(self) {
        let _ = self.task.await;
    }
}

/// Binds, recovers scans a crash cut off, and starts serving.
pub async fn start(options: ServeOptions) -> Result<RunningServer, CaptureError> {
    if !options.bind.ip().is_loopback() && !options.allow_remote {
        return Err(CaptureError::Config(format!(
            "{} is not a loopback address: pass --allow-remote to let phones on the network connect",
            options.bind
        )));
    }
    std::fs::create_dir_all(&options.data_dir).map_err(|e| {
        CaptureError::io(
            format!("creating data folder {}", options.data_dir.display()),
            e,
        )
    })?;
    let data_dir = options
        .data_dir
        .canonicalize()
        .map_err(|e| CaptureError::io(format!("resolving {}", options.data_dir.display()), e))?;
    let recovered = crate::storage::recover_incomplete(&data_dir)?;
    let listener = tokio::net::TcpListener::bind(options.bind)
        .await
        .map_err(|e| CaptureError::io(format!("binding {}", options.bind), e))?;
    let addr = listener
        .local_addr()
        .map_err(|e| CaptureError::io("reading the bound address", e))?;
    let token = options
        .token
        .clone()
        .unwrap_or_else(crate::token::new_token);
    let host = if addr.ip().is_unspecified() {
        "<this computer's address>".to_string()
    } else {
        addr.to_string()
    };
    let app = Arc::new(App {
        data_dir,
        token: token.clone(),
        config: options.config.clone(),
        public_url: format!("http://{host}"),
        robot: options.robot.clone(),
        fit2ear_exe: options.fit2ear_exe.clone(),
        sessions: Mutex::new(Default::default()),
        events: Mutex::new(Default::default()),
        reconstructions: Mutex::new(Default::default()),
        io: OnceLock::new(),
        refusals: AtomicU64::new(0),
    });
    for r in &recovered {
        app.event(format!(
            "found a scan cut off earlier, kept as incomplete: {}",
            r.display()
        ));
    }
    let (layer, io) = socketioxide::SocketIo::builder()
        .max_payload(options.config.max_message_bytes)
        .ws_max_message_size(options.config.max_message_bytes as usize)
        .ws_max_frame_size(options.config.max_message_bytes as usize)
        .max_buffer_size(4 * options.config.max_unacked_frames.max(16))
        .with_state(app.clone())
        .build_layer();
    crate::phone::register(&io);
    let _ = app.io.set(io);
    let router = crate::web::router(app.clone()).layer(layer);
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let task = tokio::spawn(async move {
        let service = router.into_make_service_with_connect_info::<SocketAddr>();
        let server = axum::serve(listener, service).with_graceful_shutdown(async move {
            let _ = rx.await;
        });
        if let Err(e) = server.await {
            tracing::error!("capture server stopped: {e}");
        }
    });
    app.event(format!(
        "listening on http://{addr} (data in {})",
        app.data_dir.display()
    ));
    Ok(RunningServer {
        addr,
        token,
        recovered,
        app,
        shutdown: Some(tx),
        task,
    })
}

/// Runs the server on its own tokio runtime until Ctrl-C (or SIGTERM),
/// calling `on_ready` once it listens (the CLI prints the token there).
pub fn serve_blocking(
    options: ServeOptions,
    on_ready: impl FnOnce(&RunningServer),
) -> Result<(), CaptureError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| CaptureError::io("starting the async runtime", e))?;
    rt.block_on(async move {
        let server = start(options).await?;
        on_ready(&server);
        let app = server.app.clone();
        wait_for_signal().await;
        app.event("shutting down");
        // Scans still running stay marked incomplete, with every stored frame.
        let scans: Vec<_> = crate::app::lock(&app.sessions)
            .values_mut()
            .filter_map(|s| s.scan.take())
            .collect();
        for scan in scans {
            let _ = crate::phone::end_scan(&app, scan, false).await;
        }
        server.shutdown().await;
        Ok(())
    })
}

async fn wait_for_signal() {
    #[cfg(unix)]
    {
        let mut term =
            match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
                Ok(t) => t,
                Err(_) => {
                    let _ = tokio::signal::ctrl_c().await;
                    return;
                }
            };
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = term.recv() => {}
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}
