//! [`SimConfig`]: every knob of the simulator, nested by subsystem, with the
//! realistic defaults of `shared/domain-facts.md` written once, in `Default`.

use f2e_io::{Capture, Side};

/// The whole simulator configuration.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Master seed: every random choice (subject shape, noise, wobble) derives from it.
    pub seed: u64,
    /// Subject pseudonym (the `label` of the folder name, no `_`).
    pub subject: String,
    /// Seed of the subject's shape; `None` derives it from `subject`, so both
    /// ears and all captures of one subject share a head.
    pub subject_seed: Option<u64>,
    /// Which ear is scanned.
    pub side: Side,
    /// Robot arm or free hand.
    pub capture: Capture,
    /// Put the printed feature card around the ear.
    pub feature_card: bool,
    /// Number of RGB-D frames (10 Hz).
    pub frames: u32,
    /// Write invalid depth as `0` instead of `NaN`.
    pub invalid_as_zero: bool,
    /// JPEG quality 1..=100.
    pub jpeg_quality: u8,
    /// Ear and head shape.
    pub shape: ShapeConfig,
    /// Depth and colour camera.
    pub camera: CameraConfig,
    /// Depth sensor artefacts.
    pub noise: DepthNoiseConfig,
    /// Camera path.
    pub trajectory: TrajectoryConfig,
    /// Inertial sensor.
    pub imu: ImuConfig,
    /// Robot arm (robot captures only).
    pub robot: RobotConfig,
    /// The subject's head moving during the scan (off by default).
    pub head: HeadMotionConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            subject: "sim01".to_string(),
            subject_seed: None,
            side: Side::Right,
            capture: Capture::Robot,
            feature_card: false,
            frames: 100,
            invalid_as_zero: false,
            jpeg_quality: 90,
            shape: ShapeConfig::default(),
            camera: CameraConfig::default(),
            noise: DepthNoiseConfig::default(),
            trajectory: TrajectoryConfig::default(),
            imu: ImuConfig::default(),
            robot: RobotConfig::default(),
            head: HeadMotionConfig::default(),
        }
    }
}

impl SimConfig {
    /// A robot-arm capture with the defaults and `seed`.
    pub fn robot_default(seed: u64) -> Self {
        Self {
            seed,
            capture: Capture::Robot,
            ..Self::default()
        }
    }

    /// A free-hand capture with the defaults and `seed`.
    pub fn hand_default(seed: u64) -> Self {
        Self {
            seed,
            capture: Capture::Hand,
            ..Self::default()
        }
    }

    /// The recording folder name `{label}_{side}_{capture}[_F]`.
    pub fn folder_name(&self) -> String {
        let side = match self.side {
            Side::Left => "L",
            Side::Right => "R",
        };
        let capture = match self.capture {
            Capture::Robot => "R",
            Capture::Hand => "H",
        };
        let card = if self.feature_card { "_F" } else { "" };
        format!("{}_{side}_{capture}{card}", self.subject)
    }
}

/// How the subject's ear and head vary.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShapeConfig {
    /// Relative spread (1 σ) of the subject's ear dimensions around the adult means.
    pub subject_variation: f64,
    /// Relative spread (1 σ) of the differences between a subject's left and right ear.
    pub left_right_variation: f64,
    /// Mesh edge length in the ear region, m (the ear's detail needs ≈0.25 mm).
    pub ear_edge_m: f64,
    /// Mesh edge length far from the ear, m.
    pub head_edge_m: f64,
}

impl Default for ShapeConfig {
    fn default() -> Self {
        Self {
            subject_variation: 0.07,
            left_right_variation: 0.02,
            ear_edge_m: 0.00028,
            head_edge_m: 0.003,
        }
    }
}

