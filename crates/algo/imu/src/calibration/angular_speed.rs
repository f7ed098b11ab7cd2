//! Scalar angular-speed signals for time-offset estimation.

use crate::{ImuError, ImuMeasurement};
use f2e_geom::So3;

/// `|ω|` (rad/s) of each gyro sample, at its timestamp.
pub fn angular_speed_from_gyro(samples: &[ImuMeasurement]) -> Vec<(i64, f64)> {
    samples
        .iter()
        .map(|s| (s.timestamp_ns, s.gyro_radps.norm()))
        .collect()
}

/// Mean angular speed (rad/s) between consecutive timestamped rotations (frames
/// from registration, or the arm's `base_from_flange` rotations), placed at the
/// midpoint of each interval: `angle(R_kᵀ R_{k+1}) / (t_{k+1} − t_k)`. The
/// angle does not depend on whether the rotations are `world_from_x` or
/// `x_from_world`, nor on the frame they are expressed in.
///
/// Errors on non-increasing timestamps.
pub fn angular_speed_from_rotations(rotations: &[(i64, So3)]) -> Result<Vec<(i64, f64)>, ImuError> {
    let mut out = Vec::with_capacity(rotations.len().saturating_sub(1));
    for (k, pair) in rotations.windows(2).enumerate() {
        let (ta, ra) = pair[0];
        let (tb, rb) = pair[1];
        if tb <= ta {
            return Err(ImuError::NotSorted {
                what: "rotations",
                index: k + 1,
            });
        }
        let dt_s = (tb - ta) as f64 * 1e-9;
        let angle = (ra.inverse() * rb).angle();
        out.push((ta + (tb - ta) / 2, angle / dt_s));
    }
    Ok(out)
}
