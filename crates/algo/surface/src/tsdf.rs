//! Truncated signed distance fusion (Curless & Levoy 1996; KinectFusion) in
//! sparse voxel blocks: only blocks in the truncation band around observed
//! surfaces exist, so 0.25 mm voxels cost memory only near the ear.
//!
//! [`TsdfConfig`] holds the settings, [`TsdfVolume`] the blocks;
//! `integrate.rs` adds depth frames and `extract_mesh.rs` runs marching cubes
//! over the blocks.

mod config;
mod extract_mesh;
mod integrate;
mod volume;

pub use config::{TsdfConfig, TsdfDerived};
pub use volume::TsdfVolume;

#[cfg(test)]
mod tests;
