//! The in-memory form of one recording, in SI units and our frames.
//!
//! Readers convert every accepted on-disk variant into these types; writers
//! convert them back to the canonical layout. Conventions:
//! * timestamps are `i64` nanoseconds on the frames' clock;
//! * IMU acceleration is **specific force** in m/s² in the device (IMU) frame
//!   (CoreMotion's reading in g, negated and scaled by the reader);
//! * the camera of a frame is scaled to that frame's depth map;
//! * invalid depth is stored as `NaN` whatever the file used (0, NaN, inf).

use f2e_geom::{PinholeCamera, Vec3};

/// Which ear.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Side {
    /// Left ear (`L`).
    Left,
    /// Right ear (`R`).
    Right,
}

/// How the phone was moved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Capture {
    /// Held by the Niryo Ned arm (`R`); the recording has `joints.txt`.
    Robot,
    /// Free hand (`H`).
    Hand,
}

/// The parts of a folder name `{label}_{side}_{capture}[_F]`.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RecordingName {
    /// Subject pseudonym (no `_`).
    pub label: String,
    /// Which ear.
    pub side: Side,
    /// Robot or free hand.
    pub capture: Capture,
    /// Whether the feature card was used (`_F`).
    pub feature_card: bool,
}

/// A depth map in metres (z-depth), row-major, row 0 at the top. Invalid
/// pixels are `NaN`.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthMap {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` depths, metres.
    pub depth_m: Vec<f32>,
}

impl DepthMap {
    /// The depth at (`col`, `row`), `None` if invalid or outside.
    pub fn get(&self, col: u32, row: u32) -> Option<f32> {
        if col >= self.width || row >= self.height {
            return None;
        }
        let d = self.depth_m[(row * self.width + col) as usize];
        (d.is_finite() && d > 0.0).then_some(d)
    }
}

/// An 8-bit RGB image, row-major, 3 bytes per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 3` bytes.
    pub rgb: Vec<u8>,
}

/// One RGB-D frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// The `n` of the file names (`depth_{n}.data`).
    pub index: u32,
    /// Capture time, nanoseconds on the frames' clock.
    pub timestamp_ns: i64,
    /// Intrinsics scaled to the depth map.
    pub camera: PinholeCamera,
    /// The depth map.
    pub depth: DepthMap,
    /// The colour image, if it was read (it may be larger than the depth map
    /// by an integer factor).
    pub image: Option<RgbImage>,
}

impl Frame {
    /// The colour image as `(interleaved RGB bytes, width, height)`, the
    /// form the TSDF and depth-to-cloud take.
    pub fn rgb_view(&self) -> Option<(&[u8], u32, u32)> {
        self.image
            .as_ref()
            .map(|im| (im.rgb.as_slice(), im.width, im.height))
    }
}

/// One IMU row, converted to SI units in the device (IMU) frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Sample time, nanoseconds on the frames' clock.
    pub timestamp_ns: i64,
    /// Specific force (what an accelerometer model expects; +9.81 m/s² up at
    /// rest), m/s².
    pub accel_mps2: Vec3,
    /// Angular rate, rad/s.
    pub gyro_radps: Vec3,
    /// Magnetic field, microtesla.
    pub magnetic_ut: Vec3,
    /// CoreMotion attitude quaternion `[x, y, z, w]` (reference frame to device).
    pub attitude_xyzw: [f64; 4],
    /// CoreMotion user acceleration (gravity removed), converted like
    /// `accel_mps2` (negated, m/s²).
    pub user_accel_mps2: Vec3,
}

/// One line of `joints.txt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointSample {
    /// Time, nanoseconds on the arm controller's clock as read (the reader
    /// converts the unit but cannot know the arm's clock offset).
    pub timestamp_ns: i64,
    /// Joints 1..6 of the Ned, radians.
    pub joints_rad: [f64; 6],
}

/// What `meta.json` says, plus what the reader inferred.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordingMeta {
    /// The whole `meta.json` object as read (unknown keys kept), or `Null`.
    pub raw: serde_json::Value,
    /// Device name, if given.
    pub device: Option<String>,
    /// `imu_from_camera` extrinsic as a 4x4 row-major matrix, if given.
    pub imu_from_camera: Option<[[f64; 4]; 4]>,
    /// `flange_from_camera` extrinsic as a 4x4 row-major matrix, if given.
    pub flange_from_camera: Option<[[f64; 4]; 4]>,
    /// Robot model (`niryo-ned`, `niryo-ned2`), if given.
    pub robot: Option<String>,
    /// Whether the capture server marked the recording as cut off.
    pub incomplete: bool,
    /// The frames were rectified as they were read, with the lens
    /// distortion `raw` gives: `raw`'s lookup tables no longer describe them
    /// (and [`crate::write_recording`] leaves them out).
    pub rectified: bool,
    /// What `meta.json` says of the phone's depth filtering
    /// (`depth.filtered`, or Apple's `isDepthDataFiltered`), if anything.
    pub depth_filtered: Option<bool>,
}

/// One scan: frames ordered by timestamp, IMU samples ordered by timestamp,
/// joint samples if the arm held the phone.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    /// The parsed folder name, if it follows the dataset convention.
    pub name: Option<RecordingName>,
    /// RGB-D frames, ordered by timestamp.
    pub frames: Vec<Frame>,
    /// IMU samples, ordered by timestamp.
    pub imu: Vec<ImuSample>,
    /// Joint samples (robot recordings only).
    pub joints: Option<Vec<JointSample>>,
    /// `meta.json` and inferred facts.
    pub meta: RecordingMeta,
    /// Non-fatal problems met while reading (skipped frames, inferred units).
    pub warnings: Vec<String>,
}
