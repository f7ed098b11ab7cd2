//! SO(3), stored as a unit quaternion.

use crate::error::GeomError;
use crate::types::{Mat3, Vec3};
use nalgebra::{Quaternion, UnitQuaternion};

/// Below this rotation angle (rad) exp/log use Taylor expansions.
pub(crate) const SMALL_ANGLE_RAD: f64 = 1e-6;

/// A 3D rotation. `a_from_b * v_in_b = v_in_a`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct So3 {
    q: UnitQuaternion<f64>,
}

/// The skew-symmetric matrix `[v]^` with `[v]^ w = v × w`.
pub fn hat(v: &Vec3) -> Mat3 {
    Mat3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The inverse of [`hat`]: the vector of a skew-symmetric matrix (its
/// antisymmetric part, if it is not exactly skew).
pub fn vee(m: &Mat3) -> Vec3 {
    Vec3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    ) * 0.5
}

impl Default for So3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl So3 {
    /// The identity rotation.
    pub fn identity() -> Self {
        Self {
            q: UnitQuaternion::identity(),
        }
    }

    /// From a unit quaternion.
    pub fn from_quaternion(q: UnitQuaternion<f64>) -> Self {
        Self { q }
    }

    /// From quaternion components `(x, y, z, w)`; normalises them. Errors on a
    /// zero or non-finite quaternion.
    pub fn from_xyzw(x: f64, y: f64, z: f64, w: f64) -> Result<Self, GeomError> {
        let raw = Quaternion::new(w, x, y, z);
        let n = raw.norm();
        if !n.is_finite() || n < 1e-12 {
            return Err(GeomError::NotARotation(format!(
                "quaternion ({x}, {y}, {z}, {w})"
            )));
        }
        Ok(Self {
            q: UnitQuaternion::from_quaternion(raw),
        })
    }

    /// Quaternion components `[x, y, z, w]` with `w >= 0`.
    pub fn to_xyzw(&self) -> [f64; 4] {
        let q = self.q.quaternion();
        let s = if q.w < 0.0 { -1.0 } else { 1.0 };
        [s * q.i, s * q.j, s * q.k, s * q.w]
    }

    /// The unit quaternion.
    pub fn quaternion(&self) -> &UnitQuaternion<f64> {
        &self.q
    }

    /// From a rotation matrix; errors unless it is orthonormal with det +1
    /// (to 1e-6).
    pub fn from_matrix(m: &Mat3) -> Result<Self, GeomError> {
        if !m.iter().all(|x| x.is_finite()) {
            return Err(GeomError::NonFinite("rotation matrix"));
        }
        let err = (m.transpose() * m - Mat3::identity()).abs().max();
        if err > 1e-6 || m.determinant() < 0.0 {
            return Err(GeomError::NotARotation(format!(
                "orthonormality error {err:.3e}"
            )));
        }
        Ok(Self::from_matrix_orthonormalized(m))
    }

    /// The rotation nearest to `m` (in Frobenius norm), for matrices that are
    /// only nearly orthonormal (accumulated round-off, float32 files).
    pub fn from_matrix_orthonormalized(m: &Mat3) -> Self {
        let svd = m.svd(true, true);
        let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
            return Self::identity();
        };
        let mut d = Mat3::identity();
        if (u * v_t).determinant() < 0.0 {
            d[(2, 2)] = -1.0;
        }
        let r = u * d * v_t;
        Self {
            q: UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r)),
        }
    }

    /// The 3x3 rotation matrix.
    pub fn matrix(&self) -> Mat3 {
        self.q.to_rotation_matrix().into_inner()
    }

    /// Rotation about `axis` (any length > 0) by `angle_rad`.
    pub fn from_axis_angle(axis: &Vec3, angle_rad: f64) -> Self {
        let n = axis.norm();
        if n < 1e-15 {
            return Self::identity();
        }
        Self::exp(&(axis / n * angle_rad))
    }

    /// Rotation about x by `angle_rad`.
    pub fn rot_x(angle_rad: f64) -> Self {
        Self::exp(&Vec3::new(angle_rad, 0.0, 0.0))
    }

    /// Rotation about y by `angle_rad`.
    pub fn rot_y(angle_rad: f64) -> Self {
        Self::exp(&Vec3::new(0.0, angle_rad, 0.0))
    }

    /// Rotation about z by `angle_rad`.
    pub fn rot_z(angle_rad: f64) -> Self {
        Self::exp(&Vec3::new(0.0, 0.0, angle_rad))
    }

    /// URDF / ROS fixed-axis roll-pitch-yaw: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_rpy(roll: f64, pitch: f64, yaw: f64) -> Self {
        Self::rot_z(yaw) * Self::rot_y(pitch) * Self::rot_x(roll)
    }

    /// The inverse of [`So3::from_rpy`]: `(roll, pitch, yaw)`, pitch in
    /// [-π/2, π/2].
    pub fn to_rpy(&self) -> (f64, f64, f64) {
        let r = self.matrix();
        let pitch = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
        if r[(2, 0)].abs() < 1.0 - 1e-12 {
            (
                r[(2, 1)].atan2(r[(2, 2)]),
                pitch,
                r[(1, 0)].atan2(r[(0, 0)]),
            )
        } else {
            // Gimbal lock: put everything into yaw.
            (0.0, pitch, (-r[(0, 1)]).atan2(r[(1, 1)]))
        }
    }

    /// The exponential map: rotation vector (axis · angle, rad) to rotation.
    pub fn exp(phi: &Vec3) -> Self {
        let theta2 = phi.norm_squared();
        let theta = theta2.sqrt();
        let (w, s) = if theta < SMALL_ANGLE_RAD {
            (1.0 - theta2 / 8.0, 0.5 - theta2 / 48.0)
        } else {
            let half = 0.5 * theta;
            (half.cos(), half.sin() / theta)
        };
        let q = Quaternion::new(w, s * phi.x, s * phi.y, s * phi.z);
        Self {
            q: UnitQuaternion::new_normalize(q),
        }
    }

    /// The logarithm: rotation vector with angle in [0, π].
    pub fn log(&self) -> Vec3 {
        let q = self.q.quaternion();
        let (w, v) = if q.w < 0.0 {
            (-q.w, -q.imag())
        } else {
            (q.w, q.imag())
        };
        let n = v.norm();
        if n < SMALL_ANGLE_RAD {
            // θ = 2 atan(n / w) ≈ 2n/w (1 - n²/(3w²))
            v * (2.0 / w) * (1.0 - n * n / (3.0 * w * w))
        } else {
            v * (2.0 * n.atan2(w) / n)
        }
    }

    /// The rotation angle in [0, π].
    pub fn angle(&self) -> f64 {
        self.log().norm()
    }

    /// The inverse rotation.
    pub fn inverse(&self) -> Self {
        Self {
            q: self.q.inverse(),
        }
    }

    /// The adjoint, equal to the rotation matrix for SO(3).
    pub fn adjoint(&self) -> Mat3 {
        self.matrix()
    }

    /// Geodesic interpolation: `a · exp(t · log(a⁻¹ b))`.
    pub fn interpolate(a: &Self, b: &Self, t: f64) -> Self {
        *a * Self::exp(&((a.inverse() * *b).log() * t))
    }

    /// Renormalises the quaternion (after many compositions).
    pub fn normalized(&self) -> Self {
        Self {
            q: UnitQuaternion::new_normalize(*self.q.quaternion()),
        }
    }
}