/// The TrueDepth depth stream and the colour image.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Depth map width, pixels (TrueDepth sizes: 640x480, 640x360, 320x240, 320x180, 160x120).
    pub width: u32,
    /// Depth map height, pixels.
    pub height: u32,
    /// Focal length at 640 pixels width, pixels (iPhone 11 Pro: ≈437).
    pub fx_at_640_px: f64,
    /// Principal point offset from the image centre at 640 width, pixels (x, y).
    pub principal_offset_at_640_px: [f64; 2],
    /// The colour image is this integer factor larger than the depth map.
    pub rgb_scale: u32,
    /// Frame rate, Hz.
    pub frame_rate_hz: f64,
    /// Irregular capture: each frame is taken this far (1 σ, Gaussian, clamped
    /// to 0.4 of a frame period) from its nominal time, and stamped with the
    /// time it was really taken, s (0 = a perfectly regular stream).
    pub frame_time_jitter_s: f64,
    /// Probability that a frame is dropped (never written, as a phone under
    /// load skips frames); the survivors are numbered 0, 1, 2, ... without
    /// gaps, so only their timestamps show the drop. The first and last frame
    /// are always kept.
    pub frame_drop_probability: f64,
    /// Radial lens distortion both images carry (Apple's lookup-table model,
    /// centred on the principal point, growing with the squared radius): the
    /// magnification of the rectilinear image at its farthest corner
    /// (negative: barrel). Written to `meta.json` as iOS reports it. Default
    /// 0 (a perfect pinhole); real TrueDepth frames are not rectified.
    /// `simulate_in_memory` returns the frames as captured, distortion and
    /// all; the folder `simulate` writes is rectified by its reader.
    pub lens_distortion_at_corner: f64,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            fx_at_640_px: 437.0,
            principal_offset_at_640_px: [0.6, -0.8],
            rgb_scale: 1,
            frame_rate_hz: 10.0,
            frame_time_jitter_s: 0.0,
            frame_drop_probability: 0.0,
            lens_distortion_at_corner: 0.0,
        }
    }
}

/// TrueDepth depth artefacts (domain-facts §1 and §6).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthNoiseConfig {
    /// Add noise and artefacts at all (false gives exact ray-cast depth).
    pub enabled: bool,
    /// σ_z = k·z², k in 1/m (measured 7.0e-3 on an iPhone 11 Pro).
    pub sigma_z_per_m2: f64,
    /// Fraction of the noise variance in the smooth (spatially correlated) field.
    pub correlated_fraction: f64,
    /// Standard deviation of the Gaussian kernel that smooths the correlated
    /// field, pixels at 640 width (3.3 gives correlation 0.91 at 1 px, 0.65 at 4 px).
    pub correlation_kernel_sigma_px: f64,
    /// Round depth to float16 as the `hdep` stream does.
    pub quantize_float16: bool,
    /// Closest valid depth, m.
    pub min_range_m: f64,
    /// Farthest valid depth, m.
    pub max_range_m: f64,
    /// Incidence angle (ray vs normal) where grazing dropouts start, degrees.
    pub grazing_start_deg: f64,
    /// Incidence angle beyond which every pixel drops out, degrees.
    pub grazing_full_deg: f64,
    /// Depth jump to a 4-neighbour that marks a depth edge, m (plus 2 % of z).
    pub edge_jump_m: f64,
    /// Probability that a depth-edge pixel is dropped.
    pub edge_dropout_probability: f64,
    /// Probability that a depth-edge pixel becomes a flying pixel (between the two surfaces).
    pub flying_pixel_probability: f64,
    /// Probability of a random isolated dropout anywhere.
    pub random_dropout_probability: f64,
    /// Simulate the projector's parallax shadow.
    pub projector_shadows: bool,
    /// Projector position in the camera frame, m (the dot projector sits beside the IR camera).
    pub projector_in_camera_m: [f64; 3],
    /// Depth scale drift over the whole sequence (0.001 = 0.1 % of z at the end); UNVERIFIED, off by default.
    pub scale_drift_per_sequence: f64,
    /// Standard deviation of the colour sensor noise, in 8-bit levels.
    pub rgb_noise_levels: f64,
    /// iOS depth filtering (`[noise.filter]`), off by default as in Apple's
    /// streaming sample.
    pub filter: DepthFilterConfig,
    /// Hair above and behind the ear (`[noise.hair]`, UNVERIFIED), off by
    /// default.
    pub hair: crate::hair::HairConfig,
}

