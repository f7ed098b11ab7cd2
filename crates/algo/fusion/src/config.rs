//! [`FusionConfig`]: which sources enter the graph, its shape, noise models and
//! the outlier handling. `Default` is the only place defaults live.

use serde::{Deserialize, Serialize};

/// Settings of [`crate::fuse`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FusionConfig {
    /// Use IMU preintegration edges between adjacent frames (when samples exist).
    pub use_imu: bool,
    /// Use the arm's forward-kinematics poses (when a joint log exists).
    pub use_robot: bool,
    /// Frames per group; all pairs inside a group get a registration edge
    /// ("full smoothing"). 1 keeps only consecutive edges.
    pub group_size: usize,
    /// Across each boundary between consecutive groups, the frames within
    /// this many of it on either side are registered with each other too
    /// (otherwise the groups hang together by one consecutive edge each);
    /// 0 keeps the paper's groups. Default 2: on the 96 simulated
    /// recordings the ATE median went 0.215 -> 0.144 mm on robot scans and
    /// 0.226 -> 0.177 mm on free-hand ones, for about 3 more registrations
    /// per group.
    pub group_link_frames: usize,
    /// Pairs whose registration overlap (inliers over the smaller cloud) is
    /// below this are skipped.
    pub min_overlap: f64,
    /// Effective noise of one point-to-plane residual, m; the registration
    /// information `Σ JᵀJ` is divided by its square. Larger than the depth noise
    /// because neighbouring residuals are correlated. Default 2 mm (3 mm
    /// until session 23): with the trajectory's default clouds, on the 96
    /// simulated recordings the camera ATE median went 0.104 -> 0.094 mm on
    /// robot scans (mean 0.111 -> 0.106, better on 33 of 48) and 0.105 ->
    /// 0.100 mm free-hand (36 of 48), on 24 held-out ones the robot mean
    /// 0.098 -> 0.092 mm, the free-hand one unchanged; 1.5 mm
    /// was as good, 1 and 4 mm worse. On one subject's sensor variants it
    /// is neutral (worse by 5-9 % on some: 30 Hz, a farther sweep, dropped
    /// frames), better where the IMU's axes misread (robot scans of three
    /// subjects 0.28 -> 0.13, 0.32 -> 0.29, 0.17 -> 0.12 mm):
    /// `bench/fusion/RESULTS.md`.
    pub registration_point_sigma_m: f64,
    /// Cauchy scale of registration edges, in sigmas of the whitened residual.
    pub registration_kernel_sigmas: f64,
    /// After the robust solve, registration edges whose squared whitened error
    /// exceeds this many times the median are dropped and the graph re-solved.
    pub outlier_chi2_ratio: f64,
    /// Loop-closure edges between non-adjacent frames that see the same part of
    /// the ear (free-hand scans; robot scans do not need them).
    pub loop_closures: bool,
    /// Loop-closure candidates: camera centres closer than this, m.
    pub loop_max_distance_m: f64,
    /// Loop-closure candidates: viewing directions closer than this, degrees.
    pub loop_max_angle_deg: f64,
    /// Loop-closure candidates are at least this many frames apart.
    pub loop_min_frame_gap: usize,
    /// At most this many loop closures per frame.
    pub loop_max_per_frame: usize,
    /// Robot pose factor: joint-angle noise, rad, mapped through the arm's
    /// Jacobian into a full 6x6 covariance of the kinematic camera pose.
    /// Default 1 mrad (domain-facts: ~0.001 rad encoder noise).
    pub robot_joint_sigma_rad: f64,
    /// Robot pose factor: isotropic translation noise added to the joint
    /// noise (kinematic model and hand-eye errors), m. Default 0.2 mm.
    pub robot_translation_sigma_m: f64,
    /// Robot pose factor: isotropic rotation noise added likewise, rad.
    /// Default 0.5 mrad.
    pub robot_rotation_sigma_rad: f64,
    /// Search range of the joint-log clock offset around the start-aligned
    /// guess, s.
    pub max_joint_clock_offset_s: f64,
    /// Search range of the IMU-to-frames time offset, s.
    pub max_imu_time_offset_s: f64,
    /// Run the closed-form calibration a second time on the registration-only
    /// pose graph (all registration edges) instead of the consecutive chain
    /// alone. Default true.
    pub recalibrate_on_vision_graph: bool,
    /// A known IMU-to-frames time offset (IMU clock minus frame clock, as
    /// reported in `calibration.json`), ns; it is then used as is instead of
    /// being estimated. Default: none (estimated).
    pub known_imu_time_offset_ns: Option<i64>,
    /// Group pairs (inside a group and across its boundary), guessed from
    /// the arm or from the registration chain over a few frames, start ICP
    /// at its finest level, and run the whole coarse-to-fine schedule only
    /// if that fails (loop closures, guessed across many frames of drift,
    /// always run it). Default true: over the 32 simulated recordings of
    /// subjects 1-4 the camera ATE moved by at most 0.008 mm (19 better, 12
    /// worse; robot median 0.144 -> 0.145 mm, free-hand 0.188 -> 0.188 mm,
    /// worst 0.346 -> 0.338 mm) for 5 % fewer instructions in the whole
    /// trajectory.
    pub close_group_guesses: bool,
    /// Refine the IMU time offset by minimising the solved full graph's cost
    /// within this range around the angular-speed correlation estimate, s
    /// (about 18 graph solves; the search may walk up to a grid step past
    /// it). 0 disables it. Default 0.08: on the smooth motion of robot scans
    /// the correlation estimate was up to 45 ms off (24 simulated ones).
    pub imu_offset_profile_range_s: f64,
    /// Each of the profile's graph solves stops when an accepted step lowers
    /// the cost by less than this fraction (the final solve: 1e-8). Default
    /// 1e-5, a fifteenth of what the 1.25 ms steps below change the cost by
    /// near its minimum (about 1.6e-4 over 0.6 ms on S01_L_R), and the solver
    /// converges about tenfold per step, so the cost it stops at is within
    /// about 1e-6 of its minimum: on the 96 simulated recordings the
    /// offsets came out within 0.001 ms of 1e-6's and every ATE the same to
    /// 0.1 µm, for one LM iteration fewer per solve (4.5 % fewer instructions
    /// for a 30-frame trajectory).
    pub imu_offset_profile_cost_tolerance: f64,
    /// The profile halves its step down to this offset spacing, s. Default
    /// 1.5 ms (steps of 20, 10, 5, 2.5, 1.25 ms, then the parabola's
    /// vertex): the cost is flat to a few parts in 10⁴ within ±0.6 ms of its
    /// minimum, below what the graph resolves.
    pub imu_offset_profile_min_step_s: f64,
    /// Estimate the joint-log clock offset inside the graph too.
    pub refine_clock_offset: bool,
    /// A known joint-log clock offset (`t_arm = t_frame + offset`, as
    /// reported in `calibration.json`), ns, e.g. from a rig whose arm and
    /// phone share a clock; it is then used as is, neither estimated nor
    /// refined. Default: none (estimated).
    pub known_joint_clock_offset_ns: Option<i64>,
    /// Frames between the two poses of a hand-eye / camera-IMU motion pair.
    pub calibration_step_frames: usize,
    /// Gravity magnitude, m/s².
    pub gravity_mps2: f64,
    /// Prior sigma of the accelerometer bias, m/s².
    pub accel_bias_prior_sigma_mps2: f64,
    /// Prior sigma of the gyroscope bias, rad/s.
    pub gyro_bias_prior_sigma_radps: f64,
    /// Prior sigma of the gravity direction around its closed-form estimate,
    /// rad (its magnitude is held at `gravity_mps2`). Default 0.05 (3°).
    pub gravity_direction_prior_sigma_rad: f64,
    /// Prior sigma of the camera-IMU lever arm around zero, m.
    pub imu_lever_arm_prior_sigma_m: f64,
    /// Prior sigma of the camera-IMU rotation around its closed-form value, rad.
    pub imu_rotation_prior_sigma_rad: f64,
    /// Warn when the graph leaves the camera-IMU rotation about some camera
    /// axis more uncertain than this (one sigma, rad): the phone turned
    /// about one axis only. Default 0.0087 (0.5°; the simulator's free-hand
    /// sweeps, one 130° arc with 3° of wobble, leave 0.12-0.5° about the
    /// arc's axis, robot scans 0.03-0.08°).
    pub imu_rotation_sigma_warning_rad: f64,
    /// Estimate the gyroscope's per-axis scale-factor errors against the
    /// arm's rotations (robot scans) or the registration-only graph's and
    /// correct the gyro where they are significant, before the IMU edges
    /// are built. Default false: on the 96 simulated recordings, whose IMUs
    /// have no scale error, the closed-form estimates passed the
    /// significance test on 36 (by 0.2-1.2 %, the gyro's x free-hand, the
    /// accelerometer's y on robot scans) and the corrections made the
    /// trajectory worse (ATE median 0.116 -> 0.143 mm, up to 0.10 -> 0.48
    /// mm). Turn it on for an IMU known to misread by more than about 1 %.
    pub estimate_gyro_scale: bool,
    /// The same for the accelerometer, against the arm's velocity changes
    /// (robot scans only). Default false (see `estimate_gyro_scale`).
    pub estimate_accel_scale: bool,
    /// A gyroscope scale-factor error per axis known from elsewhere (a
    /// Kalibr or OpenVINS calibration), `ω_meas = (1 + s) ⊙ ω_true + b`:
    /// corrected instead of estimated. Default none.
    pub known_gyro_scale_error: Option<[f64; 3]>,
    /// The same for the accelerometer. Default none.
    pub known_accel_scale_error: Option<[f64; 3]>,
    /// Levenberg-Marquardt iteration limit per solve.
    pub max_iterations: usize,
}

