//! The two-part casting mould (being written).

use f2e_geom::TriangleMesh;

use crate::error::EarplugError;

/// Mould settings. All lengths in metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MouldConfig {
    /// Wall between the cavity and the outside of the block.
    pub wall_m: f64,
}

impl Default for MouldConfig {
    fn default() -> Self {
        Self { wall_m: 2.5e-3 }
    }
}

/// The mould halves.
#[derive(Clone, Debug)]
pub struct MouldResult {
    /// Half A.
    pub half_a: TriangleMesh,
}

/// Builds the mould around `plug`.
pub fn build_mould(
    _plug: &TriangleMesh,
    _config: &MouldConfig,
) -> Result<MouldResult, EarplugError> {
    Err(EarplugError::InvalidConfig(
        "mould not implemented yet".into(),
    ))
}
