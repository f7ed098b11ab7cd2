//! The arm's joint log as a continuous signal: Catmull-Rom interpolation of the
//! joint angles in time, forward kinematics, and the flange's body twist.

use f2e_geom::{Se3, Vec6};
use f2e_robot::RobotModel;

/// One logged joint vector, stamped on the arm's clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointMeasurement {
    /// Time on the arm controller's clock, ns.
    pub timestamp_ns: i64,
    /// Joints 1..6, rad.
    pub joints_rad: [f64; 6],
}

/// Step of the central difference for the body twist, s.
const TWIST_STEP_S: f64 = 1e-3;

/// A joint log ready for queries at arbitrary times.
#[derive(Clone, Debug)]
pub struct JointTrack {
    model: RobotModel,
    times_s: Vec<f64>,
    joints: Vec<[f64; 6]>,
    origin_ns: i64,
}

impl JointTrack {
    /// From samples with strictly increasing timestamps (at least 2). Times are
    /// kept relative to the first sample to keep precision.
    pub fn new(model: RobotModel, samples: &[JointMeasurement]) -> Option<Self> {
        if samples.len() < 2
            || samples
                .windows(2)
                .any(|w| w[1].timestamp_ns <= w[0].timestamp_ns)
            || samples
                .iter()
                .any(|s| s.joints_rad.iter().any(|q| !q.is_finite()))
        {
            return None;
        }
        let origin_ns = samples[0].timestamp_ns;
        Some(Self {
            model,
            times_s: samples
                .iter()
                .map(|s| (s.timestamp_ns - origin_ns) as f64 * 1e-9)
                .collect(),
            joints: samples.iter().map(|s| s.joints_rad).collect(),
            origin_ns,
        })
    }

    /// The robot model.
    pub fn model(&self) -> RobotModel {
        self.model
    }

    /// First and last sample times on the arm clock, ns.
    pub fn span_ns(&self) -> (i64, i64) {
        let last = self.times_s.last().copied().unwrap_or(0.0);
        (self.origin_ns, self.origin_ns + (last * 1e9).round() as i64)
    }

    /// Seconds since the first sample of an arm-clock time in ns.
    pub fn relative_s(&self, t_arm_ns: i64) -> f64 {
        (t_arm_ns - self.origin_ns) as f64 * 1e-9
    }

    /// Whether an arm time (relative seconds) lies inside the log.
    pub fn contains(&self, t_s: f64) -> bool {
        self.times_s.first().is_some_and(|&a| t_s >= a)
            && self.times_s.last().is_some_and(|&b| t_s <= b)
    }

    /// Joint angles at relative time `t_s` (Catmull-Rom; clamped at the ends).
    pub fn joints_at(&self, t_s: f64) -> [f64; 6] {
        let n = self.times_s.len();
        let k = self.times_s.partition_point(|&x| x <= t_s).clamp(1, n - 1) - 1;
        let (t0, t1) = (self.times_s[k], self.times_s[k + 1]);
        let u = ((t_s - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let p1 = &self.joints[k];
        let p2 = &self.joints[k + 1];
        let p0 = if k > 0 { &self.joints[k - 1] } else { p1 };
        let p3 = if k + 2 < n { &self.joints[k + 2] } else { p2 };
        // Non-uniform-safe tangents: finite differences scaled to this interval.
        let dt = t1 - t0;
        let t_prev = if k > 0 { self.times_s[k - 1] } else { t0 - dt };
        let t_next = if k + 2 < n {
            self.times_s[k + 2]
        } else {
            t1 + dt
        };
        let mut q = [0.0; 6];
        for a in 0..6 {
            let m1 = (p2[a] - p0[a]) / (t1 - t_prev) * dt;
            let m2 = (p3[a] - p1[a]) / (t_next - t0) * dt;
            let (u2, u3) = (u * u, u * u * u);
            q[a] = (2.0 * u3 - 3.0 * u2 + 1.0) * p1[a]
                + (u3 - 2.0 * u2 + u) * m1
                + (-2.0 * u3 + 3.0 * u2) * p2[a]
                + (u3 - u2) * m2;
        }
        q
    }

    /// `base_from_flange` at relative time `t_s`.
    pub fn base_from_flange(&self, t_s: f64) -> Se3 {
        self.model.base_from_tool(&self.joints_at(t_s))
    }

    /// Body twist `[v; ω]` of the flange at `t_s` (`F(t + h) ≈ F(t) exp(V h)`).
    pub fn body_twist(&self, t_s: f64) -> Vec6 {
        let a = self.base_from_flange(t_s - TWIST_STEP_S);
        let b = self.base_from_flange(t_s + TWIST_STEP_S);
        (a.inverse() * b).log() / (2.0 * TWIST_STEP_S)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn interpolation_passes_through_samples_and_is_smooth() {
        let samples: Vec<JointMeasurement> = (0..20)
            .map(|k| {
                let t = k as f64 * 0.1;
                JointMeasurement {
                    timestamp_ns: 5_000_000_000 + (t * 1e9) as i64,
                    joints_rad: [t.sin(), 0.5 * t, -0.3 * t * t, 0.1, t.cos(), 0.0],
                }
            })
            .collect();
        let track = JointTrack::new(RobotModel::Ned, &samples).unwrap();
        for (k, s) in samples.iter().enumerate() {
            let q = track.joints_at(k as f64 * 0.1);
            for a in 0..6 {
                assert!((q[a] - s.joints_rad[a]).abs() < 1e-9);
            }
        }
        // Between samples, close to the underlying smooth signal.
        let t = 0.95;
        let q = track.joints_at(t);
        assert!((q[0] - f64::sin(t)).abs() < 2e-4, "{}", q[0]);
        assert!((q[2] + 0.3 * t * t).abs() < 1e-6);
    }
}
