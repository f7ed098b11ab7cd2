//! The ear model: from a fused scan mesh to a clean, smooth surface of the
//! ear alone (what the paper did by hand in MeshLab and MeshMixer, §4.3).
//!
//! [`ear_model`] runs the named steps in order: crop to the ear ball, remove
//! the feature card (plane + colour), keep the large components, remove
//! spikes, Taubin-smooth (no shrinking), fill small holes.

mod card;
mod config;
mod fill_holes;
mod spikes;
mod taubin;

pub use config::{EarModelConfig, EarModelReport, EarModelResult};
pub use fill_holes::fill_small_holes;
pub use taubin::taubin_smooth;

use crate::ear_region::EarRegion;
use crate::error::SurfaceError;
use crate::topology::{large_components, select_triangles};
use f2e_geom::TriangleMesh;

/// Isolates, cleans, smooths and closes the ear in `mesh` (world frame).
pub fn ear_model(
    mesh: &TriangleMesh,
    region: &EarRegion,
    config: &EarModelConfig,
) -> Result<EarModelResult, SurfaceError> {
    config.validate()?;
    mesh.validate()
        .map_err(|e| SurfaceError::OutOfRange(format!("input mesh: {e}")))?;
    let mut report = EarModelReport {
        input_triangles: mesh.triangles.len(),
        ..EarModelReport::default()
    };
    let cropped = crop_to_ball(
        mesh,
        region,
        config.crop_radius_m.unwrap_or(region.radius_m),
    );
    report.cropped_triangles = cropped.triangles.len();
    let (no_card, card) = if config.remove_card {
        card::remove_card(&cropped, config)
    } else {
        (cropped, None)
    };
    report.card = card;
    let (largest, removed) = large_components(&no_card, |area, diameter, _| {
        area >= config.min_component_area_m2 && diameter >= config.min_component_diameter_m
    });
    report.components_removed = removed;
    let (despiked, spikes) =
        spikes::remove_spikes(&largest, config.spike_factor, config.spike_passes);
    report.spike_vertices_removed = spikes;
    let mut smooth = despiked;
    taubin_smooth(
        &mut smooth,
        config.taubin_iterations,
        config.taubin_lambda,
        config.taubin_mu,
    );
    let (mut filled, filled_count, open_count) =
        fill_small_holes(&smooth, config.max_hole_perimeter_m);
    report.holes_filled = filled_count;
    report.boundary_loops_left = open_count;
    if filled.triangles.is_empty() {
        return Err(SurfaceError::NotEnoughInput(format!(
            "no surface left inside the {:.1} mm ear ball around {:?}",
            1e3 * config.crop_radius_m.unwrap_or(region.radius_m),
            region.center_in_world
        )));
    }
    filled.compute_vertex_normals();
    report.output_triangles = filled.triangles.len();
    report.area_m2 = filled.area_m2();
    Ok(EarModelResult {
        mesh: filled,
        report,
    })
}

/// Triangles with all corners inside the ball.
fn crop_to_ball(mesh: &TriangleMesh, region: &EarRegion, radius_m: f64) -> TriangleMesh {
    let inside: Vec<bool> = mesh
        .vertices
        .iter()
        .map(|p| (p - region.center_in_world).norm() <= radius_m)
        .collect();
    let keep: Vec<bool> = mesh
        .triangles
        .iter()
        .map(|t| t.iter().all(|&v| inside[v as usize]))
        .collect();
    select_triangles(mesh, &keep)
}

#[cfg(test)]
mod tests;
