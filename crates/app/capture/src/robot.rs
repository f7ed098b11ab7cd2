//! Driving the arm during a robot scan: plan the sweep (by default the arc
//! around the ear of domain facts §6, solved by inverse kinematics into a
//! continuous joint path: `f2e_niryo::sweep_plan`), connect, run it, and
//! append each joint reading to the scan's `joints.txt` (timestamps in
//! nanoseconds on the server's clock; FORMAT.md accepts a constant offset to
//! the phone's).

use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::app::{ActiveScan, RobotSettings, lock};

/// Connection timeout for the arm, as pyniryo's.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// Starts the sweep on its own thread.
pub fn start_sweep(
    settings: RobotSettings,
    scan: Arc<ActiveScan>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name("robot-sweep".into())
        .spawn(move || {
            let state = scan.robot_state.clone();
            set(&state, "connecting");
            match sweep(&settings, &scan, &scan.robot_stop, &state) {
                Ok(report) => set(
                    &state,
                    &format!(
                        "done ({}/{} waypoints)",
                        report.waypoints_done, report.waypoints_planned
                    ),
                ),
                Err(e) => {
                    tracing::warn!("robot sweep failed: {e}");
                    set(&state, &format!("error: {e}"));
                }
            }
        })
}

fn sweep(
    settings: &RobotSettings,
    scan: &ActiveScan,
    stop: &AtomicBool,
    state: &Mutex<String>,
) -> Result<f2e_niryo::ScanTrajectoryReport, f2e_niryo::NiryoError> {
    set(state, "planning the sweep");
    let waypoints = settings.trajectory.waypoints()?;
    let planned = waypoints.len();
    let mut client = f2e_niryo::NiryoClient::connect(settings.addr.as_str(), CONNECT_TIMEOUT)?;
    set(state, "calibrating");
    let mut k = 0usize;
    f2e_niryo::run_waypoints(&mut client, &waypoints, &settings.trajectory, stop, |q| {
        k += 1;
        set(state, &format!("moving {k}/{planned}"));
        let t_ns = now_ns();
        if let Some(w) = lock(&scan.writer).as_mut()
            && let Err(e) = w.append_joint_sample(t_ns, &q)
        {
            tracing::warn!("joint log: {e}");
        }
    })
}

fn set(state: &Mutex<String>, s: &str) {
    *lock(state) = s.to_string();
}

/// Nanoseconds since the Unix epoch.
pub fn now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}
