//! One raw IMU sample.

use f2e_geom::Vec3;

/// One IMU sample in the IMU frame: specific force (what an accelerometer
/// measures: `R_wiᵀ (a_world − g_world)`, so `+g` up when at rest z-up) and
/// angular rate. Convert CoreMotion's g-unit, gravity-pointing readings before
/// building these (see domain-facts §2).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImuMeasurement {
    /// Sample time, ns.
    pub timestamp_ns: i64,
    /// Specific force, m/s², IMU frame.
    pub accel_mps2: Vec3,
    /// Angular rate, rad/s, IMU frame.
    pub gyro_radps: Vec3,
}

impl ImuMeasurement {
    /// A sample from its parts.
    pub fn new(timestamp_ns: i64, accel_mps2: Vec3, gyro_radps: Vec3) -> Self {
        Self {
            timestamp_ns,
            accel_mps2,
            gyro_radps,
        }
    }

    /// Whether accel and gyro are finite.
    pub fn is_finite(&self) -> bool {
        self.accel_mps2
            .iter()
            .chain(self.gyro_radps.iter())
            .all(|x| x.is_finite())
    }
}
