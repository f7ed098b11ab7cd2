//! Ear-model settings and report.

use crate::error::SurfaceError;
use f2e_geom::{TriangleMesh, Vec3};

/// Settings of [`super::ear_model`]. Lengths in metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EarModelConfig {
    /// Radius of the ball kept around the ear centre; `None` uses the
    /// region's radius.
    pub crop_radius_m: Option<f64>,
    /// Look for the feature card (a plane of low-saturation colour) and cut it away.
    pub remove_card: bool,
    /// Vertices within this distance of the card plane belong to the card.
    pub card_plane_tolerance_m: f64,
    /// A plane is the card only if at least this fraction of the cropped
    /// mesh's vertices lie on it with card colours (all vertices on it, when
    /// the mesh has no colours). Default 0.02: the ear ball holds only a rim
    /// of the card (about 5 % of its vertices on the demo).
    pub card_min_vertex_fraction: f64,
    /// Colour saturations in this range look like skin; the printed card
    /// (black grid, white and strongly coloured cells) falls outside it.
    pub card_skin_saturation_range: [f32; 2],
    /// A plane is the card only if at least this fraction of the vertices on
    /// it have card colours. Without vertex colours the plane test alone
    /// decides. Default 0.15: the head skin around the card's ear hole lies in
    /// the card's plane too, so only a quarter of the on-plane vertices in
    /// the ear ball may be card-coloured (27 % on the demo), while a bare
    /// skin plane has almost none.
    pub card_min_color_fraction: f64,
    /// RANSAC iterations of the card-plane search.
    pub card_ransac_iterations: usize,
    /// Seed of the card-plane RANSAC.
    pub seed: u64,
    /// Connected components with less area than this are dropped as debris.
    /// Default 10 mm²: debris is at most a few mm² (2.5 mm² the largest on
    /// the benchmark scans), while the ear comes in a few real pieces, the
    /// smallest a stretch of canal cut off from the concha by a ring the
    /// cameras could not see (55–76 mm²). A fraction of the largest piece is
    /// no measure: that depends on how much head the crop ball holds, and
    /// 10 % of it threw the canal away (Chamfer 0.2 instead of 0.07 mm).
    pub min_component_area_m2: f64,
    /// Connected components whose bounding-box diagonal is shorter than this
    /// are dropped too: debris is small in every direction. Default 4 mm.
    pub min_component_diameter_m: f64,
    /// A vertex is a spike if it is farther than this many mean neighbour
    /// edge lengths from the centroid of its neighbours.
    pub spike_factor: f64,
    /// Passes of spike removal.
    pub spike_passes: usize,
    /// Taubin λ|μ iteration pairs (0 disables smoothing).
    pub taubin_iterations: usize,
    /// Taubin shrinking step λ (0 < λ < 1).
    pub taubin_lambda: f64,
    /// Taubin inflating step μ (μ < -λ).
    pub taubin_mu: f64,
    /// Boundary loops with a perimeter up to this are filled.
    pub max_hole_perimeter_m: f64,
}

impl Default for EarModelConfig {
    fn default() -> Self {
        Self {
            crop_radius_m: None,
            remove_card: true,
            card_plane_tolerance_m: 0.0015,
            card_min_vertex_fraction: 0.02,
            card_skin_saturation_range: [0.2, 0.7],
            card_min_color_fraction: 0.15,
            card_ransac_iterations: 300,
            seed: 0,
            min_component_area_m2: 10e-6,
            min_component_diameter_m: 4e-3,
            spike_factor: 2.5,
            spike_passes: 2,
            taubin_iterations: 5,
            taubin_lambda: 0.5,
            taubin_mu: -0.53,
            max_hole_perimeter_m: 0.012,
        }
    }
}

impl EarModelConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), SurfaceError> {
        let bad = |m: String| Err(SurfaceError::InvalidConfig(m));
        if let Some(r) = self.crop_radius_m
            && !(r.is_finite() && r > 0.0)
        {
            return bad(format!("crop_radius_m must be positive, got {r}"));
        }
        if !(self.card_plane_tolerance_m > 0.0
            && (0.0..=1.0).contains(&self.card_min_vertex_fraction))
        {
            return bad(
                "card_plane_tolerance_m must be positive and card_min_vertex_fraction in [0, 1]"
                    .into(),
            );
        }
        if !(self.taubin_lambda > 0.0
            && self.taubin_lambda < 1.0
            && self.taubin_mu < -self.taubin_lambda)
        {
            return bad(format!(
                "Taubin needs 0 < lambda < 1 and mu < -lambda, got {} and {}",
                self.taubin_lambda, self.taubin_mu
            ));
        }
        if !(self.min_component_area_m2 >= 0.0 && self.min_component_diameter_m >= 0.0) {
            return bad(format!(
                "min_component_area_m2 and min_component_diameter_m must be non-negative, got {} and {}",
                self.min_component_area_m2, self.min_component_diameter_m
            ));
        }
        if !(self.spike_factor > 0.0 && self.max_hole_perimeter_m >= 0.0) {
            return bad(
                "spike_factor must be positive and max_hole_perimeter_m non-negative".into(),
            );
        }
        Ok(())
    }
}

/// The card plane that was found and cut away.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CardPlane {
    /// Unit normal.
    pub normal_in_world: Vec3,
    /// Signed offset: points `p` on the plane satisfy `normal · p = offset_m`.
    pub offset_m: f64,
    /// Vertices removed with it.
    pub vertices_removed: usize,
}

/// What each step of the ear model did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EarModelReport {
    /// Triangles of the input mesh.
    pub input_triangles: usize,
    /// Triangles inside the ear ball.
    pub cropped_triangles: usize,
    /// The card, if one was found.
    pub card: Option<CardPlane>,
    /// Connected components dropped as debris.
    pub components_removed: usize,
    /// Spike vertices removed.
    pub spike_vertices_removed: usize,
    /// Holes filled.
    pub holes_filled: usize,
    /// Boundary loops left open (the crop rim and holes too big to fill).
    pub boundary_loops_left: usize,
    /// Triangles of the ear model.
    pub output_triangles: usize,
    /// Area of the ear model, m².
    pub area_m2: f64,
}

/// The ear model and how it was made.
#[derive(Clone, Debug, PartialEq)]
pub struct EarModelResult {
    /// The ear surface (world frame, outward = towards the cameras).
    pub mesh: TriangleMesh,
    /// Step-by-step report.
    pub report: EarModelReport,
}
