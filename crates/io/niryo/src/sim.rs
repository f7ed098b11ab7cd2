//! A simulated Niryo Ned that speaks the robot's TCP protocol, so the capture
//! server (and pyniryo scripts) can be exercised without an arm.
//!
//! Like the robot's own server it accepts one client at a time, runs each
//! command to completion before replying (a `MOVE` returns once the motion,
//! timed from the joint velocity limits, is over) and answers unknown commands
//! with `KO` / `"Unknown command"`. Kinematics come from an [`ArmKinematics`].

use std::io::BufReader;
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::{Value, json};

use crate::NiryoError;
use crate::framing::{read_message, write_message};
use crate::kinematics::{ArmKinematics, pose_to_xyzrpy, xyzrpy_to_pose};

/// Settings of the simulated arm.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimRobotConfig {
    /// Wall time per simulated motion second: 1 is real time, 0 makes moves instant.
    pub motion_time_scale: f64,
    /// Whether the arm starts uncalibrated (then `CALIBRATE` is needed before moves).
    pub start_uncalibrated: bool,
    /// Banner returned by `HANDSHAKE` as `message` (empty: none).
    pub motd: String,
}

impl Default for SimRobotConfig {
    fn default() -> Self {
        Self {
            motion_time_scale: 1.0,
            start_uncalibrated: true,
            motd: String::new(),
        }
    }
}

/// The mutable state of the arm.
#[derive(Clone, Debug)]
struct ArmState {
    joints_rad: [f64; 6],
    calibrated: bool,
    learning_mode: bool,
    velocity_percent: f64,
}

/// A simulated Ned: bind it, then [`SimRobot::serve`] (blocking) or
/// [`SimRobot::spawn`].
pub struct SimRobot {
    listener: TcpListener,
    kinematics: Arc<dyn ArmKinematics>,
    config: SimRobotConfig,
    state: Arc<Mutex<ArmState>>,
    stop: Arc<AtomicBool>,
}

