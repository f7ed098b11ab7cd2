//! Relative-pose factor `r = log(measured⁻¹ · a⁻¹ · b)` for a measured `a_from_b`.
//!
//! With right perturbations `a ⊞ δa`, `b ⊞ δb` and `E = measured⁻¹ a⁻¹ b`:
//! `∂r/∂δb = J_r⁻¹(r)` and `∂r/∂δa = −J_r⁻¹(r) · Ad(b⁻¹ a)`.

use super::to_dmatrix;
use crate::error::SolverError;
use crate::factor::{Factor, Linearization};
use crate::values::Values;
use crate::variable::{VarId, VarKey};
use f2e_geom::Se3;
use f2e_geom::lie::se3_right_jacobian_inv;
use nalgebra::DVector;

/// A measured relative transform `a_from_b` between two poses `world_from_a`,
/// `world_from_b`.
#[derive(Clone, Debug)]
pub struct BetweenSe3 {
    /// `world_from_a`.
    pub a: VarId<Se3>,
    /// `world_from_b`.
    pub b: VarId<Se3>,
    /// The measured `a_from_b`.
    pub a_from_b: Se3,
}

impl BetweenSe3 {
    /// A factor saying `world_from_a⁻¹ · world_from_b ≈ a_from_b`.
    pub fn new(a: VarId<Se3>, b: VarId<Se3>, a_from_b: Se3) -> Self {
        Self { a, b, a_from_b }
    }
}

impl Factor for BetweenSe3 {
    fn kind(&self) -> &'static str {
        "between_se3"
    }
    fn keys(&self) -> Vec<VarKey> {
        vec![self.a.key(), self.b.key()]
    }
    fn residual_dim(&self) -> usize {
        6
    }
    fn linearize(&self, values: &Values) -> Result<Linearization, SolverError> {
        let world_from_a = values.get(self.a)?;
        let world_from_b = values.get(self.b)?;
        let a_from_b = world_from_a.inverse() * *world_from_b;
        let r = (self.a_from_b.inverse() * a_from_b).log();
        let jr_inv = se3_right_jacobian_inv(&r);
        let d_b = jr_inv;
        let d_a = -jr_inv * a_from_b.inverse().adjoint();
        Ok(Linearization {
            residual: DVector::from_column_slice(r.as_slice()),
            jacobians: vec![to_dmatrix(&d_a), to_dmatrix(&d_b)],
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
        let poses = [
            Vec6::new(0.1, 0.2, 0.3, 0.4, -0.2, 0.1),
            Vec6::new(-1.0, 0.5, 2.0, 1.2, 0.3, -0.9),
            Vec6::zeros(),
        ];
        for pa in poses {
            for pb in poses {
                let mut problem = Problem::new();
                let a = problem.add_variable(Se3::exp(&pa));
                let b = problem.add_variable(Se3::exp(&pb));
                let f = BetweenSe3::new(a, b, Se3::exp(&Vec6::new(0.3, 0.0, -0.1, 0.2, 0.1, 0.4)));
                assert_factor_jacobians(&f, problem.values(), 1e-6);
            }
        }
    }

    #[test]
    fn zero_residual_at_measurement() {
        let mut problem = Problem::new();
        let wa = Se3::exp(&Vec6::new(0.1, 0.2, 0.3, 0.4, -0.2, 0.1));
        let ab = Se3::exp(&Vec6::new(0.5, -0.1, 0.0, 0.0, 0.3, 0.2));
        let a = problem.add_variable(wa);
        let b = problem.add_variable(wa * ab);
        let f = BetweenSe3::new(a, b, ab);
        let lin = f.linearize(problem.values()).unwrap();
        assert!(lin.residual.norm() < 1e-12);
    }
}
