//! Short aliases for the nalgebra types used everywhere.

/// A 3-vector of `f64`: points, directions, rotation vectors.
pub type Vec3 = nalgebra::Vector3<f64>;
/// A 6-vector of `f64`: SE(3) tangents `[translation; rotation]`, twists.
pub type Vec6 = nalgebra::Vector6<f64>;
/// A 3x3 matrix of `f64`.
pub type Mat3 = nalgebra::Matrix3<f64>;
/// A 4x4 matrix of `f64` (homogeneous transforms).
pub type Mat4 = nalgebra::Matrix4<f64>;
/// A 6x6 matrix of `f64` (SE(3) adjoints, Jacobians, information matrices).
pub type Mat6 = nalgebra::Matrix6<f64>;
