//! The time offset between two scalar signals sampled at different rates.
//!
//! Sign convention: the estimate `offset_ns` satisfies **`b(t) ≈ a(t − offset_ns)`**,
//! i.e. a positive offset means `b` lags `a`. With `a` the gyro's angular speed
//! (IMU clock) and `b` the frames' angular speed (frame clock), an event seen
//! by the IMU at `t_imu` is stamped `t_imu + offset_ns` on the frames, so a
//! frame time maps to IMU time as `t_imu = t_frame − offset_ns`.
//!
//! With `f2e_sim`'s ground truth (`imu_time_offset_ns` = d: IMU stamps = true
//! time + d; `joints_clock_offset_ns` = c: joints stamps = frame time + c):
//! * `a` = gyro speed, `b` = frame speed (registration rotations): `offset_ns = −d`.
//! * `a` = frame speed, `b` = arm speed (FK of joints.txt): `offset_ns = c`.
//! * `a` = gyro speed, `b` = arm speed: `offset_ns = c − d`.
//!
//! Method: `b` is resampled on a uniform grid, `a` is linearly interpolated at
//! the shifted grid times, the Pearson correlation is scanned over lags
//! (coarse, then at the grid step around the best coarse lag) and the peak is
//! refined to sub-sample precision with a parabola through the three best
//! grid lags.

use crate::ImuError;

/// Settings of [`estimate_time_offset_with`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TimeOffsetConfig {
    /// Resampling step, ns. `None`: half the smaller median sample interval of
    /// the two signals (at least 0.1 ms).
    pub resample_step_ns: Option<i64>,
    /// A lag is only scored when at least this fraction of `b`'s grid overlaps `a`.
    pub min_overlap_fraction: f64,
    /// At most this many lags in the coarse scan (the fine scan then works at
    /// the resampling step around the coarse peak).
    pub max_coarse_lags: usize,
    /// Hampel de-spiking before correlating: a sample further than
    /// `k · 1.4826 · MAD` from the median of its 2 neighbours on each side (MAD
    /// of those deviations over the whole signal) is replaced by that median, so
    /// a few spikes (failed registrations) cannot dominate. `None` disables it.
    /// Lower values (≈ 4) start clipping genuine sharp features such as the
    /// V-shaped minima of `|ω|` and bias the offset by ms.
    pub hampel_threshold: Option<f64>,
}

impl Default for TimeOffsetConfig {
    fn default() -> Self {
        Self {
            resample_step_ns: None,
            min_overlap_fraction: 0.5,
            max_coarse_lags: 400,
            hampel_threshold: Some(8.0),
        }
    }
}

/// The estimated offset (see the module docs for its sign).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TimeOffset {
    /// `b(t) ≈ a(t − offset_ns)`, ns.
    pub offset_ns: i64,
    /// Pearson correlation at the best grid lag, in [−1, 1]; a weak peak (say
    /// below 0.5) means the estimate is unreliable.
    pub correlation: f64,
    /// The resampling step used, ns.
    pub resample_step_ns: i64,
    /// Whether the peak lies at the edge of `±max_offset_ns` (widen the search).
    pub at_search_boundary: bool,
}

/// [`estimate_time_offset_with`] with the default config.
pub fn estimate_time_offset(
    a: &[(i64, f64)],
    b: &[(i64, f64)],
    max_offset_ns: i64,
) -> Result<TimeOffset, ImuError> {
    estimate_time_offset_with(a, b, max_offset_ns, &TimeOffsetConfig::default())
}

