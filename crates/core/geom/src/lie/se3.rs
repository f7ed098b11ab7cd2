//! SE(3): rigid transforms as a rotation and a translation.

use super::jacobians::so3_left_jacobian;
use super::so3::{So3, hat};
use crate::error::GeomError;
use crate::types::{Mat3, Mat4, Mat6, Vec3, Vec6};
use nalgebra::{Isometry3, Translation3};

/// A rigid transform `a_from_b`: `p_in_a = a_from_b * p_in_b`, i.e.
/// `R p + t`. Name variables after the frames they map between.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Se3 {
    /// The rotation part.
    pub rotation: So3,
    /// The translation part (the origin of `b` expressed in `a`), metres.
    pub translation: Vec3,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    /// The identity transform.
    pub fn identity() -> Self {
        Self {
            rotation: So3::identity(),
            translation: Vec3::zeros(),
        }
    }

    /// From rotation and translation.
    pub fn new(rotation: So3, translation: Vec3) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// A pure translation.
    pub fn from_translation(translation: Vec3) -> Self {
        Self {
            rotation: So3::identity(),
            translation,
        }
    }

    /// A pure rotation.
    pub fn from_rotation(rotation: So3) -> Self {
        Self {
            rotation,
            translation: Vec3::zeros(),
        }
    }

    /// From a homogeneous 4x4 matrix; errors if the rotation block is not a
    /// rotation or the last row is not `0 0 0 1`.
    pub fn from_matrix(m: &Mat4) -> Result<Self, GeomError> {
        if !m.iter().all(|x| x.is_finite()) {
            return Err(GeomError::NonFinite("4x4 transform"));
        }
        let last = m.fixed_view::<1, 4>(3, 0);
        if (last[0].abs() + last[1].abs() + last[2].abs() + (last[3] - 1.0).abs()) > 1e-9 {
            return Err(GeomError::NotARotation(
                "last row of a 4x4 transform is not 0 0 0 1".into(),
            ));
        }
        let r: Mat3 = m.fixed_view::<3, 3>(0, 0).into_owned();
        Ok(Self {
            rotation: So3::from_matrix(&r)?,
            translation: m.fixed_view::<3, 1>(0, 3).into_owned(),
        })
    }

    /// The homogeneous 4x4 matrix.
    pub fn matrix(&self) -> Mat4 {
        let mut m = Mat4::identity();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&self.rotation.matrix());
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.translation);
        m
    }

    /// As a nalgebra isometry.
    pub fn to_isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.translation),
            *self.rotation.quaternion(),
        )
    }

    /// From a nalgebra isometry.
    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        Self {
            rotation: So3::from_quaternion(iso.rotation),
            translation: iso.translation.vector,
        }
    }

    /// The exponential map of a tangent `[rho; phi]` (translation part first).
    pub fn exp(xi: &Vec6) -> Self {
        let rho = xi.fixed_rows::<3>(0).into_owned();
        let phi = xi.fixed_rows::<3>(3).into_owned();
        Self {
            rotation: So3::exp(&phi),
            translation: so3_left_jacobian(&phi) * rho,
        }
    }

    /// The logarithm: tangent `[rho; phi]`.
    pub fn log(&self) -> Vec6 {
        let phi = self.rotation.log();
        let rho = super::jacobians::so3_left_jacobian_inv(&phi) * self.translation;
        let mut xi = Vec6::zeros();
        xi.fixed_rows_mut::<3>(0).copy_from(&rho);
        xi.fixed_rows_mut::<3>(3).copy_from(&phi);
        xi
    }

    /// The inverse transform `b_from_a`.
    pub fn inverse(&self) -> Self {
        let r_inv = self.rotation.inverse();
        Self {
            rotation: r_inv,
            translation: -(r_inv * self.translation),
        }
    }

    /// Maps a point: `R p + t`.
    pub fn transform_point(&self, p: &Vec3) -> Vec3 {
        self.rotation * *p + self.translation
    }

    /// Maps a direction: `R v`.
    pub fn transform_vector(&self, v: &Vec3) -> Vec3 {
        self.rotation * *v
    }

    /// The 6x6 adjoint for `[rho; phi]` tangents: `exp(Ad_T ξ) = T exp(ξ) T⁻¹`.
    pub fn adjoint(&self) -> Mat6 {
        let r = self.rotation.matrix();
        let mut ad = Mat6::zeros();
        ad.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        ad.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(hat(&self.translation) * r));
        ad.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
        ad
    }

    /// Geodesic interpolation `a · exp(t · log(a⁻¹ b))`.
    pub fn interpolate(a: &Self, b: &Self, t: f64) -> Self {
        *a * Self::exp(&((a.inverse() * *b).log() * t))
    }

    /// Rotation angle in radians.
    pub fn rotation_angle(&self) -> f64 {
        self.rotation.angle()
    }

    /// Whether all components are finite.
    pub fn is_finite(&self) -> bool {
        self.translation.iter().all(|x| x.is_finite())
            && self.rotation.to_xyzw().iter().all(|x| x.is_finite())
    }
}

