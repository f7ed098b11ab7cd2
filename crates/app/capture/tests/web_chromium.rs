//! The web page in headless Chromium (driven over the DevTools protocol):
//! click Start, see the frame counter move, click Stop, see the recording.
#![allow(clippy::unwrap_used)]

mod common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use common::{TestServer, make_recording};
use f2e_capture::{CaptureConfig, ReplayConfig, replay_recording};
use serde_json::{Value, json};

fn chromium() -> Option<&'static str> {
    for c in ["/usr/bin/chromium", "/usr/bin/chromium-browser"] {
        if std::path::Path::new(c).exists() {
            return Some(c);
        }
    }
    assert!(
        std::env::var("F2E_REQUIRE_EXTERNAL").as_deref() != Ok("1"),
        "chromium missing but F2E_REQUIRE_EXTERNAL=1"
    );
    None
}

fn http_get(port: u16, path: &str) -> String {
    let Ok(mut s) = TcpStream::connect(("127.0.0.1", port)) else {
        return String::new();
    };
    let _ = s.set_read_timeout(Some(Duration::from_secs(2)));
    if write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"
    )
    .is_err()
    {
        return String::new();
    }
    let mut out = String::new();
    let _ = s.read_to_string(&mut out);
    out.split("\r\n\r\n").nth(1).unwrap_or("").to_string()
}

struct Page {
    ws: tungstenite::WebSocket<TcpStream>,
    id: u64,
}

impl Page {
    fn eval(&mut self, expr: &str) -> Value {
        self.id += 1;
        let msg = json!({"id": self.id, "method": "Runtime.evaluate", "params": {"expression": expr, "returnByValue": true}});
        self.ws
            .send(tungstenite::Message::text(msg.to_string()))
            .unwrap();
        loop {
            let m = self.ws.read().expect("DevTools answer within 10 s");
            let Ok(text) = m.to_text() else { continue };
            let v: Value = serde_json::from_str(text).unwrap_or(Value::Null);
            if v["id"] == json!(self.id) {
                return v["result"]["result"]["value"].clone();
            }
        }
    }

    fn wait_for(&mut self, expr: &str, what: &str, timeout: Duration) -> Value {
        let t = Instant::now();
        loop {
            let v = self.eval(expr);
            if v.as_bool() == Some(true) || (v.is_string() && v != json!("")) || v.is_number() {
                return v;
            }
            assert!(
                t.elapsed() < timeout,
                "timed out waiting for {what} (last {v})"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

#[test]
fn start_and_stop_from_the_page() {
    let Some(chrome) = chromium() else {
        eprintln!("skipped: no chromium");
        return;
    };
    let src_root = tempfile::tempdir().unwrap();
    let src = src_root.path().join("W_L_H");
    make_recording(&src, 10, false);
    let data = tempfile::tempdir().unwrap();
    let server = TestServer::start(data.path(), CaptureConfig::default(), None);
    let (url, token) = (server.url.clone(), server.token.clone());
    let phone = std::thread::spawn(move || {
        let config = ReplayConfig {
            wait_for_start: true,
            repeat: true,
            speed: 1.0,
            ..Default::default()
        };
        replay_recording(&src, &url, &token, &config)
    });
    let t = Instant::now();
    while server.app.sessions.lock().unwrap().is_empty() {
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "the replay phone did not pair"
        );
        std::thread::sleep(Duration::from_millis(20));
    }

    let profile = tempfile::tempdir().unwrap();
    let mut browser = std::process::Command::new(chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
        ])
        .args([
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ])
        .arg("--remote-debugging-port=0")
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("{}/", server.url))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let port_file = profile.path().join("DevToolsActivePort");
        let t = Instant::now();
        let port: u16 = loop {
            if let Ok(s) = std::fs::read_to_string(&port_file)
                && let Some(p) = s.lines().next().and_then(|l| l.trim().parse().ok())
            {
                break p;
            }
            assert!(
                t.elapsed() < Duration::from_secs(30),
                "chromium did not start"
            );
            std::thread::sleep(Duration::from_millis(100));
        };
        let ws_url = loop {
            let list: Value =
                serde_json::from_str(&http_get(port, "/json/list")).unwrap_or(Value::Null);
            let page = list.as_array().and_then(|a| {
                a.iter()
                    .find(|t| {
                        t["type"] == "page"
                            && t["url"]
                                .as_str()
                                .unwrap_or("")
                                .starts_with("http://127.0.0.1")
                    })
                    .cloned()
            });
            if let Some(p) = page {
                break p["webSocketDebuggerUrl"].as_str().unwrap().to_string();
            }
            assert!(t.elapsed() < Duration::from_secs(30), "no page target");
            std::thread::sleep(Duration::from_millis(100));
        };
        let stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .unwrap();
        let (ws, _) = tungstenite::client(ws_url.as_str(), stream).unwrap();
        let mut page = Page { ws, id: 0 };
        let long = Duration::from_secs(20);
        page.wait_for(
            "document.getElementById('phones').textContent === '1'",
            "the paired phone on the page",
            long,
        );
        let shown_token = page.eval("document.getElementById('token').textContent");
        assert_eq!(shown_token, json!(server.token));
        page.wait_for("document.getElementById('qr').complete && document.getElementById('qr').naturalWidth > 0", "the QR code", long);
        page.eval("document.getElementById('label').value = 'WEB1'; document.getElementById('start').click(); 1");
        let first = page.wait_for("Number(document.getElementById('frames').textContent) >= 3 && Number(document.getElementById('frames').textContent)", "frames to arrive", long);
        let later = page.wait_for(
            &format!("Number(document.getElementById('frames').textContent) > {first} && Number(document.getElementById('frames').textContent)"),
            "the frame counter to move",
            long,
        );
        assert!(later.as_u64() > first.as_u64());
        page.wait_for(
            "document.getElementById('preview').naturalWidth === 64",
            "the depth preview",
            long,
        );
        page.eval("document.getElementById('stop').click(); 1");
        page.wait_for(
            "document.getElementById('scan').textContent === '-'",
            "the scan to end",
            long,
        );
        page.wait_for(
            "Array.from(document.querySelectorAll('#recordings td')).some(td => td.textContent === 'WEB1_L_H') && document.querySelector('#recordings').textContent.includes('complete')",
            "the recording in the list",
            long,
        );
    }));
    let _ = browser.kill();
    let _ = browser.wait();
    result.unwrap();
    let report = phone.join().unwrap().unwrap();
    assert_eq!(report.scan, "WEB1_L_H");
    assert!(report.frames_acked >= 4);
    assert!(!f2e_capture::storage::is_marked_incomplete(
        &server.data.join("WEB1_L_H")
    ));
}
