//! # f2e_earplug: the printable earplug and its casting mould
//!
//! Built in signed-distance grids, so every solid is watertight by
//! construction, and checked with [`f2e_geom::mesh_checks::check_mesh`] before
//! it is returned (a failing solid is an error, never a silent output).
//! Nothing here does I/O.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`anatomy`] | [`detect_anatomy`]: canal entrance and axis, concha bowl, faceplate level of an ear model; [`canal_candidates`]: every track of its canal search |
//! | [`aperture`] | [`aperture::at_aperture`]: the canal entrance moved along the axis to where the wall leaves the canal's cylinder |
//! | [`circle_fit`] | [`circle_fit::fit_circle`]: least-squares circle of a canal cross-section seen on one side |
//! | [`earplug`] | [`build_earplug`] with [`EarplugConfig`] / [`EarplugResult`]: the plug solid (fit allowance, tapered canal tip, vent, pull tab) |
//! | [`mould`] | [`build_mould`] with [`MouldConfig`] / [`MouldResult`]: a two-part casting mould with keys, sprue and vents |
//! | [`mould_core`] | [`MouldCore`]: straight core pins that form the vent bore in the cast |
//! | `mould_insert` | the optional soluble insert: the mould material an undercut traps, out of both halves |
//! | [`opening`] | [`opening::open_solid`]: morphological opening (fins and feather edges thinner than a ball go) |
//! | [`bvh`] | [`TriangleBvh`]: closest point, pseudonormal signed distance and ray hits on a triangle mesh |
//! | `cell_distance` | banded distance to a marching-cubes surface on its own grid (closest-triangle propagation) |
//! | `closest_triangles` | closest triangles carried outward from seed samples over a grid |
//! | [`closest_point_triangle`] | closest point on one triangle and its feature |
//! | [`sdf_grid`] | [`SdfGrid`]: dense sampling, connected-component selection, marching-cubes extraction |
//! | [`sign_repair`] | [`sign_repair::repair_signs`]: majority signs over the far-from-surface components of a distance grid |
//! | [`orientation`] | [`orientation::orient_consistently`]: repairs wrongly wound triangles of the ear model |
//! | [`primitives`] | capsule, cylinder, box and half-space distances |
//! | [`wall_thickness`] | inward ray-cast wall thickness |
//! | [`error`] | [`EarplugError`] |
#![deny(missing_docs)]

pub mod anatomy;
pub mod aperture;
pub mod bvh;
mod cell_distance;
pub mod circle_fit;
pub mod closest_point_triangle;
mod closest_triangles;
pub mod earplug;
mod edge_hash;
pub mod error;
pub mod mould;
pub mod mould_core;
mod mould_insert;
pub mod opening;
pub mod orientation;
pub mod primitives;
pub mod sdf_grid;
pub mod sign_repair;
mod timing;
pub mod wall_thickness;

pub use anatomy::{
    CanalCandidate, CanalSearch, EarAnatomy, EarHint, canal_candidates, detect_anatomy,
};
pub use bvh::TriangleBvh;
pub use earplug::{EarplugConfig, EarplugResult, VentBore, build_earplug, plug_surface};
pub use error::EarplugError;
pub use f2e_geom::mesh_checks::{MeshReport, check_mesh};
pub use mould::{MouldConfig, MouldResult, SolubleInsert, build_mould, build_mould_with_cores};
pub use mould_core::MouldCore;
pub use sdf_grid::SdfGrid;
