//! A client of the Niryo TCP protocol (what pyniryo speaks to port 40001).
//!
//! Requests are `{"command": NAME, "param_list": [...]}`; the robot parses
//! them with Python's `ast.literal_eval`, so this client never sends JSON
//! `true`/`false`/`null`: booleans go as `"TRUE"`/`"FALSE"` like pyniryo.
//! Each request gets exactly one reply, and move commands reply only once the
//! motion has finished.

use std::io::Read;
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::Duration;

use serde_json::{Value, json};

use crate::NiryoError;
use crate::framing::{read_message, write_message};

/// The robot's TCP port.
pub const DEFAULT_PORT: u16 = 40001;
/// The client version sent in `HANDSHAKE` (the server needs ≥ 1.2.0).
pub const CLIENT_VERSION: &str = "1.2.5";

/// A connected session with one Niryo Ned (or the simulator).
#[derive(Debug)]
pub struct NiryoClient {
    stream: TcpStream,
}

impl NiryoClient {
    /// Connects (with `timeout` for the connection only, as pyniryo) and
    /// performs the `HANDSHAKE`.
    pub fn connect(addr: impl ToSocketAddrs, timeout: Duration) -> Result<Self, NiryoError> {
        let addrs: Vec<SocketAddr> = addr.to_socket_addrs()?.collect();
        let mut last = None;
        for a in addrs {
            match TcpStream::connect_timeout(&a, timeout) {
                Ok(stream) => {
                    stream.set_nodelay(true)?;
                    let mut client = Self { stream };
                    client.call("HANDSHAKE", vec![json!(CLIENT_VERSION)])?;
                    return Ok(client);
                }
                Err(e) => last = Some(e),
            }
        }
        Err(last.map_or_else(
            || NiryoError::InvalidArgument("no address to connect to".into()),
            NiryoError::Io,
        ))
    }

    /// Sends one command and returns its `list_ret_param` (unwrapped like
    /// pyniryo when it has a single element). `KO` becomes
    /// [`NiryoError::Refused`].
    pub fn call(&mut self, command: &str, params: Vec<Value>) -> Result<Value, NiryoError> {
        let request = json!({"command": command, "param_list": params});
        write_message(&mut self.stream, &request)?;
        let reply = read_message(&mut self.stream)?.ok_or(NiryoError::Closed)?;
        if let Some(n) = reply.get("payload_size").and_then(Value::as_u64) {
            // Payloads (camera images) are not used here; drain them.
            let mut sink = vec![0u8; n as usize];
            self.stream.read_exact(&mut sink)?;
        }
        match reply.get("status").and_then(Value::as_str) {
            Some("OK") => {}
            Some(_) => {
                let message = reply
                    .get("message")
                    .and_then(Value::as_str)
                    .unwrap_or("no message")
                    .to_string();
                return Err(NiryoError::Refused {
                    command: command.into(),
                    message,
                });
            }
            None => {
                return Err(NiryoError::Malformed(format!(
                    "reply without status: {reply}"
                )));
            }
        }
        let mut ret = reply
            .get("list_ret_param")
            .cloned()
            .unwrap_or(Value::Array(vec![]));
        if let Value::Array(items) = &mut ret
            && items.len() == 1
        {
            return Ok(items.remove(0));
        }
        Ok(ret)
    }

    /// `CALIBRATE AUTO` (a no-op when already calibrated).
    pub fn calibrate_auto(&mut self) -> Result<(), NiryoError> {
        self.call("CALIBRATE", vec![json!("AUTO")]).map(drop)
    }

    /// `SET_LEARNING_MODE` (free-drive on or off).
    pub fn set_learning_mode(&mut self, enabled: bool) -> Result<(), NiryoError> {
        self.call(
            "SET_LEARNING_MODE",
            vec![json!(if enabled { "TRUE" } else { "FALSE" })],
        )
        .map(drop)
    }

    /// `SET_ARM_MAX_VELOCITY` in percent (1..=100 on a Ned).
    pub fn set_arm_max_velocity(&mut self, percent: u32) -> Result<(), NiryoError> {
        if !(1..=200).contains(&percent) {
            return Err(NiryoError::InvalidArgument(format!(
                "velocity {percent} % outside 1..=200"
            )));
        }
        self.call("SET_ARM_MAX_VELOCITY", vec![json!(percent)])
            .map(drop)
    }

    /// `GET_JOINTS`: joints 1..6 in radians.
    pub fn get_joints(&mut self) -> Result<[f64; 6], NiryoError> {
        let v = self.call("GET_JOINTS", vec![])?;
        floats6(&v, "GET_JOINTS")
    }

    /// `GET_POSE`: `[x, y, z, roll, pitch, yaw]` of the TCP in the base frame (m, rad).
    pub fn get_pose(&mut self) -> Result<[f64; 6], NiryoError> {
        let v = self.call("GET_POSE", vec![])?;
        floats6(&v, "GET_POSE")
    }

    /// `MOVE` to a joint configuration (radians); returns once the arm is there.
    pub fn move_joints(&mut self, joints_rad: &[f64; 6]) -> Result<(), NiryoError> {
        if joints_rad.iter().any(|q| !q.is_finite()) {
            return Err(NiryoError::InvalidArgument(format!(
                "non-finite joints {joints_rad:?}"
            )));
        }
        let target = json!({
            "joint_0": joints_rad[0], "joint_1": joints_rad[1], "joint_2": joints_rad[2],
            "joint_3": joints_rad[3], "joint_4": joints_rad[4], "joint_5": joints_rad[5],
            "metadata": {"version": 1}, "obj_type": "JOINTS",
        });
        self.call("MOVE", vec![target, json!("FALSE")]).map(drop)
    }

    /// `MOVE_TO_HOME_POSE`.
    pub fn move_to_home(&mut self) -> Result<(), NiryoError> {
        self.call("MOVE_TO_HOME_POSE", vec![]).map(drop)
    }
}

/// Reads six floats from a reply value (a list, possibly nested once).
fn floats6(v: &Value, what: &str) -> Result<[f64; 6], NiryoError> {
    let items = v
        .as_array()
        .ok_or_else(|| NiryoError::Malformed(format!("{what}: expected a list, got {v}")))?;
    if items.len() < 6 {
        return Err(NiryoError::Malformed(format!(
            "{what}: expected 6 values, got {v}"
        )));
    }
    let mut out = [0.0; 6];
    for (o, item) in out.iter_mut().zip(items) {
        *o = item
            .as_f64()
            .ok_or_else(|| NiryoError::Malformed(format!("{what}: not a number in {v}")))?;
    }
    Ok(out)
}