impl Default for FusionConfig {
    fn default() -> Self {
        Self {
            use_imu: true,
            use_robot: true,
            group_size: 5,
            group_link_frames: 2,
            min_overlap: 0.3,
            registration_point_sigma_m: 2e-3,
            registration_kernel_sigmas: 3.0,
            outlier_chi2_ratio: 30.0,
            loop_closures: true,
            loop_max_distance_m: 0.015,
            loop_max_angle_deg: 15.0,
            loop_min_frame_gap: 10,
            loop_max_per_frame: 2,
            robot_joint_sigma_rad: 1e-3,
            robot_translation_sigma_m: 2e-4,
            robot_rotation_sigma_rad: 5e-4,
            max_joint_clock_offset_s: 3.0,
            max_imu_time_offset_s: 0.2,
            recalibrate_on_vision_graph: true,
            known_imu_time_offset_ns: None,
            close_group_guesses: true,
            imu_offset_profile_range_s: 0.08,
            imu_offset_profile_cost_tolerance: 1e-5,
            imu_offset_profile_min_step_s: 1.5e-3,
            refine_clock_offset: true,
            known_joint_clock_offset_ns: None,
            calibration_step_frames: 5,
            gravity_mps2: 9.81,
            accel_bias_prior_sigma_mps2: 0.3,
            gyro_bias_prior_sigma_radps: 0.03,
            gravity_direction_prior_sigma_rad: 0.05,
            imu_lever_arm_prior_sigma_m: 0.02,
            imu_rotation_prior_sigma_rad: 0.05,
            imu_rotation_sigma_warning_rad: 0.0087,
            estimate_gyro_scale: false,
            estimate_accel_scale: false,
            known_gyro_scale_error: None,
            known_accel_scale_error: None,
            max_iterations: 50,
        }
    }
}

