//! The magnitude of the gravity variable: `r = |g| − g₀` (m/s²), so that only
//! its direction is left to the IMU factors.

use f2e_geom::Vec3;
use f2e_solver::{Factor, Linearization, SolverError, Values, VarId, VarKey};
use nalgebra::{DMatrix, DVector};

/// Holds `|g|` at the local gravity magnitude.
#[derive(Clone, Debug)]
pub struct GravityMagnitudeFactor {
    /// Gravity in the world frame, m/s².
    pub gravity_in_world: VarId<Vec3>,
    /// The known magnitude, m/s².
    pub magnitude_mps2: f64,
}

impl Factor for GravityMagnitudeFactor {
    fn kind(&self) -> &'static str {
        "gravity_magnitude"
    }
    fn keys(&self) -> Vec<VarKey> {
        vec![self.gravity_in_world.key()]
    }
    fn residual_dim(&self) -> usize {
        1
    }
    fn linearize(&self, values: &Values) -> Result<Linearization, SolverError> {
        let g = values.get(self.gravity_in_world)?;
        let norm = g.norm().max(1e-9);
        Ok(Linearization {
            residual: DVector::from_element(1, g.norm() - self.magnitude_mps2),
            jacobians: vec![DMatrix::from_row_slice(1, 3, (g / norm).as_slice())],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use f2e_solver::Problem;
    use f2e_solver::testing::assert_factor_jacobians;

    #[test]
    fn jacobian_matches_numeric_and_the_residual_is_the_excess() {
        let mut problem = Problem::new();
        let factor = GravityMagnitudeFactor {
            gravity_in_world: problem.add_variable(Vec3::new(0.4, -0.3, -9.9)),
            magnitude_mps2: 9.81,
        };
        assert_factor_jacobians(&factor, problem.values(), 1e-6);
        let r = factor.linearize(problem.values()).unwrap().residual[0];
        assert!((r - (Vec3::new(0.4, -0.3, -9.9).norm() - 9.81)).abs() < 1e-12);
    }
}
