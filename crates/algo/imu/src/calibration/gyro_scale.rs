//! Per-axis gyroscope scale-factor errors, with a constant bias, from
//! rotations another sensor measured over the same intervals (the arm's
//! kinematics, a registration-only pose graph).
//!
//! A MEMS gyro that reads 0.5 % high about the axis a scan turns about adds
//! 0.6° to a 125° sweep; the IMU factors, far tighter than that over a frame
//! interval, then bend the trajectory (measured: free-hand ATE 0.105 ->
//! 0.31 mm). Model: `ω_meas = (1 + s) ⊙ ω_true + b`, read back as
//! `ω_true = ω_meas ⊘ (1 + s) − b'`. Over each interval `k` the residual
//! `r_k = Log(ΔR_k(s, b')ᵀ R_k)` between the corrected preintegration and
//! the reference rotation `R_k` (IMU frame) is linear in a change of `b'`
//! through `∂ΔR/∂b_g` (Forster eq. 44) and, numerically, in a change of `s`.
//! The reference's frame may sit a little off the IMU's (an imperfect
//! camera-IMU rotation or hand-eye): `R_k` is taken as `Exp(φ) R_k Exp(−φ)`
//! with `φ` estimated too, else a tilt of the turn's axis would read as the
//! scale of the axes it tilts into. Gauss-Newton with zero-mean priors on
//! `s` and `b'` (an axis the motion never turns about keeps its prior, and
//! on a turn about one fixed axis the tilt takes what the scale cannot
//! tell from it), Huber-weighted intervals. A residual time offset between
//! the gyro and the reference is a nuisance parameter as well: a few
//! milliseconds of it at 0.2 rad/s misread the turn as much as a 0.5 %
//! scale error does.

use crate::{ImuBias, ImuError, ImuMeasurement, PreintegrationParams, preintegrate_between};
use f2e_geom::{Mat3, So3, Vec3};
use nalgebra::{SMatrix, SVector};

/// A loose prior on the reference frame's tilt, rad (only to keep the
/// normal equations regular where the motion leaves it free).
const TILT_PRIOR_SIGMA_RAD: f64 = 0.1;

/// A loose prior on the residual time offset, s.
const TIME_OFFSET_PRIOR_SIGMA_S: f64 = 0.02;

/// Step of the numeric derivatives in the scale and the tilt.
const EPS: f64 = 1e-5;

/// Step of the numeric derivative in the time offset, s.
const EPS_TIME_S: f64 = 1e-4;

/// How the scale factors are estimated.
#[derive(Clone, Debug, PartialEq)]
pub struct GyroScaleConfig {
    /// Prior standard deviation of each scale-factor error. Default 0.01
    /// (1 %: a factory-calibrated phone gyro is within that).
    pub scale_prior_sigma: f64,
    /// Prior standard deviation of the bias, rad/s. Default 0.05.
    pub bias_prior_sigma_radps: f64,
    /// Standard deviation of a reference rotation, rad (its weight against
    /// the priors). Default 1e-3 (0.06°).
    pub rotation_sigma_rad: f64,
    /// Gauss-Newton iterations. Default 4.
    pub iterations: usize,
}

impl Default for GyroScaleConfig {
    fn default() -> Self {
        Self {
            scale_prior_sigma: 0.01,
            bias_prior_sigma_radps: 0.05,
            rotation_sigma_rad: 1e-3,
            iterations: 4,
        }
    }
}

/// The estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct GyroScaleEstimate {
    /// Scale-factor error per axis (`ω_meas = (1 + s) ⊙ ω_true + b`).
    pub scale_error: Vec3,
    /// Bias after the scale correction, rad/s.
    pub bias_radps: Vec3,
    /// Rotation vector of the reference frame to the IMU's, rad.
    pub reference_tilt_rad: Vec3,
    /// Residual time offset: the reference's interval `[t0, t1]` matched the
    /// gyro's `[t0 + dt, t1 + dt]`, s.
    pub residual_time_offset_s: f64,
    /// One standard deviation of each scale error (from the normal
    /// equations with the priors): near the prior on an unexcited axis.
    pub scale_error_sigma: Vec3,
    /// RMS residual rotation before (no scale error, no bias), rad.
    pub rms_before_rad: f64,
    /// RMS residual rotation after, rad.
    pub rms_after_rad: f64,
    /// Intervals used.
    pub intervals: usize,
}

