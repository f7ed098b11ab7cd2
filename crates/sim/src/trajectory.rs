//! Camera paths around the ear, as smooth functions of time (like gtsam's
//! `Scenario`): a robot sweep through a joint-space spline, and a free-hand
//! arc with slow wobble, tremor and varying speed. The IMU differentiates
//! them (see [`crate::imu_sim`]).

use crate::config::TrajectoryConfig;
use crate::ned_kinematics::ned_base_from_flange;
use crate::scene::Landmarks;
use f2e_geom::{Mat3, Se3, So3, Vec3};
use rand::Rng;

/// A continuous camera trajectory; `t_s = 0` is the first frame.
pub trait CameraTrajectory: Sync {
    /// The camera pose at time `t_s` (any time, also before 0 and after the end).
    fn world_from_camera(&self, t_s: f64) -> Se3;
}

/// The camera pose at `eye` looking at `target`, with image "up" (−y) as close
/// to `up` as possible, rolled by `roll_rad` about the optical axis.
pub fn look_at(eye: &Vec3, target: &Vec3, up: &Vec3, roll_rad: f64) -> Se3 {
    let z = (target - eye).normalize();
    let y0 = -(up - z * z.dot(up));
    let y = y0
        .try_normalize(1e-9)
        .unwrap_or_else(|| z.cross(&Vec3::x()).normalize());
    let x = y.cross(&z);
    let r =
        So3::from_matrix_orthonormalized(&Mat3::from_columns(&[x, y, z])) * So3::rot_z(roll_rad);
    Se3::new(r, *eye)
}

/// Progress along the sweep for normalised time `tau`: 0 before, 1 after,
/// zero velocity and acceleration at both ends, peak speed twice the mean.
pub fn sweep_progress(tau: f64) -> f64 {
    if tau <= 0.0 {
        0.0
    } else if tau >= 1.0 {
        1.0
    } else {
        tau - (std::f64::consts::TAU * tau).sin() / std::f64::consts::TAU
    }
}

/// The direction from the ear centre to the camera at arc angle `angle_rad`
/// (0 = along the ear's outward normal, positive towards the face).
pub fn arc_direction(lm: &Landmarks, angle_rad: f64, tilt_rad: f64) -> Vec3 {
    let (s, c) = angle_rad.sin_cos();
    let d = lm.ear_outward * c + lm.ear_forward * s;
    // Tilt the arc plane about the line through the outward normal.
    let axis = lm.ear_outward;
    So3::from_axis_angle(&axis, tilt_rad) * d
}

/// A natural cubic spline through values at uniform knots on [0, 1].
#[derive(Clone, Debug)]
pub struct UniformCubicSpline {
    values: Vec<f64>,
    second: Vec<f64>,
}

impl UniformCubicSpline {
    /// Interpolates `values` (at least 2) at knots `i / (n − 1)`.
    pub fn new(values: &[f64]) -> Self {
        let n = values.len();
        let mut second = vec![0.0; n];
        if n > 2 {
            let h = 1.0 / (n - 1) as f64;
            // Thomas algorithm for the natural spline's second derivatives.
            let m = n - 2;
            let mut c = vec![0.0; m];
            let mut d = vec![0.0; m];
            for i in 0..m {
                let rhs = 6.0 * (values[i + 2] - 2.0 * values[i + 1] + values[i]) / (h * h);
                let (a, b, cc) = (1.0, 4.0, 1.0);
                if i == 0 {
                    c[i] = cc / b;
                    d[i] = rhs / b;
                } else {
                    let den = b - a * c[i - 1];
                    c[i] = cc / den;
                    d[i] = (rhs - a * d[i - 1]) / den;
                }
            }
            for i in (0..m).rev() {
                second[i + 1] = d[i] - if i + 1 < m { c[i] * second[i + 2] } else { 0.0 };
            }
        }
        Self {
            values: values.to_vec(),
            second,
        }
    }

    /// The spline at `s` (clamped to [0, 1]).
    pub fn eval(&self, s: f64) -> f64 {
        let n = self.values.len();
        if n == 1 {
            return self.values[0];
        }
        let h = 1.0 / (n - 1) as f64;
        let s = s.clamp(0.0, 1.0);
        let i = ((s / h).floor() as usize).min(n - 2);
        let t = (s - i as f64 * h) / h;
        let (y0, y1, m0, m1) = (
            self.values[i],
            self.values[i + 1],
            self.second[i],
            self.second[i + 1],
        );
        let a = 1.0 - t;
        a * y0 + t * y1 + ((a * a * a - a) * m0 + (t * t * t - t) * m1) * h * h / 6.0
    }
}

/// The arm's sweep: joints follow a cubic spline through planned knots,
/// timed by [`sweep_progress`].
#[derive(Clone, Debug)]
pub struct RobotSweep {
    /// Robot base in the world.
    pub world_from_base: Se3,
    /// Phone camera on the flange (tool_link).
    pub flange_from_camera: Se3,
    /// Per-joint splines over progress.
    pub joint_splines: Vec<UniformCubicSpline>,
    /// Sweep duration, s.
    pub duration_s: f64,
}

impl RobotSweep {
    /// The true joint angles at `t_s`.
    pub fn joints_at(&self, t_s: f64) -> [f64; 6] {
        let s = sweep_progress(t_s / self.duration_s);
        let mut q = [0.0; 6];
        for (k, spline) in self.joint_splines.iter().enumerate().take(6) {
            q[k] = spline.eval(s);
        }
        q
    }
}

