//! # f2e_io: files in and out
//!
//! The Fit2Ear recording layout of `shared/FORMAT.md` (every accepted variant
//! read, the canonical form written) and the mesh, cloud and trajectory
//! formats users open elsewhere (PLY, STL, 3MF, OBJ, TUM). Everything is
//! converted to SI units and our frames here, at the boundary. Every error
//! names its file ([`IoError`]); every file is written atomically
//! ([`write_atomic`]).
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`recording`] | the in-memory recording: frames, IMU samples, joint samples, metadata |
//! | [`read_recording`](mod@read_recording) | [`read_recording()`], [`ReadOptions`], [`ReadReport`]: folder to [`Recording`] |
//! | [`recording_writer`] | [`RecordingWriter`] (incremental, byte-exact) and [`write_recording`] |
//! | [`recording_name`] | [`parse_recording_name`], [`list_recordings`] |
//! | [`groundtruth`] | [`GroundTruth`], [`read_groundtruth`], [`write_groundtruth`] |
//! | [`info`] | [`recording_info`]: the summary behind `fit2ear info` |
//! | [`meta`] | `meta.json` and the overrides it gives the reader |
//! | [`depth_file`] | `depth_{n}.data`: size inference, float32/float16, invalid pixels |
//! | [`intrinsics_file`] | `intrinsic_{n}.data`: 36/48 bytes, column/row-major, reference grids |
//! | [`time_unit`] | [`TimeUnit`], int64/float64 slots, unit inference from spacing |
//! | [`imu_file`] | `IMU.data` binary/text, `imu_time.data`, CoreMotion row <-> [`ImuSample`] |
//! | [`joints_file`] | `joints.txt` |
//! | [`text_table`] | rows of numbers in text files |
//! | [`ply`] | PLY meshes and clouds, ASCII and binary |
//! | [`stl`] | binary STL (mm) written, binary/ASCII read and welded |
//! | [`threemf`] | 3MF packages (mm) |
//! | [`obj`] | OBJ meshes (read) |
//! | [`tum`] | TUM trajectories |
//! | [`atomic`] | [`write_atomic`] |
//! | [`error`] | [`IoError`] |
#![deny(missing_docs)]

pub mod atomic;
pub mod depth_file;
mod depth_filtering;
pub mod error;
pub mod groundtruth;
pub mod imu_file;
pub mod info;
pub mod intrinsics_file;
pub mod joints_file;
pub mod meta;
pub mod obj;
pub mod ply;
pub mod read_recording;
pub mod recording;
pub mod recording_name;
pub mod recording_writer;
mod rectification;
pub mod stl;
pub mod text_table;
pub mod threemf;
pub mod time_unit;
pub mod tum;

pub use atomic::write_atomic;
pub use error::IoError;
pub use groundtruth::{GroundTruth, read_groundtruth, write_groundtruth};
pub use imu_file::{STANDARD_GRAVITY_MPS2, imu_row_to_sample, imu_sample_to_row};
pub use info::{RecordingInfo, recording_info};
pub use obj::read_obj;
pub use ply::{read_ply_cloud, read_ply_mesh, write_ply_cloud, write_ply_mesh};
pub use read_recording::{ReadOptions, ReadReport, read_recording, read_recording_with_report};
pub use recording::{
    Capture, DepthMap, Frame, ImuSample, JointSample, Recording, RecordingMeta, RecordingName,
    RgbImage, Side,
};
pub use recording_name::{list_recordings, looks_like_recording, parse_recording_name};
pub use recording_writer::{RecordingWriter, write_recording};
pub use stl::{read_stl, write_stl};
pub use threemf::{read_3mf, write_3mf};
pub use time_unit::TimeUnit;
pub use tum::{read_tum, write_tum};
