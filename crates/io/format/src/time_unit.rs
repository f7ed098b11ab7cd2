//! Time units of the timestamps in a recording, and their inference.
//!
//! FORMAT.md: timestamps are canonically int64 nanoseconds; readers accept
//! seconds, milliseconds, microseconds or nanoseconds, inferred from the
//! median spacing of consecutive samples (or from magnitude when there is
//! only one sample), unless `meta.json` names the unit. A value stored as a
//! float64 (CoreMotion gives seconds as a double) is also accepted: the
//! 8 bytes are decoded both as an int64 and as a float64 and the plausible
//! reading is kept.

/// The unit of raw timestamps in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TimeUnit {
    /// Seconds.
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds.
    Us,
    /// Nanoseconds (canonical).
    Ns,
}

impl TimeUnit {
    /// All units, coarsest first.
    pub const ALL: [TimeUnit; 4] = [TimeUnit::S, TimeUnit::Ms, TimeUnit::Us, TimeUnit::Ns];

    /// Nanoseconds per unit.
    pub fn ns_per_unit(self) -> i64 {
        match self {
            TimeUnit::S => 1_000_000_000,
            TimeUnit::Ms => 1_000_000,
            TimeUnit::Us => 1_000,
            TimeUnit::Ns => 1,
        }
    }

    /// The short name used in `meta.json` and reports (`s`, `ms`, `us`, `ns`).
    pub fn name(self) -> &'static str {
        match self {
            TimeUnit::S => "s",
            TimeUnit::Ms => "ms",
            TimeUnit::Us => "us",
            TimeUnit::Ns => "ns",
        }
    }

    /// Parses a unit name (`s`, `ms`, `us`/`µs`, `ns`, and long forms).
    pub fn parse(name: &str) -> Option<Self> {
        match name.trim().to_ascii_lowercase().as_str() {
            "s" | "sec" | "second" | "seconds" => Some(TimeUnit::S),
            "ms" | "millisecond" | "milliseconds" => Some(TimeUnit::Ms),
            "us" | "µs" | "microsecond" | "microseconds" => Some(TimeUnit::Us),
            "ns" | "nanosecond" | "nanoseconds" => Some(TimeUnit::Ns),
            _ => None,
        }
    }
}

/// A timestamp as stored: an integer or a float, in an unknown unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RawTime {
    /// An integer count.
    Int(i64),
    /// A floating-point number.
    Float(f64),
}

impl RawTime {
    /// The value as f64 (for statistics).
    pub fn as_f64(self) -> f64 {
        match self {
            RawTime::Int(v) => v as f64,
            RawTime::Float(v) => v,
        }
    }

    /// Converts to nanoseconds; `None` on overflow or a non-finite value.
    pub fn to_ns(self, unit: TimeUnit) -> Option<i64> {
        match self {
            RawTime::Int(v) => v.checked_mul(unit.ns_per_unit()),
            RawTime::Float(v) => {
                let ns = v * unit.ns_per_unit() as f64;
                (ns.is_finite() && ns.abs() < 9.2e18).then(|| ns.round() as i64)
            }
        }
    }
}

/// Float64 readings of 8 bytes that look like a real time value (seconds or
/// a float count of ns); an int64 timestamp's bits read as a float64 are
/// tiny denormals or garbage far outside this range.
fn plausible_float_time(v: f64) -> bool {
    v == 0.0 || (v.is_finite() && (1e-3..1e20).contains(&v))
}

/// Int64 readings that look like a timestamp: non-negative and below the
/// range where float64 bit patterns of positive numbers start (~4.5e18).
fn plausible_int_time(v: i64) -> bool {
    (0..4_000_000_000_000_000_000).contains(&v)
}

/// Decodes 8-byte little-endian slots that may hold int64 bits or a float64
/// number: keeps the reading that is plausible for most slots. Returns the
/// values and whether the float reading was chosen.
pub fn decode_time_slots(slots: &[[u8; 8]]) -> (Vec<RawTime>, bool) {
    let float_votes = slots
        .iter()
        .filter(|b| {
            let f = f64::from_le_bytes(**b);
            let i = i64::from_le_bytes(**b);
            plausible_float_time(f) && !plausible_int_time(i)
        })
        .count();
    let use_float = float_votes * 2 > slots.len();
    let values = slots
        .iter()
        .map(|b| {
            if use_float {
                RawTime::Float(f64::from_le_bytes(*b))
            } else {
                RawTime::Int(i64::from_le_bytes(*b))
            }
        })
        .collect();
    (values, use_float)
}