impl FusionConfig {
    /// Checks ranges; errors name the field.
    pub fn validate(&self) -> Result<(), crate::FusionError> {
        let positive = [
            ("min_overlap", self.min_overlap, true),
            (
                "registration_point_sigma_m",
                self.registration_point_sigma_m,
                false,
            ),
            (
                "registration_kernel_sigmas",
                self.registration_kernel_sigmas,
                false,
            ),
            ("outlier_chi2_ratio", self.outlier_chi2_ratio, false),
            ("robot_joint_sigma_rad", self.robot_joint_sigma_rad, true),
            (
                "robot_translation_sigma_m",
                self.robot_translation_sigma_m,
                false,
            ),
            (
                "robot_rotation_sigma_rad",
                self.robot_rotation_sigma_rad,
                false,
            ),
            (
                "max_joint_clock_offset_s",
                self.max_joint_clock_offset_s,
                false,
            ),
            ("max_imu_time_offset_s", self.max_imu_time_offset_s, false),
            (
                "imu_offset_profile_range_s",
                self.imu_offset_profile_range_s,
                true,
            ),
            (
                "imu_offset_profile_cost_tolerance",
                self.imu_offset_profile_cost_tolerance,
                true,
            ),
            (
                "imu_offset_profile_min_step_s",
                self.imu_offset_profile_min_step_s,
                false,
            ),
            ("gravity_mps2", self.gravity_mps2, false),
            (
                "gravity_direction_prior_sigma_rad",
                self.gravity_direction_prior_sigma_rad,
                false,
            ),
            (
                "accel_bias_prior_sigma_mps2",
                self.accel_bias_prior_sigma_mps2,
                false,
            ),
            (
                "gyro_bias_prior_sigma_radps",
                self.gyro_bias_prior_sigma_radps,
                false,
            ),
            (
                "imu_lever_arm_prior_sigma_m",
                self.imu_lever_arm_prior_sigma_m,
                false,
            ),
            (
                "imu_rotation_prior_sigma_rad",
                self.imu_rotation_prior_sigma_rad,
                false,
            ),
            (
                "imu_rotation_sigma_warning_rad",
                self.imu_rotation_sigma_warning_rad,
                false,
            ),
        ];
        for (name, v, zero_ok) in positive {
            if !v.is_finite() || v < 0.0 || (!zero_ok && v == 0.0) {
                return Err(crate::FusionError::BadConfig(format!("{name} = {v}")));
            }
        }
        for (name, known) in [
            ("known_gyro_scale_error", self.known_gyro_scale_error),
            ("known_accel_scale_error", self.known_accel_scale_error),
        ] {
            if let Some(s) = known
                && s.iter().any(|v| !(v.is_finite() && v.abs() < 0.5))
            {
                return Err(crate::FusionError::BadConfig(format!(
                    "{name} = {s:?}: each must be finite and within +-0.5"
                )));
            }
        }
        if self.group_size == 0 || self.calibration_step_frames == 0 || self.max_iterations == 0 {
            return Err(crate::FusionError::BadConfig(
                "group_size, calibration_step_frames and max_iterations must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_scale_errors_must_be_finite_and_small() {
        assert!(FusionConfig::default().validate().is_ok());
        for bad in [[f64::NAN, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 0.6]] {
            let gyro = FusionConfig {
                known_gyro_scale_error: Some(bad),
                ..FusionConfig::default()
            };
            let accel = FusionConfig {
                known_accel_scale_error: Some(bad),
                ..FusionConfig::default()
            };
            assert!(
                gyro.validate().is_err() && accel.validate().is_err(),
                "{bad:?}"
            );
        }
        let ok = FusionConfig {
            known_gyro_scale_error: Some([0.005, -0.004, 0.0]),
            ..FusionConfig::default()
        };
        assert!(ok.validate().is_ok());
    }
}
