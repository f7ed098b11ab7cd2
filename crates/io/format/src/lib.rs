//! # f2e_io: files in and out
//!
//! The Fit2Ear recording layout of `shared/FORMAT.md` (every accepted variant
//! read, the canonical form written) and the mesh, cloud and trajectory
//! formats users open elsewhere (PLY, STL, 3MF, TUM). Everything is converted
//! to SI units and our frames here, at the boundary.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`recording`] | the in-memory recording: frames, IMU samples, joint samples, metadata |
#![deny(missing_docs)]

pub mod recording;

pub use recording::{
    Capture, DepthMap, Frame, ImuSample, JointSample, Recording, RecordingMeta, RecordingName,
    RgbImage, Side,
};