/// Median of the positive spacings between consecutive (sorted) values;
/// `None` with fewer than two distinct values.
pub fn median_spacing(values: &[f64]) -> Option<f64> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let mut d: Vec<f64> = sorted
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

/// Infers the unit of `values` from their median spacing, choosing the unit
/// that puts it closest (in log scale) to `nominal_spacing_s`. With fewer
/// than two distinct values, classifies by magnitude (domain-facts §1:
/// ~1e18 ns since epoch, ~1e15 µs, ~1e12 ms, ~1e9 s; small values are
/// taken as seconds when fractional, else nanoseconds).
pub fn infer_time_unit(values: &[RawTime], nominal_spacing_s: f64) -> TimeUnit {
    let as_f: Vec<f64> = values.iter().map(|v| v.as_f64()).collect();
    if let Some(spacing) = median_spacing(&as_f) {
        let score = |u: TimeUnit| {
            let s = spacing * u.ns_per_unit() as f64 * 1e-9;
            (s / nominal_spacing_s).log10().abs()
        };
        let mut best = TimeUnit::Ns;
        for u in TimeUnit::ALL {
            if score(u) < score(best) {
                best = u;
            }
        }
        return best;
    }
    let v = as_f.first().copied().unwrap_or(0.0).abs();
    if values
        .iter()
        .any(|r| matches!(r, RawTime::Float(f) if f.fract() != 0.0))
        && v < 1e11
    {
        TimeUnit::S
    } else if v > 1e17 {
        TimeUnit::Ns
    } else if v > 1e14 {
        TimeUnit::Us
    } else if v > 1e11 {
        TimeUnit::Ms
    } else if v > 1e8 && v < 1e10 {
        TimeUnit::S
    } else {
        TimeUnit::Ns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ints(start: i64, step: i64, n: i64) -> Vec<RawTime> {
        (0..n).map(|i| RawTime::Int(start + i * step)).collect()
    }

    #[test]
    fn spacing_picks_the_unit_at_10_and_30_hz() {
        for (step_s, nominal) in [(0.1, 0.1), (1.0 / 30.0, 0.1), (0.01, 0.01)] {
            for u in TimeUnit::ALL {
                if u == TimeUnit::S {
                    continue;
                }
                let step = (step_s * 1e9 / u.ns_per_unit() as f64).round() as i64;
                let v = ints(1_000_000, step, 20);
                assert_eq!(infer_time_unit(&v, nominal), u, "{step_s} {u:?}");
            }
            let v: Vec<RawTime> = (0..20)
                .map(|i| RawTime::Float(1234.5 + i as f64 * step_s))
                .collect();
            assert_eq!(infer_time_unit(&v, nominal), TimeUnit::S);
        }
    }

    #[test]
    fn float_and_int_slots_are_told_apart() {
        let f: Vec<[u8; 8]> = (0..10)
            .map(|i| (1234.5 + i as f64 * 0.01).to_le_bytes())
            .collect();
        let (v, is_float) = decode_time_slots(&f);
        assert!(is_float);
        assert_eq!(v[1], RawTime::Float(1234.51));
        let n: Vec<[u8; 8]> = (0..10)
            .map(|i| (1_700_000_000_000_000_000i64 + i * 10_000_000).to_le_bytes())
            .collect();
        let (v, is_float) = decode_time_slots(&n);
        assert!(!is_float);
        assert_eq!(v[0], RawTime::Int(1_700_000_000_000_000_000));
        let small: Vec<[u8; 8]> = (0..10).map(|i| (i * 10_000_000i64).to_le_bytes()).collect();
        assert!(!decode_time_slots(&small).1);
    }

    #[test]
    fn to_ns_converts_and_rejects_overflow() {
        assert_eq!(RawTime::Int(3).to_ns(TimeUnit::Ms), Some(3_000_000));
        assert_eq!(RawTime::Float(1.5).to_ns(TimeUnit::S), Some(1_500_000_000));
        assert_eq!(RawTime::Int(i64::MAX).to_ns(TimeUnit::S), None);
        assert_eq!(RawTime::Float(f64::NAN).to_ns(TimeUnit::S), None);
    }
}
