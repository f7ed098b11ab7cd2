//! Marginal covariances of selected variables: blocks of `H⁻¹` at the current
//! values (Laplace approximation), in each variable's tangent space.

use crate::error::SolverError;
use crate::lm::{accumulate, linearize_all};
use crate::problem::Problem;
use crate::sparse::SparseSystem;
use crate::variable::VarKey;
use nalgebra::DMatrix;

/// The `dim x dim` marginal covariance of each key, in order. Constant
/// variables get a zero matrix. Errors if `H` is singular (free gauge).
pub fn marginal_covariances(
    problem: &Problem,
    keys: &[VarKey],
) -> Result<Vec<DMatrix<f64>>, SolverError> {
    let mut system = SparseSystem::new(problem, false)?;
    let lin = linearize_all(problem, &system.layout.block_of_var, false)?;
    accumulate(&mut system, &lin);
    let n = system.layout.n;
    let zero = vec![0.0; n];
    let mut out = Vec::with_capacity(keys.len());
    for key in keys {
        let dim = problem.values.dim(*key)?;
        let Some(b) = system.layout.block_of_var.get(key.0).copied().flatten() else {
            out.push(DMatrix::zeros(dim, dim));
            continue;
        };
        let off = system.layout.offsets[b];
        let mut cov = DMatrix::zeros(dim, dim);
        for c in 0..dim {
            let mut e = vec![0.0; n];
            e[off + c] = 1.0;
            let x = system
                .solve_damped(&zero, &e)
                .ok_or_else(|| SolverError::Singular(format!("variable {}", key.0)))?;
            for r in 0..dim {
                cov[(r, c)] = x[off + r];
            }
        }
        out.push(cov);
    }
    Ok(out)
}
