//! Absolute-pose factor `r = log(prior⁻¹ · x)`, `∂r/∂δ = J_r⁻¹(r)`.

use super::to_dmatrix;
use crate::error::SolverError;
use crate::factor::{Factor, Linearization};
use crate::values::Values;
use crate::variable::{VarId, VarKey};
use f2e_geom::Se3;
use f2e_geom::lie::se3_right_jacobian_inv;
use nalgebra::DVector;

/// A direct measurement of a pose (a prior, a robot pose, a gauge anchor).
#[derive(Clone, Debug)]
pub struct PriorSe3 {
    /// The pose variable.
    pub x: VarId<Se3>,
    /// Its measured value.
    pub measured: Se3,
}

impl PriorSe3 {
    /// A factor saying `x ≈ measured`.
    pub fn new(x: VarId<Se3>, measured: Se3) -> Self {
        Self { x, measured }
    }
}

impl Factor for PriorSe3 {
    fn kind(&self) -> &'static str {
        "prior_se3"
    }
    fn keys(&self) -> Vec<VarKey> {
        vec![self.x.key()]
    }
    fn residual_dim(&self) -> usize {
        6
    }
    fn linearize(&self, values: &Values) -> Result<Linearization, SolverError> {
        let x = values.get(self.x)?;
        let r = (self.measured.inverse() * *x).log();
        Ok(Linearization {
            residual: DVector::from_column_slice(r.as_slice()),
            jacobians: vec![to_dmatrix(&se3_right_jacobian_inv(&r))],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Problem;
    use crate::testing::assert_factor_jacobians;
    use f2e_geom::Vec6;

    #[test]
    fn jacobians_match_numeric() {
        for (px, pm) in [
            (Vec6::new(0.1, 0.2, 0.3, 0.4, -0.2, 0.1), Vec6::zeros()),
            (
                Vec6::new(-1.0, 0.5, 2.0, 1.2, 0.3, -0.9),
                Vec6::new(0.0, 1.0, 0.0, 0.5, 0.5, 0.0),
            ),
        ] {
            let mut problem = Problem::new();
            let x = problem.add_variable(Se3::exp(&px));
            let f = PriorSe3::new(x, Se3::exp(&pm));
            assert_factor_jacobians(&f, problem.values(), 1e-6);
        }
    }
}
