//! The sensor factors of the pose graph, wrapping the sensor crates' residuals
//! for [`f2e_solver`]. One file per factor.

pub mod gravity_factor;
pub mod imu_factor;
pub mod robot_factor;

pub use gravity_factor::GravityMagnitudeFactor;
pub use imu_factor::ImuFactor;
pub use robot_factor::{RobotPoseFactor, RobotSample};

use nalgebra::{DMatrix, SMatrix};

/// Copies a fixed-size matrix into a dynamic one.
pub(crate) fn to_dmatrix<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}
