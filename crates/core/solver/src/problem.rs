//! A problem: variables, which of them are constant (gauge), and factors with
//! their information matrices and robust kernels.

use crate::error::SolverError;
use crate::factor::Factor;
use crate::kernel::RobustKernel;
use crate::values::Values;
use crate::variable::{VarId, VarKey, Variable};
use nalgebra::{DMatrix, DVector};

/// Handle to a factor in a [`Problem`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FactorId(pub(crate) usize);

impl FactorId {
    /// Index of the factor in its problem.
    pub fn index(self) -> usize {
        self.0
    }
}

/// A factor with its whitening and kernel.
pub(crate) struct FactorEntry {
    pub factor: Box<dyn Factor>,
    /// `W` with `Wᵀ W = Ω`; the whitened residual is `W r`.
    pub sqrt_information: DMatrix<f64>,
    pub kernel: RobustKernel,
    pub active: bool,
}

/// A non-linear least-squares problem `min ½ Σ ρ_i(‖r_i(x)‖²_{Ω_i})`.
#[derive(Default)]
pub struct Problem {
    pub(crate) values: Values,
    pub(crate) constant: Vec<bool>,
    pub(crate) factors: Vec<FactorEntry>,
}

impl Problem {
    /// An empty problem.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a variable with its initial value.
    pub fn add_variable<T: Variable>(&mut self, initial: T) -> VarId<T> {
        let id = VarId::new(self.values.vars.len());
        self.values.vars.push(Box::new(initial));
        self.constant.push(false);
        id
    }

    /// The current value of a variable.
    pub fn value<T: Variable>(&self, id: VarId<T>) -> Result<&T, SolverError> {
        self.values.get(id)
    }

    /// Overwrites the value of a variable.
    pub fn set_value<T: Variable>(&mut self, id: VarId<T>, value: T) -> Result<(), SolverError> {
        self.values.set(id, value)
    }

    /// All values.
    pub fn values(&self) -> &Values {
        &self.values
    }

    /// Holds a variable constant (fixes the gauge or a known calibration).
    pub fn set_constant(&mut self, key: impl Into<VarKey>) {
        let k = key.into().0;
        if let Some(c) = self.constant.get_mut(k) {
            *c = true;
        }
    }

    /// Lets a constant variable vary again.
    pub fn set_variable(&mut self, key: impl Into<VarKey>) {
        let k = key.into().0;
        if let Some(c) = self.constant.get_mut(k) {
            *c = false;
        }
    }

    /// Whether a variable is held constant.
    pub fn is_constant(&self, key: impl Into<VarKey>) -> bool {
        self.constant.get(key.into().0).copied().unwrap_or(false)
    }

    /// Number of variables.
    pub fn num_variables(&self) -> usize {
        self.values.len()
    }

    /// Number of factors (active or not).
    pub fn num_factors(&self) -> usize {
        self.factors.len()
    }

    /// Adds a factor with information matrix `information` (`residual_dim` square,
    /// symmetric positive semi-definite) and a robust kernel.
    pub fn add_factor(
        &mut self,
        factor: impl Factor + 'static,
        information: &DMatrix<f64>,
        kernel: RobustKernel,
    ) -> Result<FactorId, SolverError> {
        let kind = factor.kind();
        for key in factor.keys() {
            self.values.dim(key)?;
        }
        if !kernel.is_valid() {
            return Err(SolverError::BadConfig(format!(
                "kernel {kernel:?} for `{kind}`"
            )));
        }
        let sqrt_information = sqrt_information(kind, factor.residual_dim(), information)?;
        self.factors.push(FactorEntry {
            factor: Box::new(factor),
            sqrt_information,
            kernel,
            active: true,
        });
        Ok(FactorId(self.factors.len() - 1))
    }

