//! Robust kernels `ρ(s)` of the squared whitened residual `s = ‖r‖²_Ω`.
//!
//! The solver uses iteratively reweighted least squares: each factor's whitened
//! residual and Jacobian are scaled by `√ρ'(s)`. The cost reported is `½ Σ ρ(s)`.

/// A robust loss on the squared whitened residual.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum RobustKernel {
    /// Plain least squares, `ρ(s) = s`.
    #[default]
    None,
    /// Huber with threshold `k` (in whitened units, i.e. sigmas).
    Huber(f64),
    /// Cauchy with scale `c`: `ρ(s) = c² ln(1 + s/c²)`.
    Cauchy(f64),
    /// Geman-McClure with scale `c`: `ρ(s) = c² s / (c² + s)`; redescending, so
    /// gross outliers get weight near zero (used by graduated non-convexity).
    GemanMcClure(f64),
}

impl RobustKernel {
    /// `(ρ(s), ρ'(s))`.
    pub fn evaluate(&self, s: f64) -> (f64, f64) {
        match *self {
            RobustKernel::None => (s, 1.0),
            RobustKernel::Huber(k) => {
                let k2 = k * k;
                if s <= k2 {
                    (s, 1.0)
                } else {
                    let r = s.sqrt();
                    (2.0 * k * r - k2, k / r)
                }
            }
            RobustKernel::Cauchy(c) => {
                let c2 = c * c;
                (c2 * (s / c2).ln_1p(), 1.0 / (1.0 + s / c2))
            }
            RobustKernel::GemanMcClure(c) => {
                let c2 = c * c;
                let d = c2 + s;
                (c2 * s / d, c2 * c2 / (d * d))
            }
        }
    }

    /// Whether the kernel's parameter is valid (finite and positive).
    pub fn is_valid(&self) -> bool {
        match *self {
            RobustKernel::None => true,
            RobustKernel::Huber(p) | RobustKernel::Cauchy(p) | RobustKernel::GemanMcClure(p) => {
                p.is_finite() && p > 0.0
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivative_matches_numeric() {
        for k in [
            RobustKernel::None,
            RobustKernel::Huber(1.5),
            RobustKernel::Cauchy(2.0),
            RobustKernel::GemanMcClure(0.7),
        ] {
            for s in [0.01f64, 0.5, 1.0, 3.0, 20.0, 400.0] {
                let h = 1e-6 * s.max(1.0);
                let numeric = (k.evaluate(s + h).0 - k.evaluate(s - h).0) / (2.0 * h);
                let (_, d) = k.evaluate(s);
                assert!((numeric - d).abs() < 1e-6, "{k:?} s={s}: {numeric} vs {d}");
            }
        }
    }

    #[test]
    fn kernels_agree_with_least_squares_near_zero() {
        for k in [
            RobustKernel::Huber(1.0),
            RobustKernel::Cauchy(1.0),
            RobustKernel::GemanMcClure(1.0),
        ] {
            let (rho, w) = k.evaluate(1e-8);
            assert!((rho - 1e-8).abs() < 1e-12 && (w - 1.0).abs() < 1e-6);
        }
        // Redescending: a huge residual has almost no weight.
        assert!(RobustKernel::GemanMcClure(1.0).evaluate(1e6).1 < 1e-10);
    }
}
