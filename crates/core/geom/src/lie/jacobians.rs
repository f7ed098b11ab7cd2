//! Left and right Jacobians of SO(3) and SE(3) and their inverses.
//!
//! Formulas from Barfoot, "State Estimation for Robotics" (2017), eqs. 7.77,
//! 7.86 and 7.95 (with `[rho; phi]` ordering), Taylor-expanded near zero.
//! `J_r(x) = J_l(-x)` for both groups.

use super::so3::{SMALL_ANGLE_RAD, hat};
use crate::types::{Mat3, Mat6, Vec3, Vec6};

/// Below this angle (rad) the Jacobian coefficients use their series.
const SERIES_ANGLE_RAD: f64 = 1e-4;

/// SO(3) left Jacobian: `exp(φ + δ) ≈ exp(J_l(φ) δ) · exp(φ)`.
pub fn so3_left_jacobian(phi: &Vec3) -> Mat3 {
    let theta2 = phi.norm_squared();
    let theta = theta2.sqrt();
    let k = hat(phi);
    let (a, b) = if theta < SERIES_ANGLE_RAD {
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        (
            (1.0 - theta.cos()) / theta2,
            (theta - theta.sin()) / (theta2 * theta),
        )
    };
    Mat3::identity() + k * a + k * k * b
}

/// SO(3) right Jacobian: `exp(φ + δ) ≈ exp(φ) · exp(J_r(φ) δ)`.
pub fn so3_right_jacobian(phi: &Vec3) -> Mat3 {
    so3_left_jacobian(&-phi)
}

/// Inverse of [`so3_left_jacobian`].
pub fn so3_left_jacobian_inv(phi: &Vec3) -> Mat3 {
    let theta2 = phi.norm_squared();
    let theta = theta2.sqrt();
    let k = hat(phi);
    let c = if theta < SERIES_ANGLE_RAD {
        1.0 / 12.0 + theta2 / 720.0
    } else {
        1.0 / theta2 - (1.0 + theta.cos()) / (2.0 * theta * theta.sin())
    };
    Mat3::identity() - k * 0.5 + k * k * c
}

/// Inverse of [`so3_right_jacobian`].
pub fn so3_right_jacobian_inv(phi: &Vec3) -> Mat3 {
    so3_left_jacobian_inv(&-phi)
}

/// Barfoot's `Q(ρ, φ)`, the off-diagonal block of the SE(3) left Jacobian.
fn se3_q(rho: &Vec3, phi: &Vec3) -> Mat3 {
    let theta2 = phi.norm_squared();
    let theta = theta2.sqrt();
    let p = hat(phi);
    let r = hat(rho);
    let (c1, c2, c3) = if theta < SERIES_ANGLE_RAD.max(SMALL_ANGLE_RAD) {
        (
            1.0 / 6.0 - theta2 / 120.0,
            1.0 / 24.0 - theta2 / 720.0,
            1.0 / 120.0 - theta2 / 2520.0,
        )
    } else {
        let (s, c) = theta.sin_cos();
        (
            (theta - s) / (theta2 * theta),
            (theta2 + 2.0 * c - 2.0) / (2.0 * theta2 * theta2),
            (2.0 * theta - 3.0 * s + theta * c) / (2.0 * theta2 * theta2 * theta),
        )
    };
    r * 0.5
        + (p * r + r * p + p * r * p) * c1
        + (p * p * r + r * p * p - p * r * p * 3.0) * c2
        + (p * r * p * p + p * p * r * p) * c3
}

fn split(xi: &Vec6) -> (Vec3, Vec3) {
    (
        xi.fixed_rows::<3>(0).into_owned(),
        xi.fixed_rows::<3>(3).into_owned(),
    )
}

/// SE(3) left Jacobian for `[rho; phi]`: `exp(ξ + δ) ≈ exp(J_l(ξ) δ) · exp(ξ)`.
pub fn se3_left_jacobian(xi: &Vec6) -> Mat6 {
    let (rho, phi) = split(xi);
    let j = so3_left_jacobian(&phi);
    let mut out = Mat6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&j);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&j);
    out.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&se3_q(&rho, &phi));
    out
}

/// SE(3) right Jacobian: `exp(ξ + δ) ≈ exp(ξ) · exp(J_r(ξ) δ)`.
pub fn se3_right_jacobian(xi: &Vec6) -> Mat6 {
    se3_left_jacobian(&-xi)
}

