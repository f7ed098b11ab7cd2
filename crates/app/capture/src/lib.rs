//! # f2e_capture: the capture server, its web app and the phone stand-in
//!
//! The acquisition side of the Fit2Ear paper (§2.2): a phone streams RGB-D
//! frames and IMU samples over Socket.IO, the server writes each scan in the
//! recording layout (`shared/FORMAT.md`), drives the arm along the scanning
//! sweep, and serves a web page to run it all. The wire protocol is written
//! down in `docs/capture-protocol.md`.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`server`] | [`start`]: bind, recover cut-off scans, serve web + Socket.IO |
//! | [`phone`] | the Socket.IO handlers: pairing, scan start/stop, frames, IMU, joints |
//! | [`protocol`] | message types, limits ([`CaptureConfig`]) and their checks |
//! | [`depth_layout`] | one depth encoding and size per scan, declared in its `meta.json` |
//! | [`scan_name`] | safe folder names `{label}_{side}_{capture}[_F]`, never overwriting |
//! | [`storage`] | [`ScanWriter`]: frame-by-frame, fsynced, crash-tolerant writing |
//! | [`web`] | the operator page and its JSON API (loopback only) |
//! | [`recordings`] | facts of the recordings for the page's list |
//! | [`preview`] | the latest depth frame as a PNG |
//! | [`robot`] | the arm's sweep during robot scans, logging `joints.txt` |
//! | [`replay`] | [`replay_recording`]: a phone stand-in streaming a recording |
//! | [`sio_client`] | the minimal Socket.IO v4 WebSocket client the replay uses |
//! | [`token`] | the pairing token |
//! | [`app`] | shared server state |
//! | [`error`] | [`CaptureError`] |
#![deny(missing_docs)]

pub mod app;
pub mod depth_layout;
pub mod error;
pub mod phone;
pub mod preview;
pub mod protocol;
pub mod recordings;
pub mod replay;
pub mod robot;
pub mod scan_name;
pub mod server;
pub mod sio_client;
pub mod storage;
pub mod token;
pub mod web;

pub use app::RobotSettings;
pub use error::CaptureError;
pub use protocol::CaptureConfig;
pub use replay::{
    ReplayConfig, ReplayProgress, ReplayReport, replay_recording, replay_recording_with_progress,
};
pub use server::{RunningServer, ServeOptions, serve_blocking, start};
pub use storage::ScanWriter;
