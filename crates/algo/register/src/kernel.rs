//! Robust kernels for iteratively re-weighted least squares (M-estimators).
//!
//! Each kernel maps a residual `r` to a weight `w(r) = ρ'(r) / r` that scales
//! the residual's contribution to the normal equations (Open3D's
//! `robust_kernel` semantics, Black & Rangarajan 1996).

/// An M-estimator with its scale `k` (same unit as the residual).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum RobustKernel {
    /// Plain least squares, `w = 1`.
    None,
    /// Huber: quadratic within `k`, linear beyond.
    Huber {
        /// Scale, residual units (metres for geometric residuals).
        k: f64,
    },
    /// Tukey biweight: zero weight beyond `k`.
    Tukey {
        /// Scale, residual units.
        k: f64,
    },
    /// Cauchy (Lorentzian).
    Cauchy {
        /// Scale, residual units.
        k: f64,
    },
    /// Geman-McClure.
    GemanMcClure {
        /// Scale, residual units.
        k: f64,
    },
}

impl RobustKernel {
    /// The IRLS weight of residual `r`.
    pub fn weight(&self, r: f64) -> f64 {
        match *self {
            Self::None => 1.0,
            Self::Huber { k } => {
                let a = r.abs();
                if a <= k { 1.0 } else { k / a }
            }
            Self::Tukey { k } => {
                if r.abs() > k {
                    0.0
                } else {
                    let q = 1.0 - (r / k) * (r / k);
                    q * q
                }
            }
            Self::Cauchy { k } => 1.0 / (1.0 + (r / k) * (r / k)),
            Self::GemanMcClure { k } => {
                let d = k * k + r * r;
                (k * k / d) * (k * k / d)
            }
        }
    }

    /// Checks the scale is finite and positive.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            Self::None => Ok(()),
            Self::Huber { k }
            | Self::Tukey { k }
            | Self::Cauchy { k }
            | Self::GemanMcClure { k } => {
                if k.is_finite() && k > 0.0 {
                    Ok(())
                } else {
                    Err(format!("robust kernel scale {k} must be > 0"))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `w(r) = ρ'(r)/r` checked against numeric derivatives of each kernel's ρ.
    #[test]
    fn weights_match_numeric_rho_derivative() {
        let k = 0.7;
        type Rho = fn(f64, f64) -> f64;
        let rhos: [(RobustKernel, Rho); 4] = [
            (RobustKernel::Huber { k }, |r, k| {
                if r.abs() <= k {
                    0.5 * r * r
                } else {
                    k * (r.abs() - 0.5 * k)
                }
            }),
            (RobustKernel::Tukey { k }, |r, k| {
                if r.abs() > k {
                    k * k / 6.0
                } else {
                    k * k / 6.0 * (1.0 - (1.0 - (r / k).powi(2)).powi(3))
                }
            }),
            (RobustKernel::Cauchy { k }, |r, k| {
                0.5 * k * k * (1.0 + (r / k).powi(2)).ln()
            }),
            (RobustKernel::GemanMcClure { k }, |r, k| {
                0.5 * k * k * r * r / (k * k + r * r)
            }),
        ];
        for (kernel, rho) in rhos {
            for r in [0.05, 0.3, 0.69, 0.9, 2.0, -1.3] {
                let h = 1e-6;
                let d = (rho(r + h, k) - rho(r - h, k)) / (2.0 * h);
                let w = kernel.weight(r);
                assert!(
                    (w - d / r).abs() < 1e-5,
                    "{kernel:?} r={r}: {w} vs {}",
                    d / r
                );
            }
        }
        assert_eq!(RobustKernel::None.weight(5.0), 1.0);
        assert!(RobustKernel::Huber { k: 0.0 }.validate().is_err());
    }
}
