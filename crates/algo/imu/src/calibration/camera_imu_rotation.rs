//! The camera-to-IMU rotation from paired relative rotations.
//!
//! For rigidly attached sensors `R_imu = X R_cam Xᵀ` with `X = imu_from_camera`,
//! so the rotation vectors satisfy `log(R_imu) = X log(R_cam)` (the rotation-axis
//! method of Park & Martin 1994 / Shiu & Ahmed). `X` is the closed-form
//! orthogonal Procrustes (Kabsch) solution over all pairs, re-weighted with a
//! Cauchy kernel to resist a few outlier pairs (failed registrations).

use crate::ImuError;
use f2e_geom::{Mat3, So3, Vec3};

/// A used pair: `(R_cam, log R_cam)`, `(R_imu, log R_imu)`.
type AxisPair = ((So3, Vec3), (So3, Vec3));

/// Settings of [`camera_imu_rotation_with`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraImuRotationConfig {
    /// Pairs whose camera and IMU rotations are both smaller than this carry no
    /// axis information and are skipped, rad.
    pub min_rotation_rad: f64,
    /// Scale of the Cauchy re-weighting of per-pair residuals, rad.
    pub robust_scale_rad: f64,
    /// Pairs whose final residual exceeds this count as outliers (and are
    /// excluded from the final solve), rad.
    pub inlier_threshold_rad: f64,
    /// Re-weighting iterations.
    pub max_iterations: usize,
    /// Error out as degenerate when the second singular value of the axis
    /// correlation matrix is below this fraction of the first (all rotation
    /// axes parallel).
    pub min_singular_ratio: f64,
}

impl Default for CameraImuRotationConfig {
    fn default() -> Self {
        Self {
            min_rotation_rad: 1e-3,
            robust_scale_rad: 0.01,
            inlier_threshold_rad: 0.03,
            max_iterations: 20,
            min_singular_ratio: 1e-3,
        }
    }
}

/// What [`camera_imu_rotation`] found.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraImuRotationReport {
    /// Pairs given.
    pub num_pairs: usize,
    /// Pairs with enough rotation to be used.
    pub num_used: usize,
    /// Used pairs within `inlier_threshold_rad` of the solution.
    pub num_inliers: usize,
    /// RMS of `angle(R_imu⁻¹ X R_cam Xᵀ)` over the inliers, rad.
    pub rms_residual_rad: f64,
    /// The largest residual over the used pairs, rad.
    pub max_residual_rad: f64,
    /// Singular values of the (inlier) axis correlation matrix, descending.
    pub singular_values: [f64; 3],
    /// `singular_values[1] / singular_values[0]`: near 0 means the rotation
    /// about the dominant axis is poorly observed.
    pub axis_spread_ratio: f64,
}

/// [`camera_imu_rotation_with`] with the default config.
pub fn camera_imu_rotation(
    pairs: &[(So3, So3)],
) -> Result<(So3, CameraImuRotationReport), ImuError> {
    camera_imu_rotation_with(pairs, &CameraImuRotationConfig::default())
}

/// `imu_from_camera` from pairs `(camera_i_from_camera_j, imu_i_from_imu_j)`
/// (registration and integrated gyro over the same interval).
///
/// Errors: fewer than 2 usable pairs; all axes parallel (degenerate); non-finite
/// rotations.
pub fn camera_imu_rotation_with(
    pairs: &[(So3, So3)],
    config: &CameraImuRotationConfig,
) -> Result<(So3, CameraImuRotationReport), ImuError> {
    let axes = rotation_vectors(pairs, config.min_rotation_rad)?;
    let mut weights = vec![1.0; axes.len()];
    let (mut imu_from_camera, _) = weighted_procrustes(&axes, &weights);
    for _ in 0..config.max_iterations {
        for (w, (cam, imu)) in weights.iter_mut().zip(&axes) {
            let r = residual_rad(&imu_from_camera, cam, imu) / config.robust_scale_rad;
            *w = 1.0 / (1.0 + r * r);
        }
        imu_from_camera = weighted_procrustes(&axes, &weights).0;
    }
    // Final solve on the inliers only.
    for (w, (cam, imu)) in weights.iter_mut().zip(&axes) {
        let inlier = residual_rad(&imu_from_camera, cam, imu) <= config.inlier_threshold_rad;
        *w = if inlier { 1.0 } else { 0.0 };
    }
    let num_inliers = weights.iter().filter(|w| **w > 0.0).count();
    if num_inliers < 2 {
        weights.iter_mut().for_each(|w| *w = 1.0);
    }
    let (solution, singular_values) = weighted_procrustes(&axes, &weights);
    imu_from_camera = solution;
    let ratio = singular_values[1] / singular_values[0].max(f64::MIN_POSITIVE);
    if ratio < config.min_singular_ratio {
        return Err(ImuError::Degenerate(format!(
            "camera-IMU rotation: all rotation axes are parallel (singular value ratio {ratio:.2e})"
        )));
    }
    let residuals: Vec<f64> = axes
        .iter()
        .map(|(cam, imu)| residual_rad(&imu_from_camera, cam, imu))
        .collect();
    let inlier_sq: Vec<f64> = residuals
        .iter()
        .filter(|r| **r <= config.inlier_threshold_rad)
        .map(|r| r * r)
        .collect();
    let report = CameraImuRotationReport {
        num_pairs: pairs.len(),
        num_used: axes.len(),
        num_inliers: inlier_sq.len(),
        rms_residual_rad: (inlier_sq.iter().sum::<f64>() / inlier_sq.len().max(1) as f64).sqrt(),
        max_residual_rad: residuals.iter().copied().fold(0.0, f64::max),
        singular_values,
        axis_spread_ratio: ratio,
    };
    Ok((imu_from_camera, report))
}

