//! Preintegration of raw samples between two timestamps (e.g. two frames).

use crate::{ImuBias, ImuError, ImuMeasurement, PreintegratedImu, PreintegrationParams};
use f2e_geom::{So3, Vec3};

/// Preintegrates the IMU signal over `[t0_ns, t1_ns]`.
///
/// The samples (strictly increasing timestamps) are read as a piecewise-linear
/// signal: the values at `t0_ns` and `t1_ns` are linearly interpolated between
/// their neighbouring samples, and each sub-interval between consecutive knots
/// is integrated with the midpoint rule: the mean of its two end values (the
/// signal at the midpoint), with the bias-corrected specific force rotated by
/// half the step's rotation, `a' = Exp(ω̄ Δt/2)(ā − b_a) + b_a`, so that
/// [`PreintegratedImu::integrate`] (which applies `ΔR_k` of the step's start,
/// Forster's Euler scheme) rotates it with the midpoint rotation. This makes
/// the velocity and position second-order accurate in the step (the plain
/// Euler scheme is first-order: ~1 mm/s per second at 1 kHz in a slow wobble).
/// Works at any sample and frame rate.
///
/// Errors: `t1_ns <= t0_ns`; no sample at or before `t0_ns` or none at or after
/// `t1_ns`; non-increasing timestamps or non-finite values inside the interval;
/// invalid `params`.
pub fn preintegrate_between(
    samples: &[ImuMeasurement],
    t0_ns: i64,
    t1_ns: i64,
    params: &PreintegrationParams,
    bias_hat: &ImuBias,
) -> Result<PreintegratedImu, ImuError> {
    params.validate()?;
    let knots = knots_between(samples, t0_ns, t1_ns)?;
    let mut pim = PreintegratedImu::new(params.clone(), *bias_hat);
    for pair in knots.windows(2) {
        let (ta, aa, ga) = pair[0];
        let (tb, ab, gb) = pair[1];
        if tb <= ta {
            continue; // a knot coincides with an interval end
        }
        let dt_s = (tb - ta) as f64 * 1e-9;
        let gyro = (ga + gb) * 0.5;
        let accel = midpoint_accel(&((aa + ab) * 0.5), &gyro, bias_hat, dt_s);
        pim.try_integrate(&accel, &gyro, dt_s)?;
    }
    Ok(pim)
}

/// The signal `(t, accel, gyro)` at `t0_ns`, at every sample strictly
/// inside and at `t1_ns`, the ends linearly interpolated between their
/// neighbouring samples. Errors as [`preintegrate_between`] (but `params`).
pub(crate) fn knots_between(
    samples: &[ImuMeasurement],
    t0_ns: i64,
    t1_ns: i64,
) -> Result<Vec<(i64, Vec3, Vec3)>, ImuError> {
    if t1_ns <= t0_ns {
        return Err(ImuError::EmptyInterval { t0_ns, t1_ns });
    }
    let not_covered = || ImuError::NotCovered {
        t0_ns,
        t1_ns,
        first_ns: samples.first().map_or(0, |s| s.timestamp_ns),
        last_ns: samples.last().map_or(0, |s| s.timestamp_ns),
    };
    // First sample strictly after t0 and first sample at or after t1.
    let after_t0 = samples.partition_point(|s| s.timestamp_ns <= t0_ns);
    let at_t1 = samples.partition_point(|s| s.timestamp_ns < t1_ns);
    if after_t0 == 0 || at_t1 >= samples.len() {
        return Err(not_covered());
    }
    let window = &samples[after_t0 - 1..=at_t1];
    check_window(window, after_t0 - 1)?;

    let mut knots: Vec<(i64, Vec3, Vec3)> = Vec::with_capacity(window.len());
    knots.push(interpolate(&window[0], &window[1], t0_ns));
    for s in &window[1..window.len() - 1] {
        knots.push((s.timestamp_ns, s.accel_mps2, s.gyro_radps));
    }
    let n = window.len();
    knots.push(interpolate(&window[n - 2], &window[n - 1], t1_ns));
    Ok(knots)
}

/// `Exp(ω Δt/2)(a − b_a) + b_a` with `ω` the bias-corrected rate: the specific
/// force expressed in the step's start frame at the step's midpoint.
fn midpoint_accel(accel: &Vec3, gyro: &Vec3, bias: &ImuBias, dt_s: f64) -> Vec3 {
    let half_step = So3::exp(&((gyro - bias.gyro_radps) * (0.5 * dt_s)));
    half_step * (accel - bias.accel_mps2) + bias.accel_mps2
}

/// Strictly increasing, finite samples; `offset` is the window's index in the input.
fn check_window(window: &[ImuMeasurement], offset: usize) -> Result<(), ImuError> {
    for (k, s) in window.iter().enumerate() {
        if !s.is_finite() {
            return Err(ImuError::NonFinite("IMU sample inside the interval"));
        }
        if k > 0 && s.timestamp_ns <= window[k - 1].timestamp_ns {
            return Err(ImuError::NotSorted {
                what: "IMU samples",
                index: offset + k,
            });
        }
    }
    Ok(())
}

/// Linear interpolation between `a` and `b` at `t_ns` (`a.t <= t_ns <= b.t`).
fn interpolate(a: &ImuMeasurement, b: &ImuMeasurement, t_ns: i64) -> (i64, Vec3, Vec3) {
    let span = (b.timestamp_ns - a.timestamp_ns) as f64;
    let w = if span > 0.0 {
        ((t_ns - a.timestamp_ns) as f64 / span).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (
        t_ns,
        a.accel_mps2 * (1.0 - w) + b.accel_mps2 * w,
        a.gyro_radps * (1.0 - w) + b.gyro_radps * w,
    )
}
