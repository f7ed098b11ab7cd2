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
    // One unit column per tangent direction of the non-constant keys, all
    // solved against a single factorisation.
    let mut blocks = Vec::with_capacity(keys.len());
    let mut columns = Vec::new();
    for key in keys {
        let dim = problem.values.dim(*key)?;
        let off = system
            .layout
            .block_of_var
            .get(key.0)
            .copied()
            .flatten()
            .map(|b| system.layout.offsets[b]);
        if let Some(off) = off {
            for c in 0..dim {
                let mut e = vec![0.0; n];
                e[off + c] = 1.0;
                columns.push(e);
            }
        }
        blocks.push((dim, off));
    }
    let rhs: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
    let solved = if rhs.is_empty() {
        Vec::new()
    } else {
        system
            .solve_damped_many(&zero, &rhs)
            .ok_or_else(|| SolverError::Singular("marginal covariances".into()))?
    };
    let mut solved = solved.into_iter();
    let mut out = Vec::with_capacity(keys.len());
    for (dim, off) in blocks {
        let mut cov = DMatrix::zeros(dim, dim);
        if let Some(off) = off {
            for c in 0..dim {
                let x = solved
                    .next()
                    .ok_or_else(|| SolverError::Singular("marginal covariances".into()))?;
                for r in 0..dim {
                    cov[(r, c)] = x[off + r];
                }
            }
        }
        out.push(cov);
    }
    Ok(out)
}
