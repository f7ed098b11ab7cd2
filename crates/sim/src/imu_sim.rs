//! The phone's IMU: 100 Hz samples consistent with the continuous camera
//! trajectory (central differences of the smooth path, like gtsam's
//! `Scenario`), specific force and angular rate in the device frame with white
//! noise and bias random walk, plus CoreMotion's attitude, user acceleration
//! and magnetometer.
//!
//! Device (IMU) frame: CoreMotion's body frame (x right, y up along the long
//! edge, z out of the screen). The TrueDepth camera looks out of the screen
//! (camera z = device z) and its image is in the sensor's landscape
//! orientation: camera x = device −y, camera y = device x.

use crate::config::ImuConfig;
use crate::trajectory::CameraTrajectory;
use f2e_geom::{Mat3, Se3, So3, Vec3};
use f2e_io::ImuSample;
use rand::Rng;
use rand_distr::StandardNormal;

/// Step of the central differences, s.
const DIFF_STEP_S: f64 = 1e-3;

/// The Earth's magnetic field in the world frame, µT (≈48 µT, 60° dip).
const EARTH_FIELD_UT: [f64; 3] = [24.0, 0.0, -41.6];

/// The camera-to-IMU extrinsic: the landscape axes, a small misalignment and
/// the lever arm.
pub fn imu_from_camera(cfg: &ImuConfig) -> Se3 {
    let landscape = Mat3::from_columns(&[-Vec3::y(), Vec3::x(), Vec3::z()]);
    let r = So3::from_matrix_orthonormalized(&landscape)
        * So3::exp(&Vec3::from(cfg.camera_misalignment_rad));
    Se3::new(r, Vec3::from(cfg.p_camera_in_imu_m))
}

/// The exact kinematics of the IMU at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuKinematics {
    /// IMU pose.
    pub world_from_imu: Se3,
    /// Velocity of the IMU origin, world frame, m/s.
    pub velocity_in_world: Vec3,
    /// Acceleration of the IMU origin, world frame, m/s².
    pub accel_in_world: Vec3,
    /// Angular rate, IMU frame, rad/s.
    pub omega_in_imu: Vec3,
}

/// Kinematics of the IMU at `t_s` by central differences of the trajectory.
pub fn imu_kinematics(
    traj: &dyn CameraTrajectory,
    camera_from_imu: &Se3,
    t_s: f64,
) -> ImuKinematics {
    let h = DIFF_STEP_S;
    let pose = |t: f64| traj.world_from_camera(t) * *camera_from_imu;
    let (pm, p0, pp) = (pose(t_s - h), pose(t_s), pose(t_s + h));
    let velocity = (pp.translation - pm.translation) / (2.0 * h);
    let accel = (pp.translation - 2.0 * p0.translation + pm.translation) / (h * h);
    // ω^ = Rᵀ Ṙ, with Ṙ by a central difference (O(h²)).
    let rdot = (pp.rotation.matrix() - pm.rotation.matrix()) / (2.0 * h);
    let omega = f2e_geom::lie::vee(&(p0.rotation.matrix().transpose() * rdot));
    ImuKinematics {
        world_from_imu: p0,
        velocity_in_world: velocity,
        accel_in_world: accel,
        omega_in_imu: omega,
    }
}

/// The IMU samples and the biases behind them.
#[derive(Clone, Debug)]
pub struct ImuSimulation {
    /// The samples (timestamps already shifted by the IMU time offset).
    pub samples: Vec<ImuSample>,
    /// True accelerometer bias at each sample, m/s².
    pub accel_bias_mps2: Vec<Vec3>,
    /// True gyroscope bias at each sample, rad/s.
    pub gyro_bias_radps: Vec<Vec3>,
    /// Hard-iron offset of the magnetometer, µT.
    pub hard_iron_ut: Vec3,
}

/// `v` read by axes with these scale-factor errors.
fn scaled(v: &Vec3, error: &[f64; 3]) -> Vec3 {
    Vec3::new(
        v.x * (1.0 + error[0]),
        v.y * (1.0 + error[1]),
        v.z * (1.0 + error[2]),
    )
}

fn gauss3(rng: &mut impl Rng) -> Vec3 {
    Vec3::new(
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
    )
}

/// Samples the IMU on `[t0_s, t1_s]` at `cfg.rate_hz`. `frame_clock_origin_ns`
/// is the frame-clock time of `t = 0`.
pub fn simulate_imu(
    traj: &dyn CameraTrajectory,
    imu_from_camera: &Se3,
    cfg: &ImuConfig,
    t0_s: f64,
    t1_s: f64,
    frame_clock_origin_ns: i64,
    rng: &mut impl Rng,
) -> ImuSimulation {
    let camera_from_imu = imu_from_camera.inverse();
    let dt = 1.0 / cfg.rate_hz;
    let n = ((t1_s - t0_s) / dt).floor() as usize + 1;
    let gravity = Vec3::new(0.0, 0.0, -cfg.gravity_mps2);
    let mut ba = gauss3(rng) * cfg.accel_bias_sigma_mps2;
    let mut bg = gauss3(rng) * cfg.gyro_bias_sigma_radps;
    let hard_iron = gauss3(rng) * cfg.magnetometer_hard_iron_sigma_ut;
    let (sa, sg) = (
        cfg.accel_noise_density / dt.sqrt(),
        cfg.gyro_noise_density / dt.sqrt(),
    );
    let (swa, swg) = (
        cfg.accel_bias_random_walk * dt.sqrt(),
        cfg.gyro_bias_random_walk * dt.sqrt(),
    );
    let mut out = ImuSimulation {
        samples: Vec::with_capacity(n),
        accel_bias_mps2: Vec::with_capacity(n),
        gyro_bias_radps: Vec::with_capacity(n),
        hard_iron_ut: hard_iron,
    };
    for k in 0..n {
        let t = t0_s + k as f64 * dt;
        let kin = imu_kinematics(traj, &camera_from_imu, t);
        let r_wi = kin.world_from_imu.rotation;
        let r_iw = r_wi.inverse();
        let specific_force = r_iw * (kin.accel_in_world - gravity);
        let accel = scaled(&specific_force, &cfg.accel_scale_error) + ba + gauss3(rng) * sa;
        let gyro = scaled(&kin.omega_in_imu, &cfg.gyro_scale_error) + bg + gauss3(rng) * sg;
        let user = r_iw * kin.accel_in_world + gauss3(rng) * sa;
        let magnetic =
            r_iw * Vec3::from(EARTH_FIELD_UT) + hard_iron + gauss3(rng) * cfg.magnetometer_noise_ut;
        let attitude = r_wi * So3::exp(&(gauss3(rng) * cfg.attitude_noise_rad));
        // Drawn only when asked for, so the defaults keep every other stream.
        let dropped =
            cfg.sample_drop_probability > 0.0 && rng.random::<f64>() < cfg.sample_drop_probability;
        if !dropped {
            out.samples.push(ImuSample {
                timestamp_ns: frame_clock_origin_ns + (t * 1e9).round() as i64 + cfg.time_offset_ns,
                accel_mps2: accel,
                gyro_radps: gyro,
                magnetic_ut: magnetic,
                attitude_xyzw: attitude.to_xyzw(),
                user_accel_mps2: user,
            });
            out.accel_bias_mps2.push(ba);
            out.gyro_bias_radps.push(bg);
        }
        ba += gauss3(rng) * swa;
        bg += gauss3(rng) * swg;
    }
    out
}
