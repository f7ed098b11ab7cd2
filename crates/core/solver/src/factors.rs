//! Stock factors. One file per factor in `factors/`.

pub mod between_se3;
pub mod prior_se3;
pub mod prior_vector;

pub use between_se3::BetweenSe3;
pub use prior_se3::PriorSe3;
pub use prior_vector::{PriorScalar, PriorVector};

use nalgebra::DMatrix;

/// Copies a fixed-size matrix into a dynamic one.
pub(crate) fn to_dmatrix<const R: usize, const C: usize>(
    m: &nalgebra::SMatrix<f64, R, C>,
) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}
