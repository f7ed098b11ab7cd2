//! The scanning trajectory of the arm: the planned arc around the ear
//! ([`crate::sweep_plan`]) or a joint-space sweep through keyframes, sampled
//! at the logging rate. Each waypoint is one `MOVE`; after it the
//! joints are read back with `GET_JOINTS` and handed to the caller, which
//! writes them to `joints.txt`. (The robot's TCP server runs one command at a
//! time, so reading joints *during* a long move is impossible: short moves at
//! the logging rate are what gives a 10 Hz joint log.)

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::sweep_plan::{SweepPlanConfig, plan_sweep};
use crate::{NiryoClient, NiryoError};

/// The sweep. By default it is planned (see [`crate::sweep_plan`]): the
/// camera on a 130° arc at 23 cm around an ear 0.44 m in front of the base
/// and 0.30 m above it, looking at the ear centre, phone flat on the side of
/// the flange (domain facts §6); 12 s long, logged at 10 Hz, at 50 % of the
/// arm's speed. Set the [`Self::sweep`] geometry to your mount and subject,
/// or give joint keyframes to sweep through instead.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScanTrajectoryConfig {
    /// The planned arc's geometry (used when `keyframes_rad` is empty).
    pub sweep: SweepPlanConfig,
    /// Joint configurations (rad, joints 1..6) to sweep through, in order,
    /// instead of the planned arc; empty (the default) plans the arc.
    pub keyframes_rad: Vec<[f64; 6]>,
    /// Time from the first waypoint to the last, seconds.
    pub duration_s: f64,
    /// Waypoints (and joint log lines) per second.
    pub sample_rate_hz: f64,
    /// `SET_ARM_MAX_VELOCITY` before the sweep, percent (1..=100).
    pub velocity_percent: u32,
    /// Whether to go back to the home pose after the sweep.
    pub return_home: bool,
}

impl Default for ScanTrajectoryConfig {
    fn default() -> Self {
        Self {
            sweep: SweepPlanConfig::default(),
            keyframes_rad: Vec::new(),
            duration_s: 12.0,
            sample_rate_hz: 10.0,
            velocity_percent: 50,
            return_home: true,
        }
    }
}

impl ScanTrajectoryConfig {
    /// Checks the fields (no silent fixing; whether the arc is reachable
    /// shows when it is planned).
    pub fn validate(&self) -> Result<(), NiryoError> {
        let bad = |m: String| Err(NiryoError::InvalidArgument(m));
        if self.keyframes_rad.len() == 1 {
            return bad("need at least 2 keyframes (or none, to plan the arc), got 1".into());
        }
        if self.keyframes_rad.iter().flatten().any(|q| !q.is_finite()) {
            return bad("non-finite keyframe joint".into());
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return bad(format!("duration_s must be > 0, got {}", self.duration_s));
        }
        if !(self.sample_rate_hz.is_finite()
            && self.sample_rate_hz > 0.0
            && self.sample_rate_hz <= 100.0)
        {
            return bad(format!(
                "sample_rate_hz must be in (0, 100], got {}",
                self.sample_rate_hz
            ));
        }
        if !(1..=100).contains(&self.velocity_percent) {
            return bad(format!(
                "velocity_percent must be in 1..=100, got {}",
                self.velocity_percent
            ));
        }
        if self.keyframes_rad.is_empty() {
            self.sweep.validate()?;
        }
        Ok(())
    }

    /// Number of waypoints: `duration_s * sample_rate_hz + 1`.
    fn waypoint_count(&self) -> usize {
        (self.duration_s * self.sample_rate_hz).round().max(1.0) as usize + 1
    }