impl std::ops::Mul for Se3 {
    type Output = Se3;
    fn mul(self, rhs: Se3) -> Se3 {
        Se3 {
            rotation: self.rotation * rhs.rotation,
            translation: self.rotation * rhs.translation + self.translation,
        }
    }
}

impl std::ops::Mul<Vec3> for Se3 {
    type Output = Vec3;
    fn mul(self, p: Vec3) -> Vec3 {
        self.transform_point(&p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn example_tangents() -> Vec<Vec6> {
        let mut out = Vec::new();
        let rots = [
            Vec3::zeros(),
            Vec3::new(1e-9, 2e-9, -1e-9),
            Vec3::new(0.1, -0.2, 0.3),
            Vec3::new(0.0, std::f64::consts::PI - 1e-6, 0.0),
            Vec3::new(1.0, 0.5, -0.7),
        ];
        let trans = [
            Vec3::zeros(),
            Vec3::new(1e-7, 0.0, -1e-7),
            Vec3::new(0.5, -1.0, 2.0),
        ];
        for r in rots {
            for t in trans {
                out.push(Vec6::new(t.x, t.y, t.z, r.x, r.y, r.z));
            }
        }
        out
    }

    #[test]
    fn exp_log_round_trip() {
        for xi in example_tangents() {
            let t = Se3::exp(&xi);
            assert_relative_eq!(t.log(), xi, epsilon = 1e-8);
        }
    }

    #[test]
    fn exp_matches_matrix_exponential_series() {
        for xi in example_tangents()
            .into_iter()
            .filter(|x| x.fixed_rows::<3>(3).norm() < 1.5)
        {
            // 4x4 twist matrix and its exponential by series.
            let mut w = Mat4::zeros();
            w.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&hat(&xi.fixed_rows::<3>(3).into_owned()));
            w.fixed_view_mut::<3, 1>(0, 3)
                .copy_from(&xi.fixed_rows::<3>(0));
            let mut term = Mat4::identity();
            let mut sum = Mat4::identity();
            for k in 1..40 {
                term = term * w / k as f64;
                sum += term;
            }
            assert_relative_eq!(Se3::exp(&xi).matrix(), sum, epsilon = 1e-10);
        }
    }

    #[test]
    fn adjoint_is_conjugation() {
        let ts = example_tangents();
        for a in &ts {
            for b in &ts {
                let t = Se3::exp(a);
                let lhs = Se3::exp(&(t.adjoint() * b));
                let rhs = t * Se3::exp(b) * t.inverse();
                assert_relative_eq!(lhs.matrix(), rhs.matrix(), epsilon = 1e-9);
            }
        }
    }

    #[test]
    fn inverse_and_composition() {
        let a = Se3::exp(&Vec6::new(0.1, 0.2, 0.3, 0.4, -0.2, 0.1));
        let b = Se3::exp(&Vec6::new(-0.3, 0.0, 0.7, 0.0, 0.9, -0.4));
        assert_relative_eq!(
            (a * a.inverse()).matrix(),
            Mat4::identity(),
            epsilon = 1e-12
        );
        assert_relative_eq!((a * b).matrix(), a.matrix() * b.matrix(), epsilon = 1e-12);
        let p = Vec3::new(0.3, -0.1, 0.25);
        let ph = a.matrix() * nalgebra::Vector4::new(p.x, p.y, p.z, 1.0);
        assert_relative_eq!(a * p, ph.xyz(), epsilon = 1e-12);
        assert_relative_eq!(
            Se3::from_matrix(&a.matrix()).unwrap().matrix(),
            a.matrix(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn from_matrix_rejects_bad_input() {
        let mut m = Mat4::identity();
        m[(3, 0)] = 0.5;
        assert!(Se3::from_matrix(&m).is_err());
        m = Mat4::identity();
        m[(0, 3)] = f64::NAN;
        assert!(Se3::from_matrix(&m).is_err());
    }

    #[test]
    fn interpolate_endpoints() {
        let a = Se3::exp(&Vec6::new(0.1, 0.2, 0.3, 0.4, -0.2, 0.1));
        let b = Se3::exp(&Vec6::new(-0.3, 0.0, 0.7, 0.0, 0.9, -0.4));
        assert_relative_eq!(
            Se3::interpolate(&a, &b, 0.0).matrix(),
            a.matrix(),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            Se3::interpolate(&a, &b, 1.0).matrix(),
            b.matrix(),
            epsilon = 1e-12
        );
    }
}