    /// Adds a factor with isotropic noise `sigma` (same unit as the residual).
    pub fn add_factor_isotropic(
        &mut self,
        factor: impl Factor + 'static,
        sigma: f64,
        kernel: RobustKernel,
    ) -> Result<FactorId, SolverError> {
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(SolverError::BadInformation {
                kind: factor.kind(),
                reason: format!("sigma {sigma} is not positive"),
            });
        }
        let n = factor.residual_dim();
        let info = DMatrix::identity(n, n) / (sigma * sigma);
        self.add_factor(factor, &info, kernel)
    }

    /// Changes a factor's kernel (graduated non-convexity, re-weighting).
    pub fn set_kernel(&mut self, id: FactorId, kernel: RobustKernel) -> Result<(), SolverError> {
        if !kernel.is_valid() {
            return Err(SolverError::BadConfig(format!("kernel {kernel:?}")));
        }
        let f = self
            .factors
            .get_mut(id.0)
            .ok_or(SolverError::UnknownFactor(id.0))?;
        f.kernel = kernel;
        Ok(())
    }

    /// Switches a factor on or off (hard outlier rejection).
    pub fn set_active(&mut self, id: FactorId, active: bool) -> Result<(), SolverError> {
        let f = self
            .factors
            .get_mut(id.0)
            .ok_or(SolverError::UnknownFactor(id.0))?;
        f.active = active;
        Ok(())
    }

    /// Whether a factor is active.
    pub fn is_active(&self, id: FactorId) -> bool {
        self.factors.get(id.0).is_some_and(|f| f.active)
    }

    /// The factor's kind.
    pub fn factor_kind(&self, id: FactorId) -> Option<&'static str> {
        self.factors.get(id.0).map(|f| f.factor.kind())
    }

    /// Squared whitened residual `s = ‖W r‖²` of a factor at the current values.
    pub fn factor_chi2(&self, id: FactorId) -> Result<f64, SolverError> {
        let f = self
            .factors
            .get(id.0)
            .ok_or(SolverError::UnknownFactor(id.0))?;
        let r = f.factor.residual(&self.values)?;
        Ok((&f.sqrt_information * r).norm_squared())
    }

    /// The robust weight `ρ'(s)` a factor has at the current values (1 = inlier,
    /// near 0 = rejected by a redescending kernel).
    pub fn factor_weight(&self, id: FactorId) -> Result<f64, SolverError> {
        let s = self.factor_chi2(id)?;
        let kernel = self.factors.get(id.0).map(|f| f.kernel).unwrap_or_default();
        Ok(kernel.evaluate(s).1)
    }

    /// The current residual of a factor (unwhitened).
    pub fn factor_residual(&self, id: FactorId) -> Result<DVector<f64>, SolverError> {
        let f = self
            .factors
            .get(id.0)
            .ok_or(SolverError::UnknownFactor(id.0))?;
        f.factor.residual(&self.values)
    }
}

/// `W` with `Wᵀ W = Ω`, via the symmetric eigen-decomposition (so rank-deficient
/// information, such as registration of a flat patch, is accepted).
fn sqrt_information(
    kind: &'static str,
    dim: usize,
    information: &DMatrix<f64>,
) -> Result<DMatrix<f64>, SolverError> {
    let bad = |reason: String| SolverError::BadInformation { kind, reason };
    if information.shape() != (dim, dim) {
        return Err(bad(format!(
            "shape {:?}, residual has {dim} rows",
            information.shape()
        )));
    }
    if !information.iter().all(|x| x.is_finite()) {
        return Err(bad("non-finite entries".into()));
    }
    let scale = information.abs().max().max(f64::MIN_POSITIVE);
    if (information - information.transpose()).abs().max() > 1e-9 * scale {
        return Err(bad("not symmetric".into()));
    }
    let eig = information.clone().symmetric_eigen();
    if eig.eigenvalues.iter().any(|&l| l < -1e-9 * scale) {
        return Err(bad("negative eigenvalue".into()));
    }
    let sqrt_l = DMatrix::from_diagonal(&eig.eigenvalues.map(|l| l.max(0.0).sqrt()));
    Ok(sqrt_l * eig.eigenvectors.transpose())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sqrt_information_squares_back() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let w = sqrt_information("t", 3, &a).unwrap();
        assert!((w.transpose() * &w - &a).abs().max() < 1e-12);
        assert!(sqrt_information("t", 3, &(-a.clone())).is_err());
        assert!(sqrt_information("t", 2, &a).is_err());
    }
}
