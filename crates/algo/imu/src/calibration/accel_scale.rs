//! Per-axis accelerometer scale-factor errors from a reference trajectory
//! (the arm's kinematics, a registration-only pose graph).
//!
//! The accelerometer reads mostly gravity, in a direction that turns with
//! the phone: a 1 % scale error is a 0.1 m/s² pseudo-bias that changes with
//! the phone's attitude, which a constant bias cannot take up and which the
//! IMU factors, tight over a frame interval, turn into position errors
//! (measured on a robot scan, axes 0.6-1 % off: ATE 0.144 -> 0.44 mm). Over
//! each window `[t0, t1]` of about a second the specific force rotated into
//! the world integrates to the change of velocity less gravity:
//! `Σ_k R_k f_k Δt = v(t1) − v(t0) − g T`, with `f = (f_meas − b) ⊘ (1 + s)`
//! ≈ `f_meas − b − s ⊙ f_meas`. The rotations `R_k` are interpolated
//! between the reference's poses, the velocities are its positions'
//! central differences; gravity's direction (its magnitude is given: an
//! isotropic scale error would be a gravity magnitude), the bias, the
//! scale errors and a small rotation `φ` of the IMU's axes against the
//! reference's (`R_k Exp(φ)`: an imperfect camera-IMU rotation or
//! hand-eye tilts gravity into the other axes, which would read as their
//! scale) are solved for by Gauss-Newton with zero-mean priors on the
//! scale errors and the bias. The reference gives some other point's
//! positions (the camera's): the IMU sits a lever arm `c` away in the
//! reference's body frame, which adds `(Ṙ(t1) − Ṙ(t0)) c` to a window's
//! velocity change, a few mm/s in a wobbling hand; `c` is solved for too.

use crate::between::knots_between;
use crate::{ImuError, ImuMeasurement};
use f2e_geom::{So3, Vec3};
use nalgebra::{SMatrix, SVector};

/// A loose prior on the tilt of the IMU's axes against the reference's,
/// rad (only to keep the normal equations regular).
const TILT_PRIOR_SIGMA_RAD: f64 = 0.1;

/// A loose prior on the lever arm from the reference's point to the IMU, m.
const LEVER_ARM_PRIOR_SIGMA_M: f64 = 0.1;

/// How the scale factors are estimated.
#[derive(Clone, Debug, PartialEq)]
pub struct AccelScaleConfig {
    /// Window length, s. Default 1.
    pub window_s: f64,
    /// Prior standard deviation of each scale-factor error. Default 0.02.
    pub scale_prior_sigma: f64,
    /// Prior standard deviation of the bias, m/s². Default 0.2.
    pub bias_prior_sigma_mps2: f64,
    /// Standard deviation of a window's velocity change, m/s (the
    /// reference's velocity error, twice). Default 2e-3.
    pub velocity_sigma_mps: f64,
    /// Gauss-Newton iterations. Default 4.
    pub iterations: usize,
}

impl Default for AccelScaleConfig {
    fn default() -> Self {
        Self {
            window_s: 1.0,
            scale_prior_sigma: 0.02,
            bias_prior_sigma_mps2: 0.2,
            velocity_sigma_mps: 2e-3,
            iterations: 4,
        }
    }
}

/// The estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct AccelScaleEstimate {
    /// Scale-factor error per axis (`f_meas = (1 + s) ⊙ f + b`).
    pub scale_error: Vec3,
    /// One standard deviation of each scale error.
    pub scale_error_sigma: Vec3,
    /// Bias, m/s².
    pub bias_mps2: Vec3,
    /// Gravity in the reference's world frame, m/s².
    pub gravity_in_world_mps2: Vec3,
    /// RMS velocity residual of a window before (scale 0) and after, m/s.
    pub rms_before_mps: f64,
    /// RMS velocity residual after, m/s.
    pub rms_after_mps: f64,
    /// Windows used.
    pub windows: usize,
}

impl AccelScaleEstimate {
    /// The scale errors more than `n_sigma` standard deviations from 0 on
    /// axes determined to `max_sigma` or better, the others 0.
    pub fn significant_scale_error(&self, n_sigma: f64, max_sigma: f64) -> Vec3 {
        super::gyro_scale::significant_scale_error(
            &self.scale_error,
            &self.scale_error_sigma,
            n_sigma,
            max_sigma,
        )
    }
}

/// `samples` with each accelerometer axis divided by `1 + s`.
pub fn correct_accel_scale(samples: &[ImuMeasurement], scale_error: &Vec3) -> Vec<ImuMeasurement> {
    samples
        .iter()
        .map(|s| {
            let mut c = *s;
            c.accel_mps2 = s.accel_mps2.component_div(&scale_error.add_scalar(1.0));
            c
        })
        .collect()
}

