//! Preintegration parameters: gravity and the sensor noise model.

use f2e_geom::Vec3;

/// Consumer-MEMS accelerometer white noise, m/s²/√Hz (domain-facts §2, UNVERIFIED).
pub const CONSUMER_ACCEL_NOISE_DENSITY: f64 = 2e-3;
/// Consumer-MEMS gyroscope white noise, rad/s/√Hz (domain-facts §2, UNVERIFIED).
pub const CONSUMER_GYRO_NOISE_DENSITY: f64 = 1.5e-4;
/// Consumer-MEMS accelerometer bias random walk, m/s³/√Hz (domain-facts §2, UNVERIFIED).
pub const CONSUMER_ACCEL_BIAS_RANDOM_WALK: f64 = 3e-4;
/// Consumer-MEMS gyroscope bias random walk, rad/s²/√Hz (domain-facts §2, UNVERIFIED).
pub const CONSUMER_GYRO_BIAS_RANDOM_WALK: f64 = 2e-5;

/// Gravity and noise model of the preintegration. There is deliberately no
/// `Default`: build it with [`PreintegrationParams::z_up`] or
/// [`PreintegrationParams::z_down`] (gtsam's `MakeSharedU` / `MakeSharedD`), so
/// that the gravity direction is always chosen explicitly.
///
/// Noise densities are continuous-time: the discrete standard deviation of one
/// sample at rate `f` is `density · √f`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PreintegrationParams {
    /// Gravity acceleration in the world frame, m/s² (`(0, 0, −9.81)` for z-up).
    pub gravity_in_world: Vec3,
    /// Accelerometer white-noise density, m/s²/√Hz.
    pub accel_noise_density: f64,
    /// Gyroscope white-noise density, rad/s/√Hz.
    pub gyro_noise_density: f64,
    /// Accelerometer bias random walk, m/s³/√Hz (used by the bias factor).
    pub accel_bias_random_walk: f64,
    /// Gyroscope bias random walk, rad/s²/√Hz (used by the bias factor).
    pub gyro_bias_random_walk: f64,
    /// Extra position uncertainty from the integration scheme, m/s/√Hz; its
    /// square times `dt` is added to the position covariance each step
    /// (gtsam's `integrationCovariance`). Zero disables it.
    pub integration_sigma: f64,
}

impl PreintegrationParams {
    /// World z up: gravity `(0, 0, −gravity_mps2)`; consumer-MEMS noise values
    /// of domain-facts §2 and zero integration noise.
    pub fn z_up(gravity_mps2: f64) -> Self {
        Self::with_gravity(Vec3::new(0.0, 0.0, -gravity_mps2))
    }

    /// World z down (NED): gravity `(0, 0, +gravity_mps2)`; the same noise
    /// values as [`PreintegrationParams::z_up`].
    pub fn z_down(gravity_mps2: f64) -> Self {
        Self::with_gravity(Vec3::new(0.0, 0.0, gravity_mps2))
    }

    /// An arbitrary gravity vector in the world frame, m/s², with the
    /// consumer-MEMS noise values.
    pub fn with_gravity(gravity_in_world: Vec3) -> Self {
        Self {
            gravity_in_world,
            accel_noise_density: CONSUMER_ACCEL_NOISE_DENSITY,
            gyro_noise_density: CONSUMER_GYRO_NOISE_DENSITY,
            accel_bias_random_walk: CONSUMER_ACCEL_BIAS_RANDOM_WALK,
            gyro_bias_random_walk: CONSUMER_GYRO_BIAS_RANDOM_WALK,
            integration_sigma: 0.0,
        }
    }

    /// Checks that everything is finite and the noise values are non-negative.
    pub fn validate(&self) -> Result<(), crate::ImuError> {
        if !self.gravity_in_world.iter().all(|x| x.is_finite()) {
            return Err(crate::ImuError::NonFinite("gravity_in_world"));
        }
        let noise = [
            ("accel_noise_density", self.accel_noise_density),
            ("gyro_noise_density", self.gyro_noise_density),
            ("accel_bias_random_walk", self.accel_bias_random_walk),
            ("gyro_bias_random_walk", self.gyro_bias_random_walk),
            ("integration_sigma", self.integration_sigma),
        ];
        for (name, value) in noise {
            if !value.is_finite() || value < 0.0 {
                return Err(crate::ImuError::InvalidParameter(format!(
                    "{name} must be finite and >= 0, got {value}"
                )));
            }
        }
        Ok(())
    }
}