/// `imu_from_camera` from pairs that all turn about one axis (where
/// [`camera_imu_rotation_with`] reports them degenerate), for a device whose
/// camera and IMU axes are aligned up to a quarter-turn permutation, as a
/// phone's are (a TrueDepth camera's and Core Motion's frames differ by a
/// multiple of 90 degrees about each axis, within a fraction of a degree of
/// mounting error). The pairs give the sweep's axis in both frames; of the
/// rotations that map the one onto the other, the one closest to an
/// axis-aligned rotation is returned. What the rotation about the sweep's
/// axis really is the pairs cannot say: its error is the mounting error
/// about that axis.
///
/// Errors: fewer than 2 usable pairs; the sweep's axis in the two frames
/// further than `max_misalignment_rad` from every axis-aligned rotation.
pub fn camera_imu_rotation_axis_aligned(
    pairs: &[(So3, So3)],
    config: &CameraImuRotationConfig,
    max_misalignment_rad: f64,
) -> Result<So3, ImuError> {
    let axes = rotation_vectors(pairs, config.min_rotation_rad)?;
    // The sweep's axis in each frame: the rotation vectors summed with the
    // sign of the first (a sweep that turns back flips them).
    let reference = axes[0].0.1;
    let (mut camera_axis, mut imu_axis) = (Vec3::zeros(), Vec3::zeros());
    for ((_, cam), (_, imu)) in &axes {
        let sign = if cam.dot(&reference) < 0.0 { -1.0 } else { 1.0 };
        camera_axis += cam * sign;
        imu_axis += imu * sign;
    }
    let (Some(a_c), Some(a_i)) = (
        camera_axis.try_normalize(1e-12),
        imu_axis.try_normalize(1e-12),
    ) else {
        return Err(ImuError::Degenerate(
            "camera-IMU rotation: the pairs' rotations cancel".into(),
        ));
    };
    // The rotations Y with Y a_c = a_i: Exp(ψ a_i) · Y0, Y0 the shortest
    // turn from a_c to a_i.
    let y0 = shortest_turn(&a_c, &a_i).matrix();
    let k = f2e_geom::lie::hat(&a_i);
    let k2 = k * k;
    // Of each axis-aligned mounting P, the member of the family closest to
    // it: tr(Pᵀ Exp(ψK) Y0) = tr(N) + tr(K²N) + sin ψ tr(KN) − cos ψ tr(K²N)
    // with N = Y0 Pᵀ (Rodrigues), largest at ψ = atan2(tr KN, −tr K²N).
    let (angle, y) = axis_aligned_rotations()
        .into_iter()
        .map(|p| {
            let n = y0 * p.transpose();
            let psi = (k * n).trace().atan2(-(k2 * n).trace());
            let y = (Mat3::identity() + k * psi.sin() + k2 * (1.0 - psi.cos())) * y0;
            let cos = ((p.transpose() * y).trace() - 1.0) * 0.5;
            (cos.clamp(-1.0, 1.0).acos(), y)
        })
        .fold(
            (f64::INFINITY, y0),
            |best, c| if c.0 < best.0 { c } else { best },
        );
    if angle <= max_misalignment_rad {
        Ok(So3::from_matrix_orthonormalized(&y))
    } else {
        Err(ImuError::Degenerate(format!(
            "camera-IMU rotation: the sweep's axis maps {:.1} deg away from any axis-aligned mounting",
            angle.to_degrees()
        )))
    }
}

/// The shortest rotation taking unit `a` onto unit `b`.
fn shortest_turn(a: &Vec3, b: &Vec3) -> So3 {
    let axis = a.cross(b);
    let (s, c) = (axis.norm(), a.dot(b));
    if s < 1e-12 {
        if c > 0.0 {
            return So3::exp(&Vec3::zeros());
        }
        // Opposite: half a turn about any axis perpendicular to a.
        let helper = if a.x.abs() < 0.9 {
            Vec3::x()
        } else {
            Vec3::y()
        };
        let perp = a.cross(&helper).normalize();
        return So3::exp(&(perp * std::f64::consts::PI));
    }
    So3::exp(&(axis / s * s.atan2(c)))
}

/// The 24 rotations whose matrices are signed permutations.
fn axis_aligned_rotations() -> Vec<Mat3> {
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut out = Vec::with_capacity(24);
    for perm in perms {
        for signs in 0..8u8 {
            let mut m = Mat3::zeros();
            for (row, &col) in perm.iter().enumerate() {
                m[(row, col)] = if signs & (1 << row) != 0 { -1.0 } else { 1.0 };
            }
            if m.determinant() > 0.0 {
                out.push(m);
            }
        }
    }
    out
}