/// One window: `Σ R_k f_k Δt`, `Σ R_k diag(f_k) Δt`, `Σ R_k Δt`, `T` and
/// the reference's velocity change.
struct Window {
    rf: Vec3,
    rdf: nalgebra::Matrix3<f64>,
    r: nalgebra::Matrix3<f64>,
    /// `Σ R_k [f_k]× Δt`: how a tilt of the IMU's axes moves `Σ R f Δt`.
    rfx: nalgebra::Matrix3<f64>,
    /// `Ṙ(t1) − Ṙ(t0)`: how the lever arm moves the velocity change.
    lever: nalgebra::Matrix3<f64>,
    duration_s: f64,
    dv: Vec3,
}

/// Estimates the scale errors from the reference `poses`: `(t_ns,
/// world_from_imu rotation, the position of a point rigid with the IMU,
/// such as the camera, in the world)` in time order, on the IMU's clock, at
/// a few Hz or more (the lever arm from that point to the IMU is solved
/// for). Errors: too few windows (poses
/// spanning under three windows, or samples not covering them), a
/// non-finite result, a singular system.
pub fn estimate_accel_scale(
    samples: &[ImuMeasurement],
    poses: &[(i64, So3, Vec3)],
    gravity_mps2: f64,
    config: &AccelScaleConfig,
) -> Result<AccelScaleEstimate, ImuError> {
    if !(config.window_s > 0.0
        && config.window_s.is_finite()
        && config.scale_prior_sigma > 0.0
        && config.bias_prior_sigma_mps2 > 0.0
        && config.velocity_sigma_mps > 0.0
        && gravity_mps2 > 0.0)
    {
        return Err(ImuError::InvalidParameter(
            "accel scale: window, sigmas and gravity must be positive".into(),
        ));
    }
    if poses.windows(2).any(|w| w[1].0 <= w[0].0) {
        return Err(ImuError::NotSorted {
            what: "reference poses",
            index: 0,
        });
    }
    let n = poses.len();
    if n < 8 {
        return Err(ImuError::TooFew {
            what: "reference poses",
            needed: 8,
            got: n,
        });
    }
    let span_s = (poses[n - 1].0 - poses[0].0) as f64 * 1e-9;
    let per_s = (n - 1) as f64 / span_s.max(1e-9);
    let step = ((config.window_s * per_s).round() as usize).clamp(1, n);
    let d = 2usize; // central differences over ±2 poses
    let velocity = |i: usize| {
        let (a, b) = (&poses[i - d], &poses[i + d]);
        (b.2 - a.2) / ((b.0 - a.0) as f64 * 1e-9)
    };
    let rotation_rate = |i: usize| {
        let (a, b) = (&poses[i - d], &poses[i + d]);
        (b.1.matrix() - a.1.matrix()) / ((b.0 - a.0) as f64 * 1e-9)
    };
    let rotation_at = |t: i64| -> Option<So3> {
        let k = poses.partition_point(|p| p.0 <= t);
        if k == 0 || k >= n {
            return None;
        }
        let (a, b) = (&poses[k - 1], &poses[k]);
        let u = (t - a.0) as f64 / (b.0 - a.0) as f64;
        Some(a.1 * So3::exp(&((a.1.inverse() * b.1).log() * u)))
    };
    let mut windows = Vec::new();
    let mut i = d;
    while i + step + d < n {
        let j = i + step;
        let (t0, t1) = (poses[i].0, poses[j].0);
        let mut w = Window {
            rf: Vec3::zeros(),
            rdf: nalgebra::Matrix3::zeros(),
            r: nalgebra::Matrix3::zeros(),
            rfx: nalgebra::Matrix3::zeros(),
            lever: rotation_rate(j) - rotation_rate(i),
            duration_s: 0.0,
            dv: velocity(j) - velocity(i),
        };
        // The specific force as a piecewise-linear signal over exactly
        // [t0, t1]: its ends interpolated between the samples around them.
        let mut ok = false;
        if let Ok(knots) = knots_between(samples, t0, t1) {
            ok = true;
            for pair in knots.windows(2) {
                let ((ta, fa, _), (tb, fb, _)) = (pair[0], pair[1]);
                let dt = (tb - ta) as f64 * 1e-9;
                let Some(r) = rotation_at((ta + tb) / 2) else {
                    ok = false;
                    break;
                };
                let f = (fa + fb) * 0.5;
                let m = r.matrix();
                w.rf += m * f * dt;
                w.rdf += m * nalgebra::Matrix3::from_diagonal(&f) * dt;
                w.r += m * dt;
                w.rfx += m * f.cross_matrix() * dt;
                w.duration_s += dt;
            }
        }
        let finite =
            w.rf.iter()
                .chain(w.dv.iter())
                .chain(w.lever.iter())
                .all(|v| v.is_finite());
        if ok && finite {
            windows.push(w);
        }
        i += step.div_ceil(2);
    }
    if windows.len() < 3 {
        return Err(ImuError::TooFew {
            what: "IMU-covered windows for the accelerometer scale",
            needed: 3,
            got: windows.len(),
        });
    }
    // Gravity starts as minus the mean specific force in the world.
    let mean: Vec3 = windows.iter().map(|w| w.rf - w.dv).sum::<Vec3>()
        / windows.iter().map(|w| w.duration_s).sum::<f64>();
    if mean.norm().is_nan() || mean.norm() <= 0.1 * gravity_mps2 {
        return Err(ImuError::Degenerate(
            "accel scale: no gravity in the specific force".into(),
        ));
    }
    let mut g = -mean.normalize() * gravity_mps2;
    let (mut s, mut b, mut phi) = (Vec3::zeros(), Vec3::zeros(), Vec3::zeros());
    let mut c = Vec3::zeros();
    // Σ R Exp(φ) f_true Δt − (Δv − g T), f_true ≈ f − b − s ⊙ f, to first
    // order in φ: R (I + [φ]×) f = R f − R [f]× φ.
    let residual = |w: &Window, s: &Vec3, b: &Vec3, g: &Vec3, phi: &Vec3, c: &Vec3| -> Vec3 {
        w.rf - w.rfx * phi - w.r * b - w.rdf * s - w.dv - w.lever * c + g * w.duration_s
    };
    let rms = |s: &Vec3, b: &Vec3, g: &Vec3, phi: &Vec3, c: &Vec3| {
        let sum: f64 = windows
            .iter()
            .map(|w| residual(w, s, b, g, phi, c).norm_squared())
            .sum();
        (sum / windows.len() as f64).sqrt()
    };
    let w_v = 1.0 / config.velocity_sigma_mps.powi(2);
    let mut h = SMatrix::<f64, 14, 14>::zeros();
    let mut rms_before = None;
    for _ in 0..config.iterations.max(1) {
        // Gravity moves in the plane normal to it: g' = |g| n(g + B δ).
        let basis = {
            let n = g.normalize();
            let a = if n.x.abs() < 0.9 {
                Vec3::x()
            } else {
                Vec3::y()
            };
            let u = n.cross(&a).normalize();
            [u, n.cross(&u)]
        };
        h = SMatrix::<f64, 14, 14>::zeros();
        let mut grad = SVector::<f64, 14>::zeros();
        for w in &windows {
            let r = residual(w, &s, &b, &g, &phi, &c);
            let mut j = SMatrix::<f64, 3, 14>::zeros();
            j.fixed_view_mut::<3, 3>(0, 0).copy_from(&(-w.rdf));
            j.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-w.r));
            for (c, u) in basis.iter().enumerate() {
                j.set_column(6 + c, &(u * gravity_mps2 * w.duration_s));
            }
            j.fixed_view_mut::<3, 3>(0, 8).copy_from(&(-w.rfx));
            j.fixed_view_mut::<3, 3>(0, 11).copy_from(&(-w.lever));
            h += j.transpose() * j * w_v;
            grad += j.transpose() * r * w_v;
        }
        rms_before.get_or_insert_with(|| rms(&Vec3::zeros(), &b, &g, &phi, &c));
        let mut prior = SVector::<f64, 14>::zeros();
        let mut x = SVector::<f64, 14>::zeros();
        for a in 0..3 {
            prior[a] = 1.0 / config.scale_prior_sigma.powi(2);
            prior[a + 3] = 1.0 / config.bias_prior_sigma_mps2.powi(2);
            prior[a + 8] = 1.0 / TILT_PRIOR_SIGMA_RAD.powi(2);
            x[a] = s[a];
            x[a + 3] = b[a];
            x[a + 8] = phi[a];
            prior[a + 11] = 1.0 / LEVER_ARM_PRIOR_SIGMA_M.powi(2);
            x[a + 11] = c[a];
        }
        let prior_m = SMatrix::<f64, 14, 14>::from_diagonal(&prior);
        h += prior_m;
        grad += prior_m * x;
        let step = h
            .cholesky()
            .map(|c| c.solve(&(-grad)))
            .ok_or_else(|| ImuError::Degenerate("accel scale: singular normal equations".into()))?;
        s += step.fixed_rows::<3>(0).into_owned();
        b += step.fixed_rows::<3>(3).into_owned();
        phi += step.fixed_rows::<3>(8).into_owned();
        c += step.fixed_rows::<3>(11).into_owned();
        g = (g.normalize() + basis[0] * step[6] + basis[1] * step[7]).normalize() * gravity_mps2;
        if !(s
            .iter()
            .chain(b.iter())
            .chain(g.iter())
            .all(|v| v.is_finite()))
        {
            return Err(ImuError::NonFinite("accel scale estimate"));
        }
    }
    let cov = h
        .try_inverse()
        .ok_or_else(|| ImuError::Degenerate("accel scale: singular information".into()))?;
    Ok(AccelScaleEstimate {
        scale_error: s,
        scale_error_sigma: Vec3::new(cov[(0, 0)].sqrt(), cov[(1, 1)].sqrt(), cov[(2, 2)].sqrt()),
        bias_mps2: b,
        gravity_in_world_mps2: g,
        rms_before_mps: rms_before.unwrap_or(f64::NAN),
        rms_after_mps: rms(&s, &b, &g, &phi, &c),
        windows: windows.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A phone turning through 120° about a tilted axis while it moves on
    /// an arc, sampled at 100 Hz with scale errors and a bias; reference
    /// poses at 10 Hz.
    fn scan(scale: Vec3, bias: Vec3) -> (Vec<ImuMeasurement>, Vec<(i64, So3, Vec3)>, Vec3) {
        let g = Vec3::new(0.3, -0.2, -9.79).normalize() * 9.81;
        let axis = Vec3::new(0.3, 0.8, 0.5).normalize();
        let angle = |t: f64| 2.1 * (0.5 - 0.5 * (std::f64::consts::PI * t / 10.0).cos());
        let pose = |t: f64| {
            let r = So3::exp(&(axis * angle(t)))
                * So3::exp(&Vec3::new(0.1 * (0.7 * t).sin(), 0.0, 0.0));
            let p = Vec3::new(0.2 * (0.2 * t).cos(), 0.2 * (0.2 * t).sin(), 0.01 * t);
            (r, p)
        };
        let h = 1e-3;
        let samples = (0..=1000)
            .map(|k| {
                let t = k as f64 * 0.01;
                let (r, _) = pose(t);
                let acc = (pose(t + h).1 - 2.0 * pose(t).1 + pose(t - h).1) / (h * h);
                let f = r.inverse() * (acc - g);
                let meas = f.component_mul(&scale.add_scalar(1.0)) + bias;
                ImuMeasurement::new((t * 1e9).round() as i64, meas, Vec3::zeros())
            })
            .collect();
        let poses = (0..=100)
            .map(|k| {
                let t = k as f64 * 0.1;
                let (r, p) = pose(t);
                ((t * 1e9).round() as i64, r, p)
            })
            .collect();
        (samples, poses, g)
    }

    #[test]
    fn recovers_scale_errors_bias_and_gravity_and_no_error_where_there_is_none() {
        let cfg = AccelScaleConfig::default();
        let scale = Vec3::new(0.01, -0.008, 0.006);
        let bias = Vec3::new(0.03, -0.02, 0.05);
        let (samples, poses, g) = scan(scale, bias);
        let e = estimate_accel_scale(&samples, &poses, 9.81, &cfg).expect("estimate");
        assert!((e.scale_error - scale).amax() < 1e-3, "{:?}", e.scale_error);
        assert!(
            (e.gravity_in_world_mps2 - g).norm() < 0.01,
            "{:?}",
            e.gravity_in_world_mps2
        );
        assert!(e.rms_after_mps < 0.2 * e.rms_before_mps);
        // The reference's axes 0.6° off the IMU's: still the scale.
        let tilt = So3::exp(&Vec3::new(0.008, -0.006, 0.004));
        let tilted: Vec<(i64, So3, Vec3)> =
            poses.iter().map(|(t, r, p)| (*t, *r * tilt, *p)).collect();
        let e = estimate_accel_scale(&samples, &tilted, 9.81, &cfg).expect("estimate");
        assert!(
            (e.scale_error - scale).amax() < 1e-3,
            "tilted: {:?}",
            e.scale_error
        );
        let (clean, poses, _) = scan(Vec3::zeros(), Vec3::zeros());
        let e = estimate_accel_scale(&clean, &poses, 9.81, &cfg).expect("estimate");
        assert!(e.scale_error.amax() < 1e-3, "{:?}", e.scale_error);
        assert_eq!(e.significant_scale_error(3.0, 1.0), Vec3::zeros());
        let fixed = correct_accel_scale(&samples, &scale);
        assert!(
            (fixed[10].accel_mps2.x * (1.0 + scale.x) - samples[10].accel_mps2.x).abs() < 1e-12
        );
        assert!(matches!(
            estimate_accel_scale(&samples, &poses[..5], 9.81, &cfg),
            Err(ImuError::TooFew { .. })
        ));
    }
}
