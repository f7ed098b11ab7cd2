//! # f2e_geom: the geometry core of fit2ear
//!
//! Everything else in the workspace builds on these types. Nothing here does I/O.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`alignment`] | Kabsch/Umeyama closed-form rotation and rigid alignment (the one copy in the workspace) |
//! | [`lie`] | [`So3`] and [`Se3`] over `f64`: exp/log, hat/vee, adjoint, left/right Jacobians and their inverses, interpolation |
//! | [`camera`] | [`PinholeCamera`]: projection, back-projection, scaling to another resolution |
//! | [`lens_distortion`] | [`LensDistortion`]: Apple's radial lookup-table model (distort, undistort, scale) |
//! | [`rectify`] | [`RectifyMap`]: depth maps and colour images resampled to the pinhole model |
//! | [`point_cloud`] | [`PointCloud`]: points with optional normals and colours |
//! | [`mesh`] | [`TriangleMesh`]: indexed triangles with optional normals and colours |
//! | [`nn`] | nearest-neighbour search behind [`NearestNeighbors`]: [`KdTree`], [`DenseGrid`] (bounded queries on dense clouds), [`LazyKdTree`], [`VoxelHashMap`], [`BruteForce`] (the test oracle) |
//! | [`voxel_downsample`] | Open3D-style voxel-grid averaging |
//! | [`floor`] | [`floor_to_i64`]: a voxel key's `floor() as i64` without a library call |
//! | [`normals`] | PCA normals from k-nearest or hybrid radius neighbourhoods, oriented to a viewpoint |
//! | [`testing`] | numeric-Jacobian checks and small fixture meshes used by every crate's tests |
//!
//! Conventions: SI units (metres, radians, seconds); transforms are named
//! `a_from_b` and map coordinates in frame `b` to frame `a`; points are
//! [`Vec3`] and carry their frame in their name (`p_in_camera`).
#![deny(missing_docs)]

pub mod alignment;
pub mod camera;
pub mod depth_holes;
pub mod error;
pub mod floor;
pub mod lens_distortion;
pub mod lie;
pub mod mesh;
pub mod mesh_checks;
pub mod nn;
pub mod normals;
pub mod point_cloud;
mod radix_sort;
pub mod rectify;
pub mod testing;
pub mod types;
pub mod voxel_downsample;

pub use camera::PinholeCamera;
pub use depth_holes::count_enclosed_holes;
pub use error::GeomError;
pub use floor::floor_to_i64;
pub use lens_distortion::LensDistortion;
pub use lie::{Se3, So3};
pub use mesh::TriangleMesh;
pub use nn::{
    BruteForce, DenseGrid, KdTree, LazyKdTree, NearestNeighbors, Neighbor, VoxelHashMap,
    cmp_neighbors,
};
pub use normals::{
    NormalConfig, estimate_normals, estimate_normals_and_variation,
    estimate_normals_and_variation_indexed, estimate_normals_indexed, orient_normals_towards,
};
pub use point_cloud::PointCloud;
pub use rectify::RectifyMap;
pub use types::{Mat3, Mat4, Mat6, Vec3, Vec6};
pub use voxel_downsample::voxel_downsample;
