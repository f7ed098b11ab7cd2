//! A minimal Socket.IO v4 client over a WebSocket (Engine.IO 4, WebSocket
//! transport only, default parser), enough for the replay client: connect
//! with an auth payload, emit events with binary attachments and an ack id,
//! read acks and server events, answer pings.
//!
//! Packets (text frames): Engine.IO type digit, then for messages (`4`) the
//! Socket.IO type digit: `40{auth}` connect, `44{...}` connect error,
//! `42[event, ...]` event, `45N-id[event, ...]` binary event with N
//! attachments (sent as N binary frames right after), `43id[...]` ack.

use std::net::TcpStream;
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tungstenite::{Message, WebSocket};

use crate::CaptureError;

/// One argument of an emitted event.
#[derive(Clone, Debug)]
pub enum Arg {
    /// A JSON value.
    Json(Value),
    /// A binary attachment.
    Bin(Vec<u8>),
}

/// What the server sent.
#[derive(Clone, Debug, PartialEq)]
pub enum Incoming {
    /// The answer to the emit with this ack id (its first argument).
    Ack {
        /// Ack id of the emit.
        id: u64,
        /// First argument of the ack (Null if none).
        data: Value,
    },
    /// A server event (`name`, first argument).
    Event {
        /// Event name.
        name: String,
        /// First argument (Null if none).
        data: Value,
    },
}

/// A connected client.
pub struct SioClient {
    ws: WebSocket<TcpStream>,
    next_id: u64,
}

fn err(m: impl std::fmt::Display) -> CaptureError {
    CaptureError::Replay(m.to_string())
}

impl SioClient {
    /// Connects to `http://host:port` (or `ws://`), namespace `/`, with `auth`.
    pub fn connect(
        server_url: &str,
        auth: &Value,
        timeout: Duration,
    ) -> Result<Self, CaptureError> {
        let host_port = server_url
            .trim_end_matches('/')
            .trim_start_matches("http://")
            .trim_start_matches("ws://")
            .to_string();
        if host_port.contains('/')
            || server_url.starts_with("https")
            || server_url.starts_with("wss")
        {
            return Err(err(format!(
                "server URL {server_url:?} must look like http://host:port (no TLS, no path)"
            )));
        }
        let addrs: Vec<std::net::SocketAddr> =
            std::net::ToSocketAddrs::to_socket_addrs(&host_port.as_str())
                .map_err(|e| err(format!("resolving {host_port}: {e}")))?
                .collect();
        let addr = addrs
            .first()
            .ok_or_else(|| err(format!("no address for {host_port}")))?;
        let stream = TcpStream::connect_timeout(addr, timeout)
            .map_err(|e| err(format!("connecting to {host_port}: {e}")))?;
        stream.set_nodelay(true).map_err(err)?;
        stream.set_read_timeout(Some(timeout)).map_err(err)?;
        let url = format!("ws://{host_port}/socket.io/?EIO=4&transport=websocket");
        let (ws, _) = tungstenite::client(url.as_str(), stream)
            .map_err(|e| err(format!("WebSocket handshake with {host_port}: {e}")))?;
        let mut client = Self { ws, next_id: 0 };
        // Engine.IO open packet.
        let open = client
            .read_text(Instant::now() + timeout)?
            .ok_or_else(|| err("no Engine.IO open packet"))?;
        if !open.starts_with('0') {
            return Err(err(format!("unexpected first packet {open:?}")));
        }
        client.send_text(format!("40{auth}"))?;
        let deadline = Instant::now() + timeout;
        loop {
            let Some(p) = client.read_text(deadline)? else {
                return Err(err("no answer to the namespace connect"));
            };
            if p.starts_with("40") {
                return Ok(client);
            }
            if let Some(rest) = p.strip_prefix("44") {
                let v: Value = serde_json::from_str(rest).unwrap_or(Value::Null);
                let msg = v
                    .get("message")
                    .and_then(Value::as_str)
                    .unwrap_or(rest)
                    .to_string();
                return Err(CaptureError::Unauthorized(msg));
            }
        }
    }

