//! TSDF settings and the values derived from them.

use crate::error::SurfaceError;

/// TSDF fusion settings. All lengths in metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TsdfConfig {
    /// Voxel edge length. Ear detail needs 0.25–0.5 mm.
    pub voxel_size_m: f64,
    /// Half-width of the truncation band; `None` derives it from the voxel
    /// size (see [`TsdfConfig::derived`]). It must exceed the depth noise.
    pub truncation_m: Option<f64>,
    /// Depth readings nearer than this are ignored.
    pub min_depth_m: f64,
    /// Depth readings beyond this are ignored.
    pub max_depth_m: f64,
    /// Weight a reading at this depth gets (before the angle factor); the
    /// weight falls as `(reference / z)^2`, i.e. inversely with the σ_z ∝ z²
    /// depth noise of the TrueDepth sensor, taken to one power.
    pub weight_reference_depth_m: f64,
    /// Readings whose surface normal makes an angle with the viewing ray whose
    /// cosine is below this are dropped (grazing views are the noisiest).
    pub min_view_cosine: f64,
    /// Multiply each reading's weight by the cosine of its viewing angle.
    pub weight_by_view_angle: bool,
    /// A voxel's accumulated weight stops growing here (a cap keeps the
    /// running average responsive; `f32::MAX` disables it).
    pub max_weight: f32,
    /// Voxels with less accumulated weight are treated as unobserved when the
    /// mesh is extracted (removes single-glimpse noise).
    pub min_extract_weight: f32,
    /// Fuse the RGB image into voxel colours when one is given.
    pub integrate_color: bool,
    /// Occlusion guard of free-space carving, pixels. A voxel in front of
    /// its reading (more than the truncation) is carved as free space only
    /// if every valid reading within this many pixels of its projection is
    /// also beyond it. At a depth edge, such as the rim of the ear canal, a
    /// voxel just inside the skin can project onto a pixel that sees past
    /// the rim; without the guard it is carved and the canal comes out
    /// wider than the skin. 0 disables the guard (Open3D's behaviour).
    /// Default 1: on five simulated recordings (robot and hand, with and
    /// without the card) it lowered the earplug's deepest penetration of the
    /// true skin in four (e.g. 1.42 to 0.94 mm on S08 L) at the cost of
    /// 0-11 % ear Chamfer (still about half the 0.15 mm target); 2 carves
    /// too little to clean flying pixels and penetrated deeper again.
    pub carve_guard_px: u32,
}

impl Default for TsdfConfig {
    fn default() -> Self {
        Self {
            voxel_size_m: 0.0005,
            truncation_m: None,
            min_depth_m: 0.1,
            max_depth_m: 0.6,
            weight_reference_depth_m: 0.25,
            min_view_cosine: 0.15,
            weight_by_view_angle: true,
            max_weight: 1.0e4,
            min_extract_weight: 0.5,
            integrate_color: true,
            carve_guard_px: 1,
        }
    }
}

/// Values computed from a [`TsdfConfig`] in exactly one place.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TsdfDerived {
    /// The truncation band half-width in use, m.
    pub truncation_m: f64,
    /// Edge length of one voxel block, m.
    pub block_size_m: f64,
}

/// Voxels per block edge.
pub(crate) const BLOCK_EDGE: usize = 8;
/// Voxels per block.
pub(crate) const BLOCK_VOXELS: usize = BLOCK_EDGE * BLOCK_EDGE * BLOCK_EDGE;
/// Derived truncation in voxels when `truncation_m` is `None`. Three, not
/// four: a wider band lets rays that pass the canal's rim into the canal
/// carve its walls, so the fused canal comes out wider than the skin (at
/// 0.5 mm voxels, true poses, the demo scan: canal vertices more than
/// 0.5 mm inside the true skin 9.4 % with four voxels, 6.5 % with three;
/// ear Chamfer 0.117 -> 0.101 mm there and 0.077 -> 0.072 mm on S08_L_R).
const DEFAULT_TRUNCATION_VOXELS: f64 = 3.0;
/// The derived truncation never drops below this (3σ of the depth noise at
/// 0.3 m for σ_z = 0.0055 z²).
const MIN_DERIVED_TRUNCATION_M: f64 = 0.0015;

impl TsdfConfig {
    /// Checks every field and returns the derived values.
    pub fn derived(&self) -> Result<TsdfDerived, SurfaceError> {
        let bad = |msg: String| Err(SurfaceError::InvalidConfig(msg));
        if !(self.voxel_size_m.is_finite() && self.voxel_size_m > 0.0) {
            return bad(format!(
                "voxel_size_m must be positive, got {}",
                self.voxel_size_m
            ));
        }
        let truncation_m = self.truncation_m.unwrap_or_else(|| {
            (DEFAULT_TRUNCATION_VOXELS * self.voxel_size_m).max(MIN_DERIVED_TRUNCATION_M)
        });
        if !(truncation_m.is_finite() && truncation_m >= 2.0 * self.voxel_size_m) {
            return bad(format!(
                "truncation_m ({truncation_m}) must be at least two voxels ({})",
                2.0 * self.voxel_size_m
            ));
        }
        if !(self.min_depth_m.is_finite()
            && self.max_depth_m.is_finite()
            && self.min_depth_m >= 0.0
            && self.min_depth_m < self.max_depth_m)
        {
            return bad(format!(
                "need 0 <= min_depth_m < max_depth_m, got {} and {}",
                self.min_depth_m, self.max_depth_m
            ));
        }
        if !(self.weight_reference_depth_m.is_finite() && self.weight_reference_depth_m > 0.0) {
            return bad(format!(
                "weight_reference_depth_m must be positive, got {}",
                self.weight_reference_depth_m
            ));
        }
        if !(0.0..1.0).contains(&self.min_view_cosine) {
            return bad(format!(
                "min_view_cosine must be in [0, 1), got {}",
                self.min_view_cosine
            ));
        }
        if !(self.max_weight > 0.0 && self.min_extract_weight >= 0.0) {
            return bad(format!(
                "max_weight must be positive and min_extract_weight non-negative, got {} and {}",
                self.max_weight, self.min_extract_weight
            ));
        }
        if self.carve_guard_px > 16 {
            return bad(format!(
                "carve_guard_px must be at most 16, got {}",
                self.carve_guard_px
            ));
        }
        Ok(TsdfDerived {
            truncation_m,
            block_size_m: BLOCK_EDGE as f64 * self.voxel_size_m,
        })
    }
}