    /// The waypoints, `duration_s * sample_rate_hz + 1` configurations: the
    /// planned arc (evenly spaced in arc angle), or the keyframe polyline
    /// (evenly spaced in joint-space arc length).
    pub fn waypoints(&self) -> Result<Vec<[f64; 6]>, NiryoError> {
        self.validate()?;
        if self.keyframes_rad.is_empty() {
            return plan_sweep(&self.sweep, self.waypoint_count()).map(|p| p.waypoints_rad);
        }
        let n = self.waypoint_count() - 1;
        let seg_len: Vec<f64> = self
            .keyframes_rad
            .windows(2)
            .map(|w| {
                w[0].iter()
                    .zip(&w[1])
                    .map(|(a, b)| (b - a).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect();
        let total: f64 = seg_len.iter().sum();
        let mut out = Vec::with_capacity(n + 1);
        for i in 0..=n {
            let mut s = total * i as f64 / n as f64;
            let mut seg = 0;
            while seg + 1 < seg_len.len() && s > seg_len[seg] {
                s -= seg_len[seg];
                seg += 1;
            }
            let t = if seg_len[seg] > 0.0 {
                (s / seg_len[seg]).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (a, b) = (&self.keyframes_rad[seg], &self.keyframes_rad[seg + 1]);
            let mut q = [0.0; 6];
            for k in 0..6 {
                q[k] = a[k] + t * (b[k] - a[k]);
            }
            out.push(q);
        }
        Ok(out)
    }
}

/// What a sweep did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ScanTrajectoryReport {
    /// Waypoints reached.
    pub waypoints_done: usize,
    /// Waypoints planned.
    pub waypoints_planned: usize,
    /// Whether `stop` cut the sweep short.
    pub stopped_early: bool,
}

/// Runs the sweep on a connected arm: calibrate, set the speed, move to the
/// first waypoint, then waypoint by waypoint at `sample_rate_hz`, calling
/// `on_sample(joints_rad)` after each `GET_JOINTS`. `stop` ends it between
/// waypoints.
pub fn run_scan_trajectory(
    client: &mut NiryoClient,
    config: &ScanTrajectoryConfig,
    stop: &AtomicBool,
    on_sample: impl FnMut([f64; 6]),
) -> Result<ScanTrajectoryReport, NiryoError> {
    let waypoints = config.waypoints()?;
    run_waypoints(client, &waypoints, config, stop, on_sample)
}

/// [`run_scan_trajectory`] with the waypoints already planned
/// (`config.waypoints()`), for callers that show the plan first.
pub fn run_waypoints(
    client: &mut NiryoClient,
    waypoints: &[[f64; 6]],
    config: &ScanTrajectoryConfig,
    stop: &AtomicBool,
    mut on_sample: impl FnMut([f64; 6]),
) -> Result<ScanTrajectoryReport, NiryoError> {
    config.validate()?;
    client.calibrate_auto()?;
    client.set_arm_max_velocity(config.velocity_percent)?;
    let period = Duration::from_secs_f64(1.0 / config.sample_rate_hz);
    let mut done = 0;
    let mut next_tick = Instant::now();
    for q in waypoints {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        client.move_joints(q)?;
        on_sample(client.get_joints()?);
        done += 1;
        next_tick += period;
        let now = Instant::now();
        if next_tick > now {
            std::thread::sleep(next_tick - now);
        } else {
            next_tick = now;
        }
    }
    if config.return_home {
        client.move_to_home()?;
    }
    Ok(ScanTrajectoryReport {
        waypoints_done: done,
        waypoints_planned: waypoints.len(),
        stopped_early: done < waypoints.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waypoints_start_and_end_at_the_keyframes_and_are_evenly_spaced() {
        let config = ScanTrajectoryConfig {
            keyframes_rad: vec![
                [-1.1, 0.2, -0.5, 0.0, -0.6, 0.8],
                [0.0, 0.3, -0.6, 0.0, -0.6, 0.0],
                [1.1, 0.2, -0.5, 0.0, -0.6, -0.8],
            ],
            ..Default::default()
        };
        let w = config.waypoints().expect("valid");
        assert_eq!(w.len(), 121);
        assert_eq!(w[0], config.keyframes_rad[0]);
        let last = w.last().expect("non-empty");
        for (a, b) in last
            .iter()
            .zip(config.keyframes_rad.last().expect("keyframes"))
        {
            assert!((a - b).abs() < 1e-12);
        }
        let step = |i: usize| {
            w[i].iter()
                .zip(&w[i + 1])
                .map(|(a, b)| (b - a).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        // Constant spacing, except at the kink of the polyline.
        assert!((step(3) - step(100)).abs() < 1e-9);
    }

    #[test]
    fn bad_configs_are_refused() {
        let mut c = ScanTrajectoryConfig {
            keyframes_rad: vec![[0.0; 6]],
            ..Default::default()
        };
        assert!(c.validate().is_err());
        c = ScanTrajectoryConfig {
            sample_rate_hz: 0.0,
            ..Default::default()
        };
        assert!(c.validate().is_err());
        c = ScanTrajectoryConfig {
            velocity_percent: 0,
            ..Default::default()
        };
        assert!(c.validate().is_err());
        let mut c = ScanTrajectoryConfig::default();
        c.sweep.robot_model = "ur5".into();
        assert!(c.validate().is_err());
        // An arc out of the arm's reach is refused when planned, with why.
        let mut c = ScanTrajectoryConfig::default();
        c.sweep.distance_m = 0.6;
        let e = c.waypoints().unwrap_err().to_string();
        assert!(e.contains("no continuous joint path"), "{e}");
    }
}
