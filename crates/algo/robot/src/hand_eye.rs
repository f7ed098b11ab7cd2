//! Hand-eye calibration `A X = X B` in closed form (Park & Martin 1994).
//!
//! With `A_k = flange_i_from_flange_j` (from the arm) and `B_k =
//! camera_i_from_camera_j` (from registration), `X = flange_from_camera`
//! satisfies `A X = X B`. Rotation: `log R_A = R_X log R_B`, solved for all
//! motions at once as an orthogonal Procrustes (Kabsch) problem. Translation:
//! `(R_A − I) t_X = R_X t_B − t_A`, stacked and solved by linear least squares.

use crate::RobotError;
use f2e_geom::{Mat3, Se3, So3, Vec3};

/// Settings of [`hand_eye_ax_xb_with`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HandEyeConfig {
    /// Motions whose arm and camera rotations are both below this are left out
    /// of the rotation solve, rad.
    pub min_rotation_rad: f64,
    /// Error out as degenerate when the second singular value of the axis
    /// correlation matrix is below this fraction of the first (parallel axes).
    pub min_singular_ratio: f64,
}

impl Default for HandEyeConfig {
    fn default() -> Self {
        Self {
            min_rotation_rad: 1e-3,
            min_singular_ratio: 1e-3,
        }
    }
}

/// What [`hand_eye_ax_xb`] found.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HandEyeResult {
    /// The estimate `X = flange_from_camera`.
    pub flange_from_camera: Se3,
    /// Motions given.
    pub num_motions: usize,
    /// Motions used for the rotation (enough rotation).
    pub num_rotation_motions: usize,
    /// RMS over motions of `angle((A X)⁻¹ X B)`, rad.
    pub rotation_rms_rad: f64,
    /// RMS over motions of the translation of `(A X)⁻¹ X B`, m.
    pub translation_rms_m: f64,
    /// Singular values of the axis correlation matrix (descending); the second
    /// over the first near 0 means nearly parallel axes.
    pub rotation_singular_values: [f64; 3],
    /// Condition number of the translation normal equations `Σ (R_A − I)ᵀ(R_A − I)`.
    pub translation_condition: f64,
}

/// [`hand_eye_ax_xb_with`] with the default config.
pub fn hand_eye_ax_xb(motions: &[(Se3, Se3)]) -> Result<HandEyeResult, RobotError> {
    hand_eye_ax_xb_with(motions, &HandEyeConfig::default())
}

/// Solves `A X = X B` for `X = flange_from_camera` from motions
/// `(A = flange_i_from_flange_j, B = camera_i_from_camera_j)`.
///
/// Errors: fewer than 2 motions with rotation; rotation axes all parallel
/// (the translation along them is unobservable); non-finite input.
pub fn hand_eye_ax_xb_with(
    motions: &[(Se3, Se3)],
    config: &HandEyeConfig,
) -> Result<HandEyeResult, RobotError> {
    if motions
        .iter()
        .any(|(a, b)| !a.is_finite() || !b.is_finite())
    {
        return Err(RobotError::NonFinite("hand-eye motion"));
    }
    let (rotation, singular_values, used) = solve_rotation(motions, config)?;
    let (translation, condition) = solve_translation(motions, &rotation)?;
    let flange_from_camera = Se3::new(rotation, translation);
    let (mut sum_rot, mut sum_trans) = (0.0, 0.0);
    for (a, b) in motions {
        let err = (*a * flange_from_camera).inverse() * (flange_from_camera * *b);
        sum_rot += err.rotation.angle().powi(2);
        sum_trans += err.translation.norm_squared();
    }
    let n = motions.len() as f64;
    Ok(HandEyeResult {
        flange_from_camera,
        num_motions: motions.len(),
        num_rotation_motions: used,
        rotation_rms_rad: (sum_rot / n).sqrt(),
        translation_rms_m: (sum_trans / n).sqrt(),
        rotation_singular_values: singular_values,
        translation_condition: condition,
    })
}

/// `R_X` by Kabsch on the rotation vectors: maximise `Σ αᵀ R_X β`.
fn solve_rotation(
    motions: &[(Se3, Se3)],
    config: &HandEyeConfig,
) -> Result<(So3, [f64; 3], usize), RobotError> {
    let mut h = Mat3::zeros();
    let mut used = 0;
    for (a, b) in motions {
        let (alpha, beta) = (a.rotation.log(), b.rotation.log());
        if alpha.norm().max(beta.norm()) >= config.min_rotation_rad {
            h += beta * alpha.transpose();
            used += 1;
        }
    }
    if used < 2 {
        return Err(RobotError::TooFew {
            what: "hand-eye motions with rotation",
            needed: 2,
            got: used,
        });
    }
    let (rotation, s) = f2e_geom::alignment::kabsch_rotation(&h);
    let ratio = s[1] / s[0].max(f64::MIN_POSITIVE);
    if ratio < config.min_singular_ratio {
        return Err(RobotError::Degenerate(format!(
            "hand-eye: all rotation axes are parallel (singular value ratio {ratio:.2e}); \
             rotate about at least two different axes"
        )));
    }
    Ok((rotation, s, used))
}

/// `t_X` from the stacked `(R_A − I) t_X = R_X t_B − t_A`, plus the condition
/// number of the normal matrix.
fn solve_translation(motions: &[(Se3, Se3)], rotation: &So3) -> Result<(Vec3, f64), RobotError> {
    let mut normal = Mat3::zeros();
    let mut rhs = Vec3::zeros();
    for (a, b) in motions {
        let c = a.rotation.matrix() - Mat3::identity();
        let d = *rotation * b.translation - a.translation;
        normal += c.transpose() * c;
        rhs += c.transpose() * d;
    }
    let svd = normal.svd(true, true);
    let s_max = svd.singular_values.max();
    let s_min = svd.singular_values.min();
    if s_min <= 1e-12 * s_max.max(1e-300) {
        return Err(RobotError::Degenerate(
            "hand-eye: translation unobservable (rotation axes parallel)".into(),
        ));
    }
    let t = svd
        .solve(&rhs, 0.0)
        .map_err(|e| RobotError::Degenerate(format!("hand-eye translation: {e}")))?;
    Ok((t, s_max / s_min))
}
