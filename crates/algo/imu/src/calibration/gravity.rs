//! Gravity in the world frame from a still window of accelerometer samples.
//!
//! The recording's world is the first camera pose (FORMAT.md), so gravity's
//! direction in it is unknown until estimated. At rest the accelerometer
//! measures the specific force `−R_wiᵀ g`, hence `g_world = −R_wi · ā`.

use crate::{ImuError, ImuMeasurement};
use f2e_geom::{So3, Vec3};

/// What [`gravity_in_world_from_rest`] found.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GravityEstimate {
    /// Gravity in the world frame, scaled to the requested magnitude, m/s².
    pub gravity_in_world: Vec3,
    /// Norm of the mean specific force, m/s² (≈ g when still and unbiased).
    pub mean_specific_force_mps2: f64,
    /// Standard deviation of the specific-force norm over the window, m/s²;
    /// much above the accelerometer noise means the device was moving.
    pub specific_force_std_mps2: f64,
    /// Largest angular rate in the window, rad/s (another stillness check).
    pub max_gyro_radps: f64,
    /// Samples used.
    pub num_samples: usize,
}

/// `g_world = −R_wi · ā` over the samples in `[t0_ns, t1_ns]`, scaled to
/// `gravity_mps2`, for a still IMU with orientation `world_from_imu` (e.g.
/// `world_from_camera · camera_from_imu` of the first frame). Errors when no
/// sample lies in the window or the mean specific force is ~0.
pub fn gravity_in_world_from_rest(
    samples: &[ImuMeasurement],
    t0_ns: i64,
    t1_ns: i64,
    world_from_imu: &So3,
    gravity_mps2: f64,
) -> Result<GravityEstimate, ImuError> {
    let window: Vec<&ImuMeasurement> = samples
        .iter()
        .filter(|s| s.timestamp_ns >= t0_ns && s.timestamp_ns <= t1_ns)
        .collect();
    if window.is_empty() {
        return Err(ImuError::TooFew {
            what: "IMU samples in the still window",
            needed: 1,
            got: 0,
        });
    }
    if window.iter().any(|s| !s.is_finite()) {
        return Err(ImuError::NonFinite("IMU sample in the still window"));
    }
    let n = window.len() as f64;
    let mean = window
        .iter()
        .fold(Vec3::zeros(), |acc, s| acc + s.accel_mps2)
        / n;
    let norms: Vec<f64> = window.iter().map(|s| s.accel_mps2.norm()).collect();
    let mean_norm = norms.iter().sum::<f64>() / n;
    let var = norms.iter().map(|x| (x - mean_norm).powi(2)).sum::<f64>() / n;
    if mean.norm() < 1e-6 {
        return Err(ImuError::Degenerate(
            "mean specific force is zero: free fall or missing accelerometer data".into(),
        ));
    }
    Ok(GravityEstimate {
        gravity_in_world: -(world_from_imu * &mean).normalize() * gravity_mps2,
        mean_specific_force_mps2: mean.norm(),
        specific_force_std_mps2: var.sqrt(),
        max_gyro_radps: window
            .iter()
            .map(|s| s.gyro_radps.norm())
            .fold(0.0, f64::max),
        num_samples: window.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_gravity_direction() {
        let world_from_imu = So3::from_rpy(0.4, -0.3, 2.0);
        let g_world = Vec3::new(0.0, 0.0, -9.81);
        let f = world_from_imu.inverse() * (-g_world);
        let samples: Vec<ImuMeasurement> = (0..50)
            .map(|k| {
                let wobble = Vec3::new(1e-3 * (k as f64).sin(), 0.0, 0.0);
                ImuMeasurement::new(k * 10_000_000, f + wobble, Vec3::zeros())
            })
            .collect();
        let est = gravity_in_world_from_rest(&samples, 0, 1_000_000_000, &world_from_imu, 9.81)
            .expect("still window");
        assert!((est.gravity_in_world - g_world).norm() < 1e-3);
        assert_eq!(est.num_samples, 50);
        assert!(est.specific_force_std_mps2 < 1e-3);
        assert!(
            gravity_in_world_from_rest(
                &samples,
                2_000_000_000,
                3_000_000_000,
                &world_from_imu,
                9.81
            )
            .is_err()
        );
    }
}