/// Estimates `offset_ns` with `b(t) ≈ a(t − offset_ns)`, `|offset_ns| ≤ max_offset_ns`,
/// for signals given as `(timestamp_ns, value)` with strictly increasing times.
///
/// The signals must overlap by at least `min_overlap_fraction` of `b` at the
/// true lag. Clocks on different epochs (boot time vs Unix time) must be
/// brought within `max_offset_ns` first, e.g. by subtracting the difference of
/// the start times from `b` and adding it back to the result. The coarse scan
/// uses at most `max_coarse_lags` lags, so a search of ±5 s steps by 25 ms
/// before refining; the angular-speed peak is several 100 ms wide, which is fine.
///
/// Errors: fewer than 4 samples in either signal; unsorted or non-finite input;
/// `max_offset_ns <= 0` or a non-positive resampling step; no lag with enough
/// overlap or a constant signal (degenerate).
pub fn estimate_time_offset_with(
    a: &[(i64, f64)],
    b: &[(i64, f64)],
    max_offset_ns: i64,
    config: &TimeOffsetConfig,
) -> Result<TimeOffset, ImuError> {
    validate_signal(a, "signal a")?;
    validate_signal(b, "signal b")?;
    if max_offset_ns <= 0 {
        return Err(ImuError::InvalidParameter(format!(
            "max_offset_ns must be positive, got {max_offset_ns}"
        )));
    }
    let step_ns = match config.resample_step_ns {
        Some(s) if s > 0 => s,
        Some(s) => {
            return Err(ImuError::InvalidParameter(format!(
                "resample_step_ns must be positive, got {s}"
            )));
        }
        None => (median_interval_ns(a).min(median_interval_ns(b)) / 2).max(100_000),
    };
    let (a_owned, b_owned);
    let (a, b) = match config.hampel_threshold {
        Some(k) => {
            a_owned = hampel(a, k);
            b_owned = hampel(b, k);
            (a_owned.as_slice(), b_owned.as_slice())
        }
        None => (a, b),
    };
    let grid = resample(b, step_ns);
    let scorer = LagScorer {
        a,
        grid: &grid,
        b_start_ns: b[0].0,
        step_ns,
        min_count: ((config.min_overlap_fraction * grid.len() as f64).ceil() as usize).max(4),
    };

    // Coarse scan, then the grid step around the coarse peak.
    let coarse_step = step_ns.max(2 * max_offset_ns / config.max_coarse_lags.max(1) as i64);
    let coarse = scorer.best_lag(-max_offset_ns, max_offset_ns, coarse_step);
    let Some((coarse_lag, _)) = coarse else {
        return Err(ImuError::Degenerate(
            "time offset: no lag with enough overlap, or a constant signal".into(),
        ));
    };
    let lo = (coarse_lag - 2 * coarse_step).max(-max_offset_ns);
    let hi = (coarse_lag + 2 * coarse_step).min(max_offset_ns);
    let (lag, correlation) = scorer
        .best_lag(lo, hi, step_ns)
        .unwrap_or((coarse_lag, f64::NAN));

    // Parabolic refinement through the neighbours at ± one step.
    let before = scorer.correlation(lag - step_ns);
    let after = scorer.correlation(lag + step_ns);
    let shift = match (before, after) {
        (Some(cm), Some(cp)) => {
            let denom = cm - 2.0 * correlation + cp;
            if denom < 0.0 {
                (0.5 * (cm - cp) / denom).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        }
        _ => 0.0,
    };
    let offset_ns = lag + (shift * step_ns as f64).round() as i64;
    Ok(TimeOffset {
        offset_ns: offset_ns.clamp(-max_offset_ns, max_offset_ns),
        correlation,
        resample_step_ns: step_ns,
        at_search_boundary: lag - step_ns < -max_offset_ns || lag + step_ns > max_offset_ns,
    })
}

/// Scores lags by the Pearson correlation of `b` (on its grid) with shifted `a`.
struct LagScorer<'a> {
    a: &'a [(i64, f64)],
    grid: &'a [f64],
    b_start_ns: i64,
    step_ns: i64,
    min_count: usize,
}

