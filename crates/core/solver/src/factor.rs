//! The factor trait: a residual of some variables with analytic Jacobians.
//!
//! Factors return the plain residual `r(x)`; the [`crate::Problem`] whitens it
//! with the factor's information and applies its robust kernel, so a factor
//! knows nothing about noise or outliers.

use crate::error::SolverError;
use crate::values::Values;
use crate::variable::VarKey;
use nalgebra::{DMatrix, DVector};

/// A residual and its Jacobians, one per key in [`Factor::keys`] order, each
/// `residual_dim x var_dim`, w.r.t. the variable's retraction `⊞`.
#[derive(Clone, Debug)]
pub struct Linearization {
    /// `r(x)`.
    pub residual: DVector<f64>,
    /// `∂r/∂δ_k` for each key.
    pub jacobians: Vec<DMatrix<f64>>,
}

/// A residual term of the objective `½ Σ ρ(‖r‖²_Ω)`.
pub trait Factor: Send + Sync {
    /// A short name used to group residuals in the report (`"between_se3"`).
    fn kind(&self) -> &'static str;
    /// The variables the residual depends on.
    fn keys(&self) -> Vec<VarKey>;
    /// Length of the residual.
    fn residual_dim(&self) -> usize;
    /// Residual and Jacobians at `values`.
    fn linearize(&self, values: &Values) -> Result<Linearization, SolverError>;
    /// Residual only (defaults to [`Factor::linearize`]).
    fn residual(&self, values: &Values) -> Result<DVector<f64>, SolverError> {
        Ok(self.linearize(values)?.residual)
    }
}
