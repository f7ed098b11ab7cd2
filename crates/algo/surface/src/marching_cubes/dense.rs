//! Marching cubes on a dense SDF grid (the earplug solid, analytic tests).

use super::polygonise::{CubeRules, MAX_KEY_COORD, SampleGrid, merge_fragments, polygonise};
use crate::error::SurfaceError;
use f2e_geom::{TriangleMesh, Vec3};
use rayon::prelude::*;

/// Cube layers per parallel task.
const SLAB_CUBES: usize = 8;

/// Extracts the `iso` level set of a dense grid of samples.
///
/// `values[x + nx * (y + ny * z)]` is the sample at `origin + voxel_size_m *
/// (x, y, z)`; inside is below `iso` (negative for an SDF). NaN samples mean
/// "unknown" and the cubes touching them are skipped. The triangles are CCW
/// seen from outside (outward normals) and share their vertices; the mesh is
/// watertight and edge-manifold for an iso-surface that is closed inside the
/// grid (pad the border with positive values to close it).
pub fn marching_cubes_dense(
    values: &[f32],
    dims: [usize; 3],
    origin: Vec3,
    voxel_size_m: f64,
    iso: f32,
) -> Result<TriangleMesh, SurfaceError> {
    let expected = dims[0]
        .checked_mul(dims[1])
        .and_then(|v| v.checked_mul(dims[2]))
        .ok_or_else(|| SurfaceError::OutOfRange(format!("grid dims {dims:?} overflow")))?;
    if values.len() != expected {
        return Err(SurfaceError::LengthMismatch {
            what: "SDF grid values",
            got: values.len(),
            expected,
        });
    }
    if dims.iter().any(|&d| d < 2) {
        return Err(SurfaceError::NotEnoughInput(format!(
            "SDF grid {dims:?} needs at least 2 samples per axis"
        )));
    }
    if dims.iter().any(|&d| d as i64 > MAX_KEY_COORD) {
        return Err(SurfaceError::OutOfRange(format!(
            "SDF grid {dims:?} exceeds {MAX_KEY_COORD} samples per axis"
        )));
    }
    if !origin.iter().all(|v| v.is_finite()) {
        return Err(SurfaceError::NonFinite("SDF grid origin"));
    }
    if !(voxel_size_m.is_finite() && voxel_size_m > 0.0) {
        return Err(SurfaceError::InvalidConfig(format!(
            "voxel_size_m must be positive, got {voxel_size_m}"
        )));
    }
    if !iso.is_finite() {
        return Err(SurfaceError::NonFinite("iso value"));
    }
    let grid = SampleGrid {
        dims,
        values,
        colors: None,
        offset: [0; 3],
    };
    let rules = CubeRules {
        iso,
        max_crossing_abs: f32::INFINITY,
    };
    let cubes_z = dims[2] - 1;
    let fragments: Vec<_> = (0..cubes_z.div_ceil(SLAB_CUBES))
        .into_par_iter()
        .map(|s| {
            let z0 = s * SLAB_CUBES;
            let z1 = (z0 + SLAB_CUBES).min(cubes_z);
            polygonise(&grid, [0, 0, z0], [dims[0] - 1, dims[1] - 1, z1], rules)
        })
        .collect();
    Ok(merge_fragments(fragments, origin, voxel_size_m, false))
}

#[cfg(test)]
mod tests;