/// What iOS does to TrueDepth depth when `AVCaptureDepthDataOutput
/// .isFilteringEnabled` is on (its default): holes filled and depth smoothed
/// spatially and over time, guided by the colour image (Apple's
/// `AVDepthData.isDepthDataFiltered` doc). Apple does not publish the
/// filter; this model of it is **UNVERIFIED**: an edge-preserving
/// colour-guided smoothing, a per-pixel blend with the previous output
/// (no motion compensation, so moving surfaces lag), depth held through a
/// few frames of dropout, and holes (and the edge of the region beyond
/// range) grown shut from their rims.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthFilterConfig {
    /// Filter at all.
    pub enabled: bool,
    /// Radius of the spatial smoothing window, pixels at 640 width.
    pub smoothing_radius_px: f64,
    /// Neighbours farther in depth than this fraction of z are not mixed in.
    pub smoothing_range_fraction: f64,
    /// Colour similarity of the guide, standard deviation in 8-bit levels.
    pub colour_sigma_levels: f64,
    /// Weight of the previous output in the temporal blend (0 = none).
    pub temporal_weight: f64,
    /// The blend only where the two frames agree within this fraction of z.
    pub temporal_max_change_fraction: f64,
    /// A pixel that drops out keeps its last depth for this many frames.
    pub hold_frames: u32,
    /// Holes are grown shut by this many one-pixel rings (at 640 width):
    /// holes up to twice as wide are filled, and silhouettes grow by as
    /// much into the region beyond range.
    pub fill_rings_px: f64,
}

impl Default for DepthFilterConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            smoothing_radius_px: 2.0,
            smoothing_range_fraction: 0.01,
            colour_sigma_levels: 12.0,
            temporal_weight: 0.5,
            temporal_max_change_fraction: 0.01,
            hold_frames: 2,
            fill_rings_px: 12.0,
        }
    }
}

impl Default for DepthNoiseConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            sigma_z_per_m2: 7.0e-3,
            correlated_fraction: 0.93,
            correlation_kernel_sigma_px: 3.3,
            quantize_float16: true,
            min_range_m: 0.12,
            max_range_m: 1.5,
            grazing_start_deg: 72.0,
            grazing_full_deg: 86.0,
            edge_jump_m: 0.004,
            edge_dropout_probability: 0.5,
            flying_pixel_probability: 0.04,
            random_dropout_probability: 0.002,
            projector_shadows: true,
            projector_in_camera_m: [0.025, 0.0, 0.0],
            scale_drift_per_sequence: 0.0,
            rgb_noise_levels: 2.0,
            filter: DepthFilterConfig::default(),
            hair: crate::hair::HairConfig::default(),
        }
    }
}

/// The camera path around the ear.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrajectoryConfig {
    /// Angle swept around the ear, degrees (120–160 in the paper).
    pub arc_deg: f64,
    /// Distance of the camera from the ear centre, m (20–30 cm).
    pub distance_m: f64,
    /// Tilt of the arc plane out of the horizontal, degrees.
    pub arc_tilt_deg: f64,
    /// Free hand: amplitude of the slow positional wobble, m (1–3 cm).
    pub wobble_m: f64,
    /// Free hand: amplitude of the slow angular wobble, degrees.
    pub wobble_deg: f64,
    /// Free hand: tremor amplitude, m (physiological tremor, 8–12 Hz).
    pub tremor_m: f64,
    /// Free hand: tremor angular amplitude, degrees.
    pub tremor_deg: f64,
    /// Free hand: relative speed variation along the arc (0 = constant speed).
    pub speed_variation: f64,
    /// Seconds of IMU data before the first frame and after the last.
    pub imu_margin_s: f64,
}

impl Default for TrajectoryConfig {
    fn default() -> Self {
        Self {
            arc_deg: 130.0,
            distance_m: 0.23,
            arc_tilt_deg: 0.0,
            wobble_m: 0.02,
            wobble_deg: 3.0,
            tremor_m: 0.0002,
            tremor_deg: 0.05,
            speed_variation: 0.3,
            imu_margin_s: 0.5,
        }
    }
}

/// The phone's IMU (domain-facts §2, consumer MEMS class).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuConfig {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Accelerometer white noise density, m/s²/√Hz.
    pub accel_noise_density: f64,
    /// Accelerometer bias random walk, m/s³/√Hz.
    pub accel_bias_random_walk: f64,
    /// Standard deviation of the turn-on accelerometer bias per axis, m/s².
    pub accel_bias_sigma_mps2: f64,
    /// Gyroscope white noise density, rad/s/√Hz.
    pub gyro_noise_density: f64,
    /// Gyroscope bias random walk, rad/s²/√Hz.
    pub gyro_bias_random_walk: f64,
    /// Standard deviation of the turn-on gyroscope bias per axis, rad/s.
    pub gyro_bias_sigma_radps: f64,
    /// Magnetometer white noise, µT.
    pub magnetometer_noise_ut: f64,
    /// Standard deviation of the hard-iron offset per axis, µT.
    pub magnetometer_hard_iron_sigma_ut: f64,
    /// Standard deviation of the attitude error of CoreMotion's fusion, rad.
    pub attitude_noise_rad: f64,
    /// Gravity magnitude, m/s².
    pub gravity_mps2: f64,
    /// IMU timestamps = true time + this offset, ns (capture latency).
    pub time_offset_ns: i64,
    /// Camera origin in the IMU frame, m.
    pub p_camera_in_imu_m: [f64; 3],
    /// Small misalignment of the camera to the ideal landscape axes (rotation vector), rad.
    pub camera_misalignment_rad: [f64; 3],
    /// Scale-factor error of each gyroscope axis (0.005: reads 0.5 % high);
    /// UNVERIFIED for iPhones (factory-calibrated MEMS), 0 by default.
    pub gyro_scale_error: [f64; 3],
    /// Scale-factor error of each accelerometer axis; 0 by default.
    pub accel_scale_error: [f64; 3],
    /// Probability that a sample never reaches the file (a busy phone);
    /// the others keep their timestamps. 0 by default.
    pub sample_drop_probability: f64,
}