impl std::ops::Mul for So3 {
    type Output = So3;
    fn mul(self, rhs: So3) -> So3 {
        So3 { q: self.q * rhs.q }
    }
}

impl std::ops::Mul<Vec3> for So3 {
    type Output = Vec3;
    fn mul(self, v: Vec3) -> Vec3 {
        self.q * v
    }
}

impl std::ops::Mul<&Vec3> for &So3 {
    type Output = Vec3;
    fn mul(self, v: &Vec3) -> Vec3 {
        self.q * v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    pub(crate) fn example_tangents() -> Vec<Vec3> {
        vec![
            Vec3::zeros(),
            Vec3::new(1e-9, -2e-9, 3e-10),
            Vec3::new(1e-5, 2e-6, -3e-6),
            Vec3::new(0.1, -0.2, 0.3),
            Vec3::new(1.0, 0.5, -0.7),
            Vec3::new(0.0, 0.0, std::f64::consts::PI - 1e-7),
            Vec3::new(1.0, 1.0, 1.0).normalize() * (std::f64::consts::PI - 1e-4),
            Vec3::new(-2.0, 0.3, 0.1),
        ]
    }

    #[test]
    fn exp_log_round_trip() {
        for phi in example_tangents() {
            let r = So3::exp(&phi);
            let back = r.log();
            assert_relative_eq!(back, phi, epsilon = 1e-9);
            assert_relative_eq!(So3::exp(&back).matrix(), r.matrix(), epsilon = 1e-12);
        }
    }

    #[test]
    fn exp_matches_rodrigues() {
        for phi in example_tangents() {
            let theta = phi.norm();
            let k = hat(&phi);
            let rodrigues = if theta < 1e-12 {
                Mat3::identity() + k
            } else {
                Mat3::identity()
                    + k * (theta.sin() / theta)
                    + k * k * ((1.0 - theta.cos()) / (theta * theta))
            };
            assert_relative_eq!(So3::exp(&phi).matrix(), rodrigues, epsilon = 1e-12);
        }
    }

    #[test]
    fn log_near_pi_is_stable() {
        let r =
            So3::from_matrix(&Mat3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0)).unwrap();
        assert_relative_eq!(r.log().norm(), std::f64::consts::PI, epsilon = 1e-12);
        assert_relative_eq!(So3::exp(&r.log()).matrix(), r.matrix(), epsilon = 1e-12);
    }