impl CameraTrajectory for RobotSweep {
    fn world_from_camera(&self, t_s: f64) -> Se3 {
        self.world_from_base * ned_base_from_flange(&self.joints_at(t_s)) * self.flange_from_camera
    }
}

/// A slow sum of sinusoids with random phases, unit amplitude per component.
#[derive(Clone, Debug)]
struct Wiggle {
    terms: Vec<(f64, f64, Vec3)>,
}

impl Wiggle {
    fn new(freqs_hz: &[f64], rng: &mut impl Rng) -> Self {
        let terms = freqs_hz
            .iter()
            .map(|&f| {
                let dir = Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                (
                    f * rng.random_range(0.8..1.25),
                    rng.random_range(0.0..std::f64::consts::TAU),
                    dir / (freqs_hz.len() as f64).sqrt(),
                )
            })
            .collect();
        Self { terms }
    }

    fn at(&self, t: f64) -> Vec3 {
        self.terms
            .iter()
            .map(|(f, p, d)| d * (std::f64::consts::TAU * f * t + p).sin())
            .sum()
    }
}

/// A free-hand arc around the ear: varying speed, slow wobble, tremor.
#[derive(Clone, Debug)]
pub struct HandheldArc {
    landmarks: Landmarks,
    cfg: TrajectoryConfig,
    duration_s: f64,
    start_rad: f64,
    roll_rad: f64,
    speed_phase: f64,
    wobble_pos: Wiggle,
    wobble_rot: Wiggle,
    tremor_pos: Wiggle,
    tremor_rot: Wiggle,
}

impl HandheldArc {
    /// A new arc over `duration_s` with its random wobble drawn from `rng`.
    pub fn new(
        landmarks: Landmarks,
        cfg: &TrajectoryConfig,
        duration_s: f64,
        rng: &mut impl Rng,
    ) -> Self {
        let arc = cfg.arc_deg.to_radians();
        let start_rad = -arc / 2.0 + rng.random_range(-0.1..0.1);
        Self {
            landmarks,
            cfg: cfg.clone(),
            duration_s,
            start_rad,
            roll_rad: std::f64::consts::FRAC_PI_2 + rng.random_range(-0.2..0.2),
            speed_phase: rng.random_range(0.0..std::f64::consts::TAU),
            wobble_pos: Wiggle::new(&[0.15, 0.27, 0.41], rng),
            wobble_rot: Wiggle::new(&[0.12, 0.23, 0.37], rng),
            tremor_pos: Wiggle::new(&[8.3, 9.7, 11.1], rng),
            tremor_rot: Wiggle::new(&[8.1, 10.3, 11.7], rng),
        }
    }

    fn progress(&self, t_s: f64) -> f64 {
        let tau = t_s / self.duration_s;
        if tau <= 0.0 || tau >= 1.0 {
            return sweep_progress(tau);
        }
        // Speed varies along the arc; the extra term vanishes (with its
        // derivative) at both ends and keeps the progress monotonic.
        let base = sweep_progress(tau);
        let v = self.cfg.speed_variation.clamp(0.0, 0.9);
        let bump = (std::f64::consts::PI * tau).sin().powi(2);
        base + v
            * 0.08
            * bump
            * (3.0 * std::f64::consts::TAU * tau + self.speed_phase).sin()
            * base
            * (1.0 - base)
    }
}

impl CameraTrajectory for HandheldArc {
    fn world_from_camera(&self, t_s: f64) -> Se3 {
        let lm = &self.landmarks;
        let arc = self.cfg.arc_deg.to_radians();
        let angle = self.start_rad + arc * self.progress(t_s);
        let dir = arc_direction(lm, angle, self.cfg.arc_tilt_deg.to_radians());
        let eye = lm.ear_center
            + dir * self.cfg.distance_m
            + self.wobble_pos.at(t_s) * self.cfg.wobble_m
            + self.tremor_pos.at(t_s) * self.cfg.tremor_m;
        let base = look_at(&eye, &lm.ear_center, &lm.ear_up, self.roll_rad);
        let wobble = self.wobble_rot.at(t_s) * self.cfg.wobble_deg.to_radians()
            + self.tremor_rot.at(t_s) * self.cfg.tremor_deg.to_radians();
        Se3::new(base.rotation * So3::exp(&wobble), eye)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_interpolates_knots_and_is_smooth() {
        let vals = [0.0, 1.0, 0.5, -0.3, 2.0];
        let s = UniformCubicSpline::new(&vals);
        for (i, v) in vals.iter().enumerate() {
            assert!((s.eval(i as f64 / 4.0) - v).abs() < 1e-12);
        }
        // Second derivative continuous across a knot (finite differences).
        let h = 1e-4;
        let d2 = |x: f64| (s.eval(x + h) - 2.0 * s.eval(x) + s.eval(x - h)) / (h * h);
        assert!((d2(0.25 - 3.0 * h) - d2(0.25 + 3.0 * h)).abs() < 0.05 * d2(0.25).abs().max(1.0));
        // A cubic through linear data is exact.
        let lin = UniformCubicSpline::new(&[0.0, 1.0, 2.0, 3.0]);
        assert!((lin.eval(0.4) - 1.2).abs() < 1e-12);
    }

    #[test]
    fn look_at_points_the_optical_axis() {
        let eye = Vec3::new(0.1, -0.3, 0.05);
        let target = Vec3::new(0.0, 0.0, 0.0);
        let pose = look_at(&eye, &target, &Vec3::z(), 0.3);
        let z = pose.rotation * Vec3::z();
        assert!((z - (target - eye).normalize()).norm() < 1e-12);
    }
}