impl LagScorer<'_> {
    /// The best `(lag, correlation)` over `lo..=hi` in steps of `step`.
    fn best_lag(&self, lo: i64, hi: i64, step: i64) -> Option<(i64, f64)> {
        let mut best: Option<(i64, f64)> = None;
        let mut lag = lo;
        while lag <= hi {
            if let Some(c) = self.correlation(lag)
                && best.is_none_or(|(_, bc)| c > bc)
            {
                best = Some((lag, c));
            }
            lag += step;
        }
        best
    }

    /// Pearson correlation of `b(t_k)` with `a(t_k − lag)` over the overlap.
    fn correlation(&self, lag_ns: i64) -> Option<f64> {
        let (a_first, a_last) = (self.a[0].0, self.a[self.a.len() - 1].0);
        let mut cursor = 0usize;
        let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0usize, 0.0, 0.0, 0.0, 0.0, 0.0);
        for (k, &y) in self.grid.iter().enumerate() {
            let t = self.b_start_ns + k as i64 * self.step_ns - lag_ns;
            if t < a_first || t > a_last {
                continue;
            }
            while cursor + 2 < self.a.len() && self.a[cursor + 1].0 < t {
                cursor += 1;
            }
            let x = lerp(self.a[cursor], self.a[cursor + 1], t);
            n += 1;
            sx += x;
            sy += y;
            sxx += x * x;
            syy += y * y;
            sxy += x * y;
        }
        if n < self.min_count {
            return None;
        }
        let nf = n as f64;
        let cov = sxy - sx * sy / nf;
        let vx = sxx - sx * sx / nf;
        let vy = syy - sy * sy / nf;
        let denom = (vx * vy).sqrt();
        (denom > 1e-300 && denom.is_finite()).then(|| cov / denom)
    }
}

fn validate_signal(s: &[(i64, f64)], what: &'static str) -> Result<(), ImuError> {
    if s.len() < 4 {
        return Err(ImuError::TooFew {
            what,
            needed: 4,
            got: s.len(),
        });
    }
    for (k, &(t, v)) in s.iter().enumerate() {
        if !v.is_finite() {
            return Err(ImuError::NonFinite(what));
        }
        if k > 0 && t <= s[k - 1].0 {
            return Err(ImuError::NotSorted { what, index: k });
        }
    }
    Ok(())
}

/// Half-width of the Hampel window, samples.
const HAMPEL_HALF_WIDTH: usize = 2;

/// `s` with spikes replaced by their local median (see
/// [`TimeOffsetConfig::hampel_threshold`]); unchanged if the MAD is 0.
fn hampel(s: &[(i64, f64)], k: f64) -> Vec<(i64, f64)> {
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    let mut window = Vec::with_capacity(2 * HAMPEL_HALF_WIDTH + 1);
    let local: Vec<f64> = (0..s.len())
        .map(|i| {
            let lo = i.saturating_sub(HAMPEL_HALF_WIDTH);
            let hi = (i + HAMPEL_HALF_WIDTH + 1).min(s.len());
            window.clear();
            window.extend((lo..hi).filter(|&j| j != i).map(|j| s[j].1));
            median(&mut window)
        })
        .collect();
    let mut deviations: Vec<f64> = s.iter().zip(&local).map(|(p, m)| (p.1 - m).abs()).collect();
    let mad = median(&mut deviations) * 1.4826;
    if mad <= 0.0 {
        return s.to_vec();
    }
    s.iter()
        .zip(&local)
        .map(|(&(t, v), &m)| (t, if (v - m).abs() > k * mad { m } else { v }))
        .collect()
}

fn median_interval_ns(s: &[(i64, f64)]) -> i64 {
    let mut d: Vec<i64> = s.windows(2).map(|w| w[1].0 - w[0].0).collect();
    d.sort_unstable();
    d[d.len() / 2]
}

/// `s` linearly interpolated at `start + k·step` over its span.
fn resample(s: &[(i64, f64)], step_ns: i64) -> Vec<f64> {
    let (first, last) = (s[0].0, s[s.len() - 1].0);
    let n = ((last - first) / step_ns) as usize + 1;
    let mut out = Vec::with_capacity(n);
    let mut cursor = 0usize;
    for k in 0..n {
        let t = first + k as i64 * step_ns;
        while cursor + 2 < s.len() && s[cursor + 1].0 < t {
            cursor += 1;
        }
        out.push(lerp(s[cursor], s[cursor + 1], t));
    }
    out
}

fn lerp(p: (i64, f64), q: (i64, f64), t: i64) -> f64 {
    let span = (q.0 - p.0) as f64;
    let w = ((t - p.0) as f64 / span).clamp(0.0, 1.0);
    p.1 * (1.0 - w) + q.1 * w
}