    #[test]
    fn hat_vee_and_cross_product() {
        let a = Vec3::new(0.3, -1.2, 2.0);
        let b = Vec3::new(-0.7, 0.1, 0.5);
        assert_relative_eq!(hat(&a) * b, a.cross(&b));
        assert_relative_eq!(vee(&hat(&a)), a);
    }

    #[test]
    fn group_axioms() {
        let ts = example_tangents();
        for a in &ts {
            for b in &ts {
                let (ra, rb) = (So3::exp(a), So3::exp(b));
                assert_relative_eq!(
                    (ra * rb).matrix(),
                    ra.matrix() * rb.matrix(),
                    epsilon = 1e-12
                );
                assert_relative_eq!(
                    (ra * ra.inverse()).matrix(),
                    Mat3::identity(),
                    epsilon = 1e-12
                );
            }
        }
    }

    #[test]
    fn rpy_round_trip_and_urdf_order() {
        let r = So3::from_rpy(0.3, -0.4, 1.1);
        let (roll, pitch, yaw) = r.to_rpy();
        assert_relative_eq!(roll, 0.3, epsilon = 1e-12);
        assert_relative_eq!(pitch, -0.4, epsilon = 1e-12);
        assert_relative_eq!(yaw, 1.1, epsilon = 1e-12);
        let m = So3::rot_z(1.1).matrix() * So3::rot_y(-0.4).matrix() * So3::rot_x(0.3).matrix();
        assert_relative_eq!(r.matrix(), m, epsilon = 1e-12);
    }

    #[test]
    fn from_matrix_rejects_reflections_and_nan() {
        assert!(So3::from_matrix(&(-Mat3::identity())).is_err());
        assert!(So3::from_matrix(&(Mat3::identity() * f64::NAN)).is_err());
        assert!(So3::from_xyzw(0.0, 0.0, 0.0, 0.0).is_err());
    }

    #[test]
    fn interpolation_endpoints_and_midpoint() {
        let a = So3::exp(&Vec3::new(0.1, 0.2, 0.3));
        let b = So3::exp(&Vec3::new(-0.4, 0.5, 0.1));
        assert_relative_eq!(
            So3::interpolate(&a, &b, 0.0).matrix(),
            a.matrix(),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            So3::interpolate(&a, &b, 1.0).matrix(),
            b.matrix(),
            epsilon = 1e-12
        );
        let m = So3::interpolate(&a, &b, 0.5);
        assert_relative_eq!(
            (a.inverse() * m).angle(),
            (m.inverse() * b).angle(),
            epsilon = 1e-12
        );
    }
}
