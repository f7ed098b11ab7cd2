//! Priors on vector and scalar variables: `r = x − measured`, `∂r/∂δ = I`.

use crate::error::SolverError;
use crate::factor::{Factor, Linearization};
use crate::values::Values;
use crate::variable::{VarId, VarKey};
use nalgebra::{DMatrix, DVector, SVector};

/// A prior on an `N`-vector (biases, velocities, lever arms).
#[derive(Clone, Debug)]
pub struct PriorVector<const N: usize> {
    /// The variable.
    pub x: VarId<SVector<f64, N>>,
    /// Its measured value.
    pub measured: SVector<f64, N>,
}

impl<const N: usize> PriorVector<N> {
    /// A factor saying `x ≈ measured`.
    pub fn new(x: VarId<SVector<f64, N>>, measured: SVector<f64, N>) -> Self {
        Self { x, measured }
    }
}

impl<const N: usize> Factor for PriorVector<N> {
    fn kind(&self) -> &'static str {
        "prior_vector"
    }
    fn keys(&self) -> Vec<VarKey> {
        vec![self.x.key()]
    }
    fn residual_dim(&self) -> usize {
        N
    }
    fn linearize(&self, values: &Values) -> Result<Linearization, SolverError> {
        let r = values.get(self.x)? - self.measured;
        Ok(Linearization {
            residual: DVector::from_column_slice(r.as_slice()),
            jacobians: vec![DMatrix::identity(N, N)],
        })
    }
}

/// A prior on a scalar variable (a clock offset, a scale).
#[derive(Clone, Debug)]
pub struct PriorScalar {
    /// The variable.
    pub x: VarId<f64>,
    /// Its measured value.
    pub measured: f64,
}

impl PriorScalar {
    /// A factor saying `x ≈ measured`.
    pub fn new(x: VarId<f64>, measured: f64) -> Self {
        Self { x, measured }
    }
}

impl Factor for PriorScalar {
    fn kind(&self) -> &'static str {
        "prior_scalar"
    }
    fn keys(&self) -> Vec<VarKey> {
        vec![self.x.key()]
    }
    fn residual_dim(&self) -> usize {
        1
    }
    fn linearize(&self, values: &Values) -> Result<Linearization, SolverError> {
        let r = values.get(self.x)? - self.measured;
        Ok(Linearization {
            residual: DVector::from_element(1, r),
            jacobians: vec![DMatrix::identity(1, 1)],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Problem;
    use crate::testing::assert_factor_jacobians;
    use f2e_geom::Vec3;

    #[test]
    fn jacobians_match_numeric() {
        let mut problem = Problem::new();
        let v = problem.add_variable(Vec3::new(1.0, -2.0, 0.5));
        let s = problem.add_variable(0.25f64);
        assert_factor_jacobians(
            &PriorVector::new(v, Vec3::new(0.0, 1.0, 2.0)),
            problem.values(),
            1e-8,
        );
        assert_factor_jacobians(&PriorScalar::new(s, -1.0), problem.values(), 1e-8);
    }
}