/// The pairs as (camera, imu) rotations plus their rotation vectors, skipping
/// near-identity pairs; at least 2 must remain.
fn rotation_vectors(
    pairs: &[(So3, So3)],
    min_rotation_rad: f64,
) -> Result<Vec<AxisPair>, ImuError> {
    let mut out = Vec::with_capacity(pairs.len());
    for (cam, imu) in pairs {
        let (a, b) = (cam.log(), imu.log());
        if !a.iter().chain(b.iter()).all(|x| x.is_finite()) {
            return Err(ImuError::NonFinite("camera-IMU rotation pair"));
        }
        if a.norm().max(b.norm()) >= min_rotation_rad {
            out.push(((*cam, a), (*imu, b)));
        }
    }
    if out.len() < 2 {
        return Err(ImuError::TooFew {
            what: "camera-IMU rotation pairs with non-zero rotation",
            needed: 2,
            got: out.len(),
        });
    }
    Ok(out)
}

/// `angle(R_imu⁻¹ · X R_cam Xᵀ)`.
fn residual_rad(imu_from_camera: &So3, cam: &(So3, Vec3), imu: &(So3, Vec3)) -> f64 {
    (imu.0.inverse() * *imu_from_camera * cam.0 * imu_from_camera.inverse()).angle()
}

/// Kabsch: `argmin_X Σ w |α − X β|²` with `β = log R_cam`, `α = log R_imu`;
/// returns `X` and the singular values of `Σ w β αᵀ`.
fn weighted_procrustes(axes: &[AxisPair], weights: &[f64]) -> (So3, [f64; 3]) {
    let mut h = Mat3::zeros();
    for (w, ((_, beta), (_, alpha))) in weights.iter().zip(axes) {
        h += beta * alpha.transpose() * *w;
    }
    let (x, s) = f2e_geom::alignment::kabsch_rotation(&h);
    (x, s)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Pairs turning about `axis` (camera frame) through several angles,
    /// seen by an IMU mounted at `imu_from_camera`.
    fn one_axis_pairs(imu_from_camera: &So3, axis: &Vec3) -> Vec<(So3, So3)> {
        (1..20)
            .map(|k| {
                let cam = So3::exp(&(axis.normalize() * (0.01 * k as f64)));
                (cam, *imu_from_camera * cam * imu_from_camera.inverse())
            })
            .collect()
    }

    #[test]
    fn the_24_axis_aligned_rotations_are_distinct_rotations() {
        let all = axis_aligned_rotations();
        assert_eq!(all.len(), 24);
        for (i, a) in all.iter().enumerate() {
            assert!((a * a.transpose() - Mat3::identity()).norm() < 1e-12);
            assert!(all[..i].iter().all(|b| (a - b).norm() > 0.5));
        }
    }

    #[test]
    fn a_one_axis_sweep_is_resolved_to_the_nearest_axis_aligned_mounting() {
        // A quarter turn about z (camera x -> IMU y) with 0.6 deg of mounting
        // error, swept about (nearly) the camera's x axis.
        let quarter = So3::exp(&Vec3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
        let error = Vec3::new(0.006, -0.004, 0.003);
        let truth = quarter * So3::exp(&error);
        let axis = Vec3::new(1.0, 0.02, -0.01);
        let pairs = one_axis_pairs(&truth, &axis);
        assert!(matches!(
            camera_imu_rotation(&pairs),
            Err(ImuError::Degenerate(_))
        ));
        let y = camera_imu_rotation_axis_aligned(&pairs, &Default::default(), 0.1).unwrap();
        // The sweep's axis maps exactly; about it, the answer is the
        // axis-aligned mounting's (off by at most the mounting error).
        let a = axis.normalize();
        assert!((y * a - truth * a).norm() < 1e-9);
        assert!((truth.inverse() * y).angle() <= error.norm() + 1e-9);
        assert!((quarter.inverse() * y).angle() <= error.norm() + 1e-9);
        // A sweep turning back and forth gives the same answer.
        let mut back_and_forth = pairs.clone();
        back_and_forth.extend(pairs.iter().map(|(c, i)| (c.inverse(), i.inverse())));
        let z =
            camera_imu_rotation_axis_aligned(&back_and_forth, &Default::default(), 0.1).unwrap();
        assert!((z.inverse() * y).angle() < 1e-9);
        // The sweep's axis mapped 29 degrees from any axis-aligned mounting
        // would map it: refused.
        let odd = So3::exp(&Vec3::new(0.0, 0.0, 0.5)) * quarter;
        let pairs = one_axis_pairs(&odd, &Vec3::new(0.0, 1.0, 0.0));
        assert!(camera_imu_rotation_axis_aligned(&pairs, &Default::default(), 0.1).is_err());
        // Too few pairs.
        assert!(camera_imu_rotation_axis_aligned(&pairs[..1], &Default::default(), 0.1).is_err());
    }
}