impl Default for ImuConfig {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            accel_noise_density: 2.0e-3,
            accel_bias_random_walk: 3.0e-4,
            accel_bias_sigma_mps2: 0.05,
            gyro_noise_density: 1.5e-4,
            gyro_bias_random_walk: 2.0e-5,
            gyro_bias_sigma_radps: 0.005,
            magnetometer_noise_ut: 0.4,
            magnetometer_hard_iron_sigma_ut: 20.0,
            attitude_noise_rad: 0.002,
            gravity_mps2: 9.81,
            time_offset_ns: 0,
            p_camera_in_imu_m: [0.004, 0.008, -0.003],
            camera_misalignment_rad: [0.004, -0.006, 0.003],
            gyro_scale_error: [0.0; 3],
            accel_scale_error: [0.0; 3],
            sample_drop_probability: 0.0,
        }
    }
}

/// The subject's head moving in the lab while it is scanned
/// ([`crate::head_motion`], an UNVERIFIED model): the arm's joints and the
/// IMU measure the camera in the lab, the depth frames relative to the head.
/// The ground truth (`groundtruth/trajectory.tum`, the landmarks, the
/// surface) is in the head's frame; `world_from_base` is the arm's base in
/// the head's rest pose. Off (both RMS 0) by default. Guesses: a chin rest
/// leaves about 0.1 degree and 0.2 mm, a free-hand self-scan about 0.5
/// degree and 1 mm.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeadMotionConfig {
    /// RMS of the head's rotation angle about the pivot, degrees. Default 0.
    pub rotation_rms_deg: f64,
    /// RMS of the pivot's shift, m. Default 0.
    pub translation_rms_m: f64,
    /// Fastest component of the motion, Hz (breathing is about 0.25),
    /// 0.03-2. Default 0.4.
    pub max_frequency_hz: f64,
    /// The pivot (the neck) below the head's centre, m (the simulator's
    /// head: an external mesh's origin is not its head's centre). Default 0.12.
    pub pivot_below_head_center_m: f64,
}

impl Default for HeadMotionConfig {
    fn default() -> Self {
        Self {
            rotation_rms_deg: 0.0,
            translation_rms_m: 0.0,
            max_frequency_hz: 0.4,
            pivot_below_head_center_m: 0.12,
        }
    }
}

/// The Niryo Ned holding the phone.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// Joint encoder noise (1 σ), rad.
    pub encoder_noise_rad: f64,
    /// Joint log rate, Hz.
    pub joint_rate_hz: f64,
    /// joints.txt time = frame clock time + this offset, ns (the arm's own clock).
    pub clock_offset_ns: i64,
    /// Robot base position relative to the ear: along the outward normal, m.
    pub base_out_m: f64,
    /// Robot base position relative to the ear: below it, m.
    pub base_below_m: f64,
    /// Robot base position relative to the ear: forward (towards the face), m.
    pub base_forward_m: f64,
    /// Camera origin in the flange (tool_link) frame, m.
    pub p_camera_in_flange_m: [f64; 3],
    /// Camera orientation in the flange frame (rotation vector), rad.
    pub camera_in_flange_rotvec_rad: [f64; 3],
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            encoder_noise_rad: 0.001,
            joint_rate_hz: 10.0,
            clock_offset_ns: 1_234_567_890,
            base_out_m: 0.44,
            base_below_m: 0.30,
            base_forward_m: 0.0,
            p_camera_in_flange_m: [0.03, 0.0, 0.02],
            camera_in_flange_rotvec_rad: [0.01, -0.015, 0.02],
        }
    }
}