impl GyroScaleEstimate {
    /// The scale errors that stand out of their uncertainty by more than
    /// `n_sigma` standard deviations, on axes determined to `max_sigma` or
    /// better, the others 0: what is worth correcting (a spurious 0.2 %
    /// correction costs more than it saves, and an axis the motion hardly
    /// turns about takes up whatever the reference gets wrong).
    pub fn significant_scale_error(&self, n_sigma: f64, max_sigma: f64) -> Vec3 {
        significant_scale_error(
            &self.scale_error,
            &self.scale_error_sigma,
            n_sigma,
            max_sigma,
        )
    }
}

/// `value` where it exceeds `n_sigma` of `sigma` and `sigma <= max_sigma`,
/// else 0, per axis.
pub fn significant_scale_error(value: &Vec3, sigma: &Vec3, n_sigma: f64, max_sigma: f64) -> Vec3 {
    value.zip_map(sigma, |v, s| {
        if v.abs() > n_sigma * s && s <= max_sigma {
            v
        } else {
            0.0
        }
    })
}

/// `samples` with each gyro axis divided by `1 + s` (what
/// [`GyroScaleEstimate::scale_error`] undoes).
pub fn correct_gyro_scale(samples: &[ImuMeasurement], scale_error: &Vec3) -> Vec<ImuMeasurement> {
    samples
        .iter()
        .map(|s| {
            let mut c = *s;
            c.gyro_radps = s.gyro_radps.component_div(&scale_error.add_scalar(1.0));
            c
        })
        .collect()
}

