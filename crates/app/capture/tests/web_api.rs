//! The page's reconstruct call: only real recording folders inside DIR, with
//! the token; the run writes its output inside the recording.
#![allow(clippy::unwrap_used)]

mod common;

use std::io::{Read, Write};

use common::{TestServer, make_recording};
use f2e_capture::CaptureConfig;

/// POSTs `path` with an optional token; returns (status, body).
fn post(server: &TestServer, path: &str, token: Option<&str>) -> (u16, String) {
    let addr = server.url.trim_start_matches("http://");
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    let token = token.map_or(String::new(), |t| format!("X-Fit2ear-Token: {t}\r\n"));
    write!(
        s,
        "POST {path} HTTP/1.1\r\nHost: {addr}\r\n{token}Content-Length: 0\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut reply = String::new();
    s.read_to_string(&mut reply).unwrap();
    let status = reply
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = reply.split("\r\n\r\n").nth(1).unwrap_or("").to_string();
    (status, body)
}

#[cfg(unix)]
#[test]
fn reconstruct_runs_only_on_real_recordings_inside_the_data_folder() {
    use std::os::unix::fs::PermissionsExt;
    let root = tempfile::tempdir().unwrap();
    // A stand-in for `fit2ear`: records its arguments and makes the output folder.
    let exe = root.path().join("fake-fit2ear");
    let args_log = root.path().join("args.txt");
    std::fs::write(
        &exe,
        format!(
            "#!/bin/sh\necho \"$@\" > '{}'\nmkdir -p \"$4\"\n",
            args_log.display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o755)).unwrap();
    let data = root.path().join("data");
    std::fs::create_dir(&data).unwrap();
    make_recording(&data.join("S1_L_H"), 2, false);
    // A recording outside DIR, linked into it.
    let outside = root.path().join("elsewhere");
    make_recording(&outside.join("S2_L_H"), 2, false);
    std::os::unix::fs::symlink(outside.join("S2_L_H"), data.join("S2_L_H")).unwrap();

    let server = TestServer::start_with_exe(&data, CaptureConfig::default(), None, Some(exe));
    let token = server.token.clone();
    assert_eq!(post(&server, "/api/reconstruct/S1_L_H", None).0, 401);
    assert_eq!(post(&server, "/api/reconstruct/S1_L_H", Some("0")).0, 401);
    for bad in [
        "S2_L_H",
        "..",
        "S9_L_H",
        "..%2FS1_L_H",
        "S1_L_H%2F..%2F..",
        "notarecording",
    ] {
        let (status, body) = post(&server, &format!("/api/reconstruct/{bad}"), Some(&token));
        assert_eq!(status, 404, "{bad}: {body}");
    }
    let (status, body) = post(&server, "/api/reconstruct/S1_L_H", Some(&token));
    assert_eq!(status, 200, "{body}");
    for _ in 0..200 {
        if server
            .app
            .reconstructions
            .lock()
            .unwrap()
            .get("S1_L_H")
            .is_some_and(|s| s != "running")
        {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    assert_eq!(server.app.reconstructions.lock().unwrap()["S1_L_H"], "done");
    let args = std::fs::read_to_string(&args_log).unwrap();
    let want_dir = server.data.join("S1_L_H");
    assert_eq!(
        args.trim(),
        format!(
            "reconstruct {} --out {}",
            want_dir.display(),
            want_dir.join("reconstruction").display()
        )
    );
    // Nothing was written next to the linked recording outside DIR.
    assert!(!outside.join("S2_L_H/reconstruction").exists());
    assert!(!outside.join("reconstruction").exists());
}
