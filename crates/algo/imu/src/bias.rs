//! The IMU bias: a constant offset of the accelerometer and the gyroscope.

use f2e_geom::{Vec3, Vec6};

/// Accelerometer and gyroscope biases, in the IMU frame. A measurement is
/// `true + bias + noise`. As a 6-vector the order is `[accel; gyro]` (GTSAM's
/// `ConstantBias` order).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImuBias {
    /// Accelerometer bias, m/s².
    pub accel_mps2: Vec3,
    /// Gyroscope bias, rad/s.
    pub gyro_radps: Vec3,
}

impl ImuBias {
    /// Zero bias.
    pub fn zero() -> Self {
        Self::default()
    }

    /// From accelerometer (m/s²) and gyroscope (rad/s) biases.
    pub fn new(accel_mps2: Vec3, gyro_radps: Vec3) -> Self {
        Self {
            accel_mps2,
            gyro_radps,
        }
    }

    /// As a 6-vector `[accel; gyro]`.
    pub fn to_vector(&self) -> Vec6 {
        let mut v = Vec6::zeros();
        v.fixed_rows_mut::<3>(0).copy_from(&self.accel_mps2);
        v.fixed_rows_mut::<3>(3).copy_from(&self.gyro_radps);
        v
    }

    /// From a 6-vector `[accel; gyro]`.
    pub fn from_vector(v: &Vec6) -> Self {
        Self {
            accel_mps2: v.fixed_rows::<3>(0).into_owned(),
            gyro_radps: v.fixed_rows::<3>(3).into_owned(),
        }
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.to_vector().iter().all(|x| x.is_finite())
    }
}

impl std::ops::Sub for ImuBias {
    type Output = ImuBias;
    fn sub(self, rhs: ImuBias) -> ImuBias {
        ImuBias::new(
            self.accel_mps2 - rhs.accel_mps2,
            self.gyro_radps - rhs.gyro_radps,
        )
    }
}

impl std::ops::Add for ImuBias {
    type Output = ImuBias;
    fn add(self, rhs: ImuBias) -> ImuBias {
        ImuBias::new(
            self.accel_mps2 + rhs.accel_mps2,
            self.gyro_radps + rhs.gyro_radps,
        )
    }
}