    fn send_text(&mut self, s: String) -> Result<(), CaptureError> {
        self.ws
            .send(Message::text(s))
            .map_err(|e| err(format!("send: {e}")))
    }

    /// Emits `event(args...)` asking for an ack; returns the ack id.
    pub fn emit(&mut self, event: &str, args: Vec<Arg>) -> Result<u64, CaptureError> {
        let id = self.next_id;
        self.next_id += 1;
        let mut items = vec![json!(event)];
        let mut bins = Vec::new();
        for a in args {
            match a {
                Arg::Json(v) => items.push(v),
                Arg::Bin(b) => {
                    items.push(json!({"_placeholder": true, "num": bins.len()}));
                    bins.push(b);
                }
            }
        }
        let body = Value::Array(items).to_string();
        let head = if bins.is_empty() {
            format!("42{id}{body}")
        } else {
            format!("45{}-{id}{body}", bins.len())
        };
        self.ws
            .write(Message::text(head))
            .map_err(|e| err(format!("send: {e}")))?;
        for b in bins {
            self.ws
                .write(Message::binary(b))
                .map_err(|e| err(format!("send: {e}")))?;
        }
        self.ws.flush().map_err(|e| err(format!("send: {e}")))?;
        Ok(id)
    }

    /// Waits until `deadline` for the next ack or event (answering pings).
    /// `Ok(None)` when the deadline passed.
    pub fn poll(&mut self, deadline: Instant) -> Result<Option<Incoming>, CaptureError> {
        loop {
            let Some(p) = self.read_text(deadline)? else {
                return Ok(None);
            };
            if let Some(rest) = p.strip_prefix("43") {
                let split = rest.find('[').unwrap_or(rest.len());
                let id: u64 = rest[..split]
                    .parse()
                    .map_err(|_| err(format!("bad ack packet {p:?}")))?;
                let args: Value = serde_json::from_str(&rest[split..]).unwrap_or(Value::Null);
                let data = args.get(0).cloned().unwrap_or(Value::Null);
                return Ok(Some(Incoming::Ack { id, data }));
            }
            if let Some(rest) = p.strip_prefix("42") {
                let split = rest.find('[').unwrap_or(rest.len());
                let args: Value = serde_json::from_str(&rest[split..]).unwrap_or(Value::Null);
                let name = args
                    .get(0)
                    .and_then(Value::as_str)
                    .unwrap_or("")
                    .to_string();
                let data = args.get(1).cloned().unwrap_or(Value::Null);
                return Ok(Some(Incoming::Event { name, data }));
            }
            if p.starts_with("41") {
                return Err(err("the server closed the session"));
            }
        }
    }

    /// Reads the next Engine.IO open (`0…`) or message (`4…`) packet,
    /// answering pings; `None` at the deadline.
    fn read_text(&mut self, deadline: Instant) -> Result<Option<String>, CaptureError> {
        loop {
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let left = (deadline - now).max(Duration::from_millis(1));
            self.ws
                .get_mut()
                .set_read_timeout(Some(left))
                .map_err(err)?;
            match self.ws.read() {
                Ok(Message::Text(t)) => {
                    let t = t.to_string();
                    if t == "2" {
                        self.send_text("3".into())?;
                        continue;
                    }
                    if t.starts_with('4') || t.starts_with('0') {
                        return Ok(Some(t));
                    }
                    if t.starts_with('1') {
                        return Err(err("the server closed the connection"));
                    }
                }
                Ok(Message::Close(_)) => return Err(err("the server closed the connection")),
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return Ok(None);
                }
                Err(e) => return Err(err(format!("connection lost: {e}"))),
            }
        }
    }

    /// Leaves the namespace and closes the socket.
    pub fn close(mut self) {
        let _ = self.send_text("41".into());
        let _ = self.ws.close(None);
        let _ = self.ws.flush();
    }
}
