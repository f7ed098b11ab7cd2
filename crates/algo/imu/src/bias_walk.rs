//! The bias random-walk factor between consecutive bias states.

use crate::{ImuBias, ImuError, PreintegrationParams};
use nalgebra::{SMatrix, SVector, Vector6};

/// `r_b = b_j − b_i` (`[accel; gyro]`) with the covariance of a random walk
/// over `dt_s`: `diag(σ_ba², σ_bg²)·dt`. The Jacobians are `−I` and `+I`.
#[derive(Clone, Debug, PartialEq)]
pub struct BiasRandomWalkResidual {
    /// `b_j − b_i`, `[m/s², rad/s]`.
    pub residual: SVector<f64, 6>,
    /// The residual's covariance for the interval.
    pub covariance: SMatrix<f64, 6, 6>,
    /// ∂r/∂b_i = −I.
    pub d_bias_i: SMatrix<f64, 6, 6>,
    /// ∂r/∂b_j = +I.
    pub d_bias_j: SMatrix<f64, 6, 6>,
}

/// The bias random-walk residual between `bias_i` and `bias_j`, `dt_s` apart,
/// with the random-walk densities of `params`. Errors on a non-positive `dt_s`
/// or a non-finite bias.
pub fn bias_random_walk_residual(
    bias_i: &ImuBias,
    bias_j: &ImuBias,
    dt_s: f64,
    params: &PreintegrationParams,
) -> Result<BiasRandomWalkResidual, ImuError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(ImuError::InvalidParameter(format!(
            "bias random walk dt_s must be positive, got {dt_s}"
        )));
    }
    if !bias_i.is_finite() || !bias_j.is_finite() {
        return Err(ImuError::NonFinite("bias"));
    }
    let va = params.accel_bias_random_walk.powi(2) * dt_s;
    let vg = params.gyro_bias_random_walk.powi(2) * dt_s;
    Ok(BiasRandomWalkResidual {
        residual: (*bias_j - *bias_i).to_vector(),
        covariance: SMatrix::from_diagonal(&Vector6::new(va, va, va, vg, vg, vg)),
        d_bias_i: -SMatrix::<f64, 6, 6>::identity(),
        d_bias_j: SMatrix::<f64, 6, 6>::identity(),
    })
}