/// Estimates the scale errors from `intervals` of `(t0_ns, t1_ns,
/// imu0_from_imu1)` (reference rotations in the IMU frame, on the IMU's
/// clock). Errors: fewer than 3 intervals covered by the samples, a
/// non-finite input or result.
pub fn estimate_gyro_scale(
    samples: &[ImuMeasurement],
    intervals: &[(i64, i64, So3)],
    params: &PreintegrationParams,
    config: &GyroScaleConfig,
) -> Result<GyroScaleEstimate, ImuError> {
    if !(config.scale_prior_sigma > 0.0
        && config.bias_prior_sigma_radps > 0.0
        && config.rotation_sigma_rad > 0.0)
    {
        return Err(ImuError::InvalidParameter(
            "gyro scale: prior and rotation sigmas must be positive".into(),
        ));
    }
    let mut s = Vec3::zeros();
    let mut b = Vec3::zeros();
    let mut phi = Vec3::zeros();
    let mut dt = 0.0f64;
    let residuals = |s: &Vec3, b: &Vec3, phi: &Vec3, dt: f64| -> Vec<Option<(Vec3, Mat3)>> {
        let corrected = correct_gyro_scale(samples, s);
        let bias = ImuBias::new(Vec3::zeros(), *b);
        let tilt = So3::exp(phi);
        let shift = (dt * 1e9).round() as i64;
        intervals
            .iter()
            .map(|(t0, t1, r)| {
                if !r.matrix().iter().all(|v| v.is_finite()) {
                    return None;
                }
                let pim =
                    preintegrate_between(&corrected, t0 + shift, t1 + shift, params, &bias).ok()?;
                let reference = tilt * *r * tilt.inverse();
                let res = (pim.delta_rotation().inverse() * reference).log();
                Some((res, pim.d_rotation_d_gyro_bias()))
            })
            .collect()
    };
    let rms = |r: &[Option<(Vec3, Mat3)>]| {
        let v: Vec<f64> = r.iter().flatten().map(|(x, _)| x.norm_squared()).collect();
        (v.iter().sum::<f64>() / v.len().max(1) as f64).sqrt()
    };
    let mut current = residuals(&s, &b, &phi, dt);
    let used = current.iter().flatten().count();
    if used < 3 {
        return Err(ImuError::TooFew {
            what: "IMU-covered intervals for the gyro scale",
            needed: 3,
            got: used,
        });
    }
    let rms_before = rms(&current);
    let w_rot = 1.0 / config.rotation_sigma_rad.powi(2);
    let mut h = SMatrix::<f64, 10, 10>::zeros();
    // Columns of the state [s, b', φ, dt] found numerically, and their steps.
    let numeric = [
        (0, EPS),
        (1, EPS),
        (2, EPS),
        (6, EPS),
        (7, EPS),
        (8, EPS),
        (9, EPS_TIME_S),
    ];
    for _ in 0..config.iterations.max(1) {
        let nudged: Vec<Vec<Option<(Vec3, Mat3)>>> = numeric
            .iter()
            .map(|&(col, step)| {
                let (mut sa, mut pa, mut da) = (s, phi, dt);
                match col {
                    0..=2 => sa[col] += step,
                    6..=8 => pa[col - 6] += step,
                    _ => da += step,
                }
                residuals(&sa, &b, &pa, da)
            })
            .collect();
        // Huber weights at 2x the median residual.
        let mut norms: Vec<f64> = current.iter().flatten().map(|(r, _)| r.norm()).collect();
        if norms.len() < 3 {
            return Err(ImuError::TooFew {
                what: "IMU-covered intervals for the gyro scale",
                needed: 3,
                got: norms.len(),
            });
        }
        norms.sort_by(f64::total_cmp);
        let k = (2.0 * norms[norms.len() / 2]).max(1e-9);
        h = SMatrix::<f64, 10, 10>::zeros();
        let mut g = SVector::<f64, 10>::zeros();
        for (idx, c) in current.iter().enumerate() {
            let Some((r, jb)) = c else { continue };
            let mut j = SMatrix::<f64, 3, 10>::zeros();
            let mut complete = true;
            for (&(col, step), column) in numeric.iter().zip(&nudged) {
                match &column[idx] {
                    Some((ra, _)) => j.set_column(col, &((ra - r) / step)),
                    None => complete = false,
                }
            }
            if !complete {
                continue;
            }
            // r(b + δ) ≈ r − J_b δ (the preintegrated rotation turns by J_b δ).
            j.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-jb));
            let n = r.norm();
            let w = w_rot * if n > k { k / n } else { 1.0 };
            h += j.transpose() * j * w;
            g += j.transpose() * r * w;
        }
        let x = SVector::<f64, 10>::from_iterator(
            s.iter()
                .chain(b.iter())
                .chain(phi.iter())
                .copied()
                .chain(std::iter::once(dt)),
        );
        let mut prior = SVector::<f64, 10>::zeros();
        for a in 0..3 {
            prior[a] = 1.0 / config.scale_prior_sigma.powi(2);
            prior[a + 3] = 1.0 / config.bias_prior_sigma_radps.powi(2);
            prior[a + 6] = 1.0 / TILT_PRIOR_SIGMA_RAD.powi(2);
        }
        prior[9] = 1.0 / TIME_OFFSET_PRIOR_SIGMA_S.powi(2);
        let prior_m = SMatrix::<f64, 10, 10>::from_diagonal(&prior);
        h += prior_m;
        g += prior_m * x;
        let Some(step) = h.cholesky().map(|c| c.solve(&(-g))) else {
            return Err(ImuError::Degenerate(
                "gyro scale: singular normal equations".into(),
            ));
        };
        s += step.fixed_rows::<3>(0).into_owned();
        b += step.fixed_rows::<3>(3).into_owned();
        phi += step.fixed_rows::<3>(6).into_owned();
        dt += step[9];
        if !(s
            .iter()
            .chain(b.iter())
            .chain(phi.iter())
            .all(|v| v.is_finite())
            && dt.is_finite())
        {
            return Err(ImuError::NonFinite("gyro scale estimate"));
        }
        current = residuals(&s, &b, &phi, dt);
    }
    let cov = h
        .try_inverse()
        .ok_or_else(|| ImuError::Degenerate("gyro scale: singular information".into()))?;
    Ok(GyroScaleEstimate {
        scale_error: s,
        bias_radps: b,
        reference_tilt_rad: phi,
        residual_time_offset_s: dt,
        scale_error_sigma: Vec3::new(cov[(0, 0)].sqrt(), cov[(1, 1)].sqrt(), cov[(2, 2)].sqrt()),
        rms_before_rad: rms_before,
        rms_after_rad: rms(&current),
        intervals: current.iter().flatten().count(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wobbling turn about mostly z, sampled at 100 Hz with a scale error
    /// and a bias; reference rotations from the true rates.
    fn scan(scale: Vec3, bias: Vec3) -> (Vec<ImuMeasurement>, Vec<(i64, i64, So3)>) {
        let rate = |t: f64| {
            Vec3::new(
                0.3 * (1.3 * t).sin(),
                0.25 * (0.9 * t + 1.0).cos(),
                0.2 + 0.15 * (0.5 * t).sin(),
            )
        };
        let dt = 0.01;
        let n = 1200;
        let mut truth = vec![So3::identity()];
        let mut samples = Vec::new();
        for k in 0..=n {
            let t = k as f64 * dt;
            let w = rate(t);
            let meas = w.component_mul(&scale.add_scalar(1.0)) + bias;
            samples.push(ImuMeasurement::new(
                (t * 1e9).round() as i64,
                Vec3::new(0.0, 0.0, 9.81),
                meas,
            ));
            if k < n {
                // Midpoint rule on the true rate, 10 sub-steps.
                let mut r = *truth.last().expect("start");
                for m in 0..10 {
                    let tm = t + (m as f64 + 0.5) * dt / 10.0;
                    r = r * So3::exp(&(rate(tm) * dt / 10.0));
                }
                truth.push(r);
            }
        }
        let intervals = (0..n - 100)
            .step_by(10)
            .map(|k| {
                let (t0, t1) = (k as f64 * dt, (k + 100) as f64 * dt);
                (
                    (t0 * 1e9).round() as i64,
                    (t1 * 1e9).round() as i64,
                    truth[k].inverse() * truth[k + 100],
                )
            })
            .collect();
        (samples, intervals)
    }

    #[test]
    fn recovers_scale_errors_and_bias_and_finds_none_where_there_are_none() {
        let params = PreintegrationParams::z_up(9.81);
        let cfg = GyroScaleConfig::default();
        let scale = Vec3::new(0.005, -0.004, 0.003);
        let bias = Vec3::new(0.002, -0.001, 0.003);
        let (samples, intervals) = scan(scale, bias);
        let e = estimate_gyro_scale(&samples, &intervals, &params, &cfg).expect("estimate");
        assert!((e.scale_error - scale).amax() < 2e-4, "{:?}", e.scale_error);
        let b_true = bias.component_div(&scale.add_scalar(1.0));
        assert!((e.bias_radps - b_true).amax() < 1e-4, "{:?}", e.bias_radps);
        assert!(e.rms_after_rad < 0.05 * e.rms_before_rad);
        // A reference frame tilted 0.2° off the IMU's: the tilt is found,
        // the scale still.
        let tilt_true = Vec3::new(0.003, -0.002, 0.001);
        let tilt = So3::exp(&tilt_true);
        let tilted: Vec<(i64, i64, So3)> = intervals
            .iter()
            .map(|(t0, t1, r)| (*t0, *t1, tilt.inverse() * *r * tilt))
            .collect();
        let e = estimate_gyro_scale(&samples, &tilted, &params, &cfg).expect("estimate");
        assert!((e.scale_error - scale).amax() < 3e-4, "{:?}", e.scale_error);
        assert!(
            (e.reference_tilt_rad - tilt_true).amax() < 2e-4,
            "{:?}",
            e.reference_tilt_rad
        );
        let (clean, intervals) = scan(Vec3::zeros(), Vec3::zeros());
        let e = estimate_gyro_scale(&clean, &intervals, &params, &cfg).expect("estimate");
        // The reference is integrated finer than the samples: 1e-5 of it.
        assert!(e.scale_error.amax() < 5e-5, "{:?}", e.scale_error);
        // Corrected, the samples integrate to the reference.
        let fixed = correct_gyro_scale(&samples, &scale);
        let (t0, t1, r) = intervals[5];
        let pim = preintegrate_between(
            &fixed,
            t0,
            t1,
            &params,
            &ImuBias::new(Vec3::zeros(), b_true),
        )
        .expect("pim");
        assert!((pim.delta_rotation().inverse() * r).log().norm() < 1e-5);
    }

    #[test]
    fn an_axis_never_turned_about_keeps_its_prior_and_bad_input_is_an_error() {
        let params = PreintegrationParams::z_up(9.81);
        let (mut samples, intervals) = scan(Vec3::zeros(), Vec3::zeros());
        // Only z turns: x and y scales are unobservable.
        for s in &mut samples {
            s.gyro_radps.x = 0.0;
            s.gyro_radps.y = 0.0;
        }
        let truth: Vec<(i64, i64, So3)> = intervals
            .iter()
            .map(|(t0, t1, _)| {
                let pim = preintegrate_between(&samples, *t0, *t1, &params, &ImuBias::zero())
                    .expect("pim");
                (*t0, *t1, pim.delta_rotation())
            })
            .collect();
        let e = estimate_gyro_scale(&samples, &truth, &params, &GyroScaleConfig::default())
            .expect("estimate");
        assert!(e.scale_error.amax() < 1e-6);
        assert!(
            e.scale_error_sigma.x > 0.009 && e.scale_error_sigma.z < 0.002,
            "{:?}",
            e.scale_error_sigma
        );
        assert!(matches!(
            estimate_gyro_scale(&samples, &truth[..2], &params, &GyroScaleConfig::default()),
            Err(ImuError::TooFew { .. })
        ));
        let bad = GyroScaleConfig {
            scale_prior_sigma: 0.0,
            ..GyroScaleConfig::default()
        };
        assert!(estimate_gyro_scale(&samples, &truth, &params, &bad).is_err());
    }
}