/// Inverse of [`se3_left_jacobian`], in closed form.
pub fn se3_left_jacobian_inv(xi: &Vec6) -> Mat6 {
    let (rho, phi) = split(xi);
    let j_inv = so3_left_jacobian_inv(&phi);
    let q = se3_q(&rho, &phi);
    let mut out = Mat6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&j_inv);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&j_inv);
    out.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(-j_inv * q * j_inv));
    out
}

/// Inverse of [`se3_right_jacobian`].
pub fn se3_right_jacobian_inv(xi: &Vec6) -> Mat6 {
    se3_left_jacobian_inv(&-xi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lie::{Se3, So3};
    use crate::testing::assert_jacobian_numeric;
    use approx::assert_relative_eq;
    use nalgebra::DVector;

    fn so3_cases() -> Vec<Vec3> {
        vec![
            Vec3::zeros(),
            Vec3::new(1e-7, -2e-7, 1e-7),
            Vec3::new(3e-5, 1e-5, -2e-5),
            Vec3::new(0.1, -0.2, 0.3),
            Vec3::new(1.0, 0.5, -0.7),
            Vec3::new(0.0, 2.9, 0.1),
        ]
    }

    fn se3_cases() -> Vec<Vec6> {
        let mut out = Vec::new();
        for phi in so3_cases() {
            for rho in [
                Vec3::zeros(),
                Vec3::new(0.3, -0.5, 0.2),
                Vec3::new(1e-6, 0.0, 2e-6),
            ] {
                out.push(Vec6::new(rho.x, rho.y, rho.z, phi.x, phi.y, phi.z));
            }
        }
        out
    }

    #[test]
    fn so3_right_and_left_jacobians_match_numeric() {
        for phi in so3_cases() {
            let x = DVector::from_column_slice(phi.as_slice());
            let r0 = So3::exp(&phi);
            let right = |d: &DVector<f64>| {
                let p = Vec3::new(d[0], d[1], d[2]);
                DVector::from_column_slice((r0.inverse() * So3::exp(&p)).log().as_slice())
            };
            let left = |d: &DVector<f64>| {
                let p = Vec3::new(d[0], d[1], d[2]);
                DVector::from_column_slice((So3::exp(&p) * r0.inverse()).log().as_slice())
            };
            let jr = so3_right_jacobian(&phi);
            let jl = so3_left_jacobian(&phi);
            assert_jacobian_numeric(
                right,
                &x,
                &nalgebra::DMatrix::from_column_slice(3, 3, jr.as_slice()),
                1e-6,
            );
            assert_jacobian_numeric(
                left,
                &x,
                &nalgebra::DMatrix::from_column_slice(3, 3, jl.as_slice()),
                1e-6,
            );
            assert_relative_eq!(
                so3_right_jacobian_inv(&phi) * jr,
                Mat3::identity(),
                epsilon = 1e-10
            );
            assert_relative_eq!(
                so3_left_jacobian_inv(&phi) * jl,
                Mat3::identity(),
                epsilon = 1e-10
            );
        }
    }

    #[test]
    fn se3_right_and_left_jacobians_match_numeric() {
        for xi in se3_cases() {
            let x = DVector::from_column_slice(xi.as_slice());
            let t0 = Se3::exp(&xi);
            let v6 = |d: &DVector<f64>| Vec6::from_column_slice(d.as_slice());
            let right = |d: &DVector<f64>| {
                DVector::from_column_slice((t0.inverse() * Se3::exp(&v6(d))).log().as_slice())
            };
            let left = |d: &DVector<f64>| {
                DVector::from_column_slice((Se3::exp(&v6(d)) * t0.inverse()).log().as_slice())
            };
            let jr = se3_right_jacobian(&xi);
            let jl = se3_left_jacobian(&xi);
            let dm = |m: &Mat6| nalgebra::DMatrix::from_column_slice(6, 6, m.as_slice());
            assert_jacobian_numeric(right, &x, &dm(&jr), 1e-6);
            assert_jacobian_numeric(left, &x, &dm(&jl), 1e-6);
            assert_relative_eq!(
                se3_right_jacobian_inv(&xi) * jr,
                Mat6::identity(),
                epsilon = 1e-9
            );
            assert_relative_eq!(
                se3_left_jacobian_inv(&xi) * jl,
                Mat6::identity(),
                epsilon = 1e-9
            );
        }
    }
}