/// Handle of a simulator running on a background thread.
#[derive(Debug)]
pub struct SimRobotHandle {
    /// Where it listens.
    pub addr: std::net::SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl SimRobotHandle {
    /// Stops accepting and joins the thread (a connected client is dropped).
    pub fn shutdown(mut self) {
        self.stop_now();
    }

    fn stop_now(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        // Wake the accept loop.
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for SimRobotHandle {
    fn drop(&mut self) {
        self.stop_now();
    }
}

impl SimRobot {
    /// Binds `addr` (e.g. `127.0.0.1:40001`, or port 0 for an ephemeral one).
    pub fn bind(
        addr: &str,
        kinematics: Arc<dyn ArmKinematics>,
        config: SimRobotConfig,
    ) -> Result<Self, NiryoError> {
        if !(config.motion_time_scale.is_finite() && config.motion_time_scale >= 0.0) {
            return Err(NiryoError::InvalidArgument(format!(
                "motion_time_scale must be finite and >= 0, got {}",
                config.motion_time_scale
            )));
        }
        let listener = TcpListener::bind(addr)?;
        let state = ArmState {
            joints_rad: kinematics.home_rad(),
            calibrated: !config.start_uncalibrated,
            learning_mode: true,
            velocity_percent: 100.0,
        };
        Ok(Self {
            listener,
            kinematics,
            config,
            state: Arc::new(Mutex::new(state)),
            stop: Arc::new(AtomicBool::new(false)),
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> Result<std::net::SocketAddr, NiryoError> {
        Ok(self.listener.local_addr()?)
    }

    /// Runs on a background thread.
    pub fn spawn(self) -> Result<SimRobotHandle, NiryoError> {
        let addr = self.local_addr()?;
        let stop = self.stop.clone();
        let thread = std::thread::Builder::new()
            .name("niryo-sim".into())
            .spawn(move || self.serve())?;
        Ok(SimRobotHandle {
            addr,
            stop,
            thread: Some(thread),
        })
    }

    /// Serves clients one after the other until stopped (blocking).
    pub fn serve(self) {
        tracing::info!(addr = ?self.listener.local_addr().ok(), "simulated Ned listening");
        for conn in self.listener.incoming() {
            if self.stop.load(Ordering::SeqCst) {
                break;
            }
            match conn {
                Ok(stream) => {
                    let peer = stream.peer_addr().ok();
                    tracing::info!(?peer, "robot client connected");
                    if let Err(e) = self.session(stream) {
                        tracing::warn!(?peer, "robot client session ended: {e}");
                    }
                }
                Err(e) => tracing::warn!("accept failed: {e}"),
            }
        }
    }

    fn session(&self, stream: TcpStream) -> Result<(), NiryoError> {
        stream.set_nodelay(true)?;
        let mut reader = BufReader::new(stream.try_clone()?);
        let mut writer = stream;
        while let Some(request) = read_message(&mut reader)? {
            if self.stop.load(Ordering::SeqCst) {
                break;
            }
            let reply = self.handle(&request);
            write_message(&mut writer, &reply)?;
        }
        Ok(())
    }

    /// One request to one reply.
    fn handle(&self, request: &Value) -> Value {
        let Some(command) = request.get("command").and_then(Value::as_str) else {
            return ko("", "Request has no command");
        };
        let command = command.to_uppercase();
        let params = request
            .get("param_list")
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default();
        tracing::debug!(%command, ?params, "robot command");
        match self.execute(&command, &params) {
            Ok(Some(ret)) => {
                json!({"status": "OK", "command": command, "list_ret_param": ret, "payload_size": 0})
            }
            Ok(None) => ko("", "Unknown command"),
            Err(message) => ko(&command, &message),
        }
    }

    /// `Ok(None)` for an unknown command, `Err(message)` for a `KO`.
    fn execute(&self, command: &str, params: &[Value]) -> Result<Option<Vec<Value>>, String> {
        let ret = match command {
            "HANDSHAKE" => {
                let version = params.first().and_then(Value::as_str).unwrap_or("");
                if version_less(version, "1.2.0") {
                    return Err(format!("client version {version} is older than 1.2.0"));
                }
                if self.config.motd.is_empty() {
                    vec![json!({})]
                } else {
                    vec![json!({"message": self.config.motd})]
                }
            }
            "CALIBRATE" => {
                self.lock().calibrated = true;
                vec![]
            }
            "REQUEST_NEW_CALIBRATION" => {
                self.lock().calibrated = false;
                vec![]
            }
            "SET_LEARNING_MODE" => {
                let on =
                    parse_bool(params.first()).ok_or("SET_LEARNING_MODE needs TRUE or FALSE")?;
                self.lock().learning_mode = on;
                vec![]
            }
            "GET_LEARNING_MODE" => vec![json!(py_bool(self.lock().learning_mode))],
            "SET_ARM_MAX_VELOCITY" => {
                let v = params
                    .first()
                    .and_then(as_number)
                    .ok_or("SET_ARM_MAX_VELOCITY needs a number")?;
                if !(1.0..=200.0).contains(&v) {
                    return Err(format!("velocity {v} outside 1..200"));
                }
                self.lock().velocity_percent = v;
                vec![]
            }
            "GET_HARDWARE_STATUS" => {
                let calibrated = self.lock().calibrated;
                let names = [
                    "Stepper Joint 1",
                    "Stepper Joint 2",
                    "Stepper Joint 3",
                    "Servo Joint 4",
                    "Servo Joint 5",
                    "Servo Joint 6",
                ];
                vec![
                    json!(40.0),
                    json!("ned"),
                    json!(py_bool(true)),
                    json!(""),
                    json!(py_bool(!calibrated)),
                    json!(py_bool(false)),
                    json!(names),
                    json!(["stepper", "stepper", "stepper", "xl430", "xl430", "xl320"]),
                    json!(vec![35.0; 6]),
                    json!(vec![12.0; 6]),
                    json!(vec![0; 6]),
                ]
            }
            "GET_JOINTS" => self.lock().joints_rad.iter().map(|q| json!(q)).collect(),
            "GET_POSE" => {
                let q = self.lock().joints_rad;
                pose_to_xyzrpy(&self.kinematics.base_from_tool(&q))
                    .iter()
                    .map(|v| json!(v))
                    .collect()
            }
            "GET_POSE_QUAT" => {
                let q = self.lock().joints_rad;
                let p = self.kinematics.base_from_tool(&q);
                let [x, y, z, w] = p.rotation.to_xyzw();
                let t = p.translation;
                [t.x, t.y, t.z, x, y, z, w]
                    .iter()
                    .map(|v| json!(v))
                    .collect()
            }
            "GET_HOME_POSE" => self
                .kinematics
                .home_rad()
                .iter()
                .map(|q| json!(q))
                .collect(),
            "FORWARD_KINEMATICS" => {
                let q = joints_from_params(params)?;
                vec![pose_dict(&pose_to_xyzrpy(
                    &self.kinematics.base_from_tool(&q),
                ))]
            }
            "INVERSE_KINEMATICS" => {
                let target = pose_from_params(params)?;
                let seed = self.lock().joints_rad;
                let q = self
                    .kinematics
                    .inverse_kinematics(&xyzrpy_to_pose(&target), &seed)
                    .ok_or("No solution found for this pose")?;
                vec![joints_dict(&q)]
            }
            "MOVE_JOINTS" => {
                let q = joints_from_params(params)?;
                self.move_to(q)?;
                vec![]
            }
            "MOVE_POSE" | "MOVE_LINEAR_POSE" => {
                let target = pose_from_params(params)?;
                self.move_to_pose(&target)?;
                vec![]
            }
            "MOVE" => {
                let obj = params.first().ok_or("MOVE needs a position")?;
                match obj.get("obj_type").and_then(Value::as_str) {
                    Some("POSE") => self.move_to_pose(&pose_from_params(params)?)?,
                    _ => self.move_to(joints_from_params(params)?)?,
                }
                vec![]
            }
            "MOVE_TO_HOME_POSE" => {
                self.move_to(self.kinematics.home_rad())?;
                vec![]
            }
            _ => return Ok(None),
        };
        Ok(Some(ret))
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, ArmState> {
        // A poisoned lock only means a panic elsewhere; the state is plain data.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn move_to_pose(&self, target: &[f64; 6]) -> Result<(), String> {
        let seed = self.lock().joints_rad;
        let q = self
            .kinematics
            .inverse_kinematics(&xyzrpy_to_pose(target), &seed)
            .ok_or("Goal pose is not reachable")?;
        self.move_to(q)
    }

    /// Checks limits, waits the motion time, then sets the joints.
    fn move_to(&self, q: [f64; 6]) -> Result<(), String> {
        let limits = self.kinematics.joint_limits_rad();
        for (i, (v, [lo, hi])) in q.iter().zip(limits).enumerate() {
            if !v.is_finite() || *v < lo - 1e-6 || *v > hi + 1e-6 {
                return Err(format!(
                    "joint_{} = {v} rad is outside its limits [{lo}, {hi}]",
                    i + 1
                ));
            }
        }
        let (from, calibrated, learning, percent) = {
            let s = self.lock();
            (
                s.joints_rad,
                s.calibrated,
                s.learning_mode,
                s.velocity_percent,
            )
        };
        if !calibrated {
            return Err("The robot needs to be calibrated".into());
        }
        let _ = learning; // like the real arm, a move takes the torque back
        let vmax = self.kinematics.joint_velocity_limits_radps();
        let duration_s = from
            .iter()
            .zip(&q)
            .zip(vmax)
            .map(|((a, b), v)| (b - a).abs() / (v * percent / 100.0))
            .fold(0.0, f64::max);
        let wall_s = duration_s * self.config.motion_time_scale;
        if wall_s > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(wall_s));
        }
        let mut s = self.lock();
        s.joints_rad = q;
        s.learning_mode = false;
        Ok(())
    }
}

fn ko(command: &str, message: &str) -> Value {
    json!({"status": "KO", "command": command, "message": message, "list_ret_param": [], "payload_size": 0})
}

/// Server booleans go back as Python's `str(bool)`.
fn py_bool(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}

fn parse_bool(v: Option<&Value>) -> Option<bool> {
    match v? {
        Value::Bool(b) => Some(*b),
        Value::String(s) => match s.to_uppercase().as_str() {
            "TRUE" => Some(true),
            "FALSE" => Some(false),
            _ => None,
        },
        _ => None,
    }
}

fn as_number(v: &Value) -> Option<f64> {
    v.as_f64()
        .or_else(|| v.as_str().and_then(|s| s.parse().ok()))
}

/// Joints from `[{joint_0..joint_5, ...}]` or six plain numbers.
fn joints_from_params(params: &[Value]) -> Result<[f64; 6], String> {
    let mut q = [0.0; 6];
    if let Some(obj) = params.first().and_then(Value::as_object) {
        for (i, qi) in q.iter_mut().enumerate() {
            *qi = obj
                .get(&format!("joint_{i}"))
                .and_then(as_number)
                .ok_or(format!("missing joint_{i}"))?;
        }
    } else {
        let flat: Vec<f64> = params.iter().filter_map(as_number).collect();
        if flat.len() < 6 {
            return Err(format!("expected 6 joints, got {}", flat.len()));
        }
        q.copy_from_slice(&flat[..6]);
    }
    Ok(q)
}

/// A pose from `[{x,y,z,roll,pitch,yaw,...}]` or six plain numbers.
fn pose_from_params(params: &[Value]) -> Result<[f64; 6], String> {
    let mut p = [0.0; 6];
    if let Some(obj) = params.first().and_then(Value::as_object) {
        if let Some(unit) = obj
            .get("metadata")
            .and_then(|m| m.get("length_unit"))
            .and_then(Value::as_str)
            && unit != "METERS"
        {
            return Err(format!("length unit {unit} not supported"));
        }
        for (pi, key) in p.iter_mut().zip(["x", "y", "z", "roll", "pitch", "yaw"]) {
            *pi = obj
                .get(key)
                .and_then(as_number)
                .ok_or(format!("missing {key}"))?;
        }
    } else {
        let flat: Vec<f64> = params.iter().filter_map(as_number).collect();
        if flat.len() < 6 {
            return Err(format!("expected 6 pose values, got {}", flat.len()));
        }
        p.copy_from_slice(&flat[..6]);
    }
    Ok(p)
}

fn pose_dict(p: &[f64; 6]) -> Value {
    json!({"x": p[0], "y": p[1], "z": p[2], "roll": p[3], "pitch": p[4], "yaw": p[5],
           "metadata": {"version": 1, "frame": "", "length_unit": "METERS"}})
}

fn joints_dict(q: &[f64; 6]) -> Value {
    json!({"joint_0": q[0], "joint_1": q[1], "joint_2": q[2], "joint_3": q[3], "joint_4": q[4],
           "joint_5": q[5], "metadata": {"version": 1}})
}

/// Dotted version comparison (`1.1.9 < 1.2.0`); unparsable counts as old.
fn version_less(a: &str, b: &str) -> bool {
    let parse = |s: &str| -> Option<Vec<u32>> { s.split('.').map(|p| p.parse().ok()).collect() };
    match (parse(a), parse(b)) {
        (Some(x), Some(y)) => x < y,
        _ => true,
    }
}
