//! # f2e_surface: from posed depth frames to a clean ear model
//!
//! The surface half of the Fit2Ear post-processing (paper §4.3), done
//! automatically instead of in MeshLab and MeshMixer. Nothing here does I/O.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`marching_cubes`] | [`marching_cubes_dense`]: crack-free, oriented, shared-vertex marching cubes on SDF grids |
//! | [`tsdf`] | [`TsdfVolume`]: sparse-block TSDF fusion of posed depth frames (weights by depth and viewing angle, colour), mesh extraction |
//! | [`metrics`] | [`surface_metrics`]: accuracy, completeness, Chamfer, p95 and threshold fractions in a ball; [`visible_triangles`]: what the cameras could see |
//! | [`triangle_bvh`] | [`TriangleBvh`]: exact closest point and first ray hit on a mesh |
//! | [`ear_region`] | [`estimate_ear_region`]: the ear ball from where the cameras aim |
//! | [`ear_model`] | [`ear_model`]: crop, card removal, large components, spikes, Taubin smoothing, hole filling |
//! | [`render`] | [`render_views`]: software-rendered shaded views for the docs |
//! | [`error`] | [`SurfaceError`]: invalid input |
#![deny(missing_docs)]

pub mod ear_model;
pub mod ear_region;
pub mod error;
mod fast_hash;
pub mod marching_cubes;
pub mod metrics;
pub mod render;
#[cfg(test)]
mod test_scenes;
pub(crate) mod topology;
pub mod triangle_bvh;
pub mod tsdf;

pub use ear_model::{EarModelConfig, EarModelReport, EarModelResult, ear_model};
pub use ear_region::{EarRegion, estimate_ear_region};
pub use error::SurfaceError;
pub use marching_cubes::marching_cubes_dense;
pub use metrics::{
    SurfaceMetrics, SurfaceMetricsConfig, ThresholdFractions, VisibilityConfig, sample_surface,
    surface_metrics, surface_metrics_with, visible_triangles,
};
pub use render::{RgbBuffer, render_views};
pub use topology::large_components;
pub use triangle_bvh::{ClosestPoint, TriangleBvh};
pub use tsdf::{TsdfConfig, TsdfDerived, TsdfVolume};
