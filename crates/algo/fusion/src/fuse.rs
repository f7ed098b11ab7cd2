//! The whole fusion stage in one call, reading like the block diagram:
//! consecutive registration → registration-only trajectory → closed-form
//! calibration (time offsets, hand-eye, camera-IMU rotation, gravity) →
//! initial poses from the arm (or the registration chain) → group and
//! loop-closure registration from those guesses → the registration-only
//! pose graph → the same calibration again on its steadier rotations (the
//! time offsets come from angular-speed correlation, which the chain's
//! rotation noise leaves several milliseconds off) → robust full pose graph.

use crate::FusionError;
use crate::calibrate;
use crate::config::FusionConfig;
use crate::edges::{
    RegistrationEdge, consecutive_pairs, group_link_pairs, group_pairs, loop_closure_pairs,
    register_pairs,
};
use crate::graph::{GraphSetup, ImuSetup, RobotSetup, solve_graph, solve_graph_to};
use crate::joint_track::{JointMeasurement, JointTrack};
use crate::result::{Calibration, FusionResult, StageSeconds};
use f2e_geom::{Se3, So3, Vec3};
use f2e_imu::{
    ImuMeasurement, PreintegrationParams, angular_speed_from_gyro, angular_speed_from_rotations,
    correct_accel_scale, correct_gyro_scale, significant_scale_error,
};
use f2e_register::{PreparedCloud, RegistrationConfig};
use f2e_robot::RobotModel;
use rayon::prelude::*;
use std::sync::Arc;

/// The plain inputs of [`fuse`].
#[derive(Clone, Copy, Debug)]
pub struct FusionInput<'a> {
    /// Frame timestamps, ns, strictly increasing.
    pub frame_timestamps_ns: &'a [i64],
    /// One prepared cloud per frame, in the camera frame.
    pub clouds: &'a [PreparedCloud],
    /// IMU samples (device frame, specific force), may be empty.
    pub imu: &'a [ImuMeasurement],
    /// The arm's joint log (its own clock) and model, if the arm held the phone.
    pub joints: Option<(&'a [JointMeasurement], RobotModel)>,
}

/// Estimates the trajectory and calibration of one recording.
pub fn fuse(
    input: &FusionInput<'_>,
    registration: &RegistrationConfig,
    config: &FusionConfig,
) -> Result<FusionResult, FusionError> {
    config.validate()?;
    validate_input(input)?;
    let times = input.frame_timestamps_ns;
    let n = times.len();
    let mut warnings = Vec::new();

    // 1. Consecutive registration and the registration-only chain.
    let t0 = std::time::Instant::now();
    let (mut edges, mut failed) = register_pairs(
        input.clouds,
        &consecutive_pairs(n),
        |_, _| Some(Se3::identity()),
        registration,
        config,
    )?;
    let chain = chain_from_consecutive(n, &edges, &mut warnings);
    let mut seconds = StageSeconds {
        consecutive_registration: t0.elapsed().as_secs_f64(),
        ..StageSeconds::default()
    };
    tracing::info!(
        "consecutive registration: {} edges, {failed} failed, {:.2} s",
        edges.len(),
        seconds.consecutive_registration
    );
    let t1 = std::time::Instant::now();

    // 2-4. Time offsets, hand-eye, camera-IMU rotation and gravity from the
    //      registration chain; initial poses from the arm where there is one.
    let mut sensors = calibrate_sensors(input, &chain, config);
    seconds.calibration = t1.elapsed().as_secs_f64();
    tracing::info!("calibration: {:.2} s", seconds.calibration);

    // 5. Group pairs (full smoothing) and loop closures, guessed from the
    //    initial poses so that global registration is only a fallback.
    let mut pairs = group_pairs(n, config.group_size);
    pairs.extend(group_link_pairs(
        n,
        config.group_size,
        config.group_link_frames,
    ));
    if config.loop_closures && sensors.robot.is_none() {
        pairs.extend(loop_closure_pairs(&sensors.initial, config));
    }
    let initial = &sensors.initial;
    let guess = |i: usize, j: usize| Some(initial[i].inverse() * initial[j]);
    let t2 = std::time::Instant::now();
    let (more, more_failed) = register_pairs(input.clouds, &pairs, guess, registration, config)?;
    seconds.group_registration = t2.elapsed().as_secs_f64();
    tracing::info!(
        "group and loop registration: {} pairs, {more_failed} failed, {:.2} s",
        pairs.len(),
        seconds.group_registration
    );
    let t3 = std::time::Instant::now();
    edges.extend(more);
    failed += more_failed;
    if sensors.robot.is_none() && sensors.imu.is_none() {
        // Registration alone must link every frame to an earlier one.
        if let Some(j) = (1..n).find(|&j| !edges.iter().any(|e| e.j == j || (e.i == j && e.j < j)))
        {
            return Err(FusionError::Disconnected(j - 1, j));
        }
    }

    // 6. Calibrate again against the registration-only pose graph (every
    //    edge, far steadier rotations than the consecutive chain: the
    //    time offsets depend on them), then the full graph.
    let mut calibration_poses = chain.clone();
    if config.recalibrate_on_vision_graph && (sensors.imu.is_some() || sensors.robot.is_some()) {
        let vision_only = GraphSetup {
            frame_timestamps_ns: times.to_vec(),
            initial_world_from_camera: chain.clone(),
            imu: None,
            robot: None,
            calibration: Calibration::default(),
        };
        match solve_graph(&vision_only, &edges, config) {
            Ok(v) => {
                let again = calibrate_sensors(input, &v.world_from_camera, config);
                calibration_poses = v.world_from_camera;
                tracing::info!(
                    "recalibrated on the registration-only graph: IMU offset {:?} -> {:?} ns, arm clock {:?} -> {:?} ns",
                    sensors.calibration.imu_time_offset_ns,
                    again.calibration.imu_time_offset_ns,
                    sensors.calibration.joints_clock_offset_ns,
                    again.calibration.joints_clock_offset_ns
                );
                if again.imu.is_some() == sensors.imu.is_some()
                    && again.robot.is_some() == sensors.robot.is_some()
                {
                    sensors = again;
                }
            }
            Err(e) => warnings.push(format!(
                "registration-only graph failed ({e}); calibration from the consecutive chain"
            )),
        }
    }
    // 7. The IMU time offset by the full graph's own consistency: the
    //    angular-speed correlation is only as good as the registration
    //    rotations (often 5-15 ms off), while the solved graph's cost has a
    //    sharp minimum at the true offset.
    if config.imu_offset_profile_range_s > 0.0
        && config.known_imu_time_offset_ns.is_none()
        && sensors.imu.is_some()
    {
        // Where the correlation found nothing (the IMU is then used
        // unshifted), search around zero.
        let start = sensors.calibration.imu_time_offset_ns.unwrap_or(0);
        let t = std::time::Instant::now();
        let correlation = sensors.calibration.imu_time_offset_correlation;
        // The IMU's scale errors as calibrated, not estimated again for
        // every trial offset (they hardly depend on it, and the estimate
        // costs as much as a graph solve).
        let mut scaled = config.clone();
        scaled.known_gyro_scale_error = sensors.calibration.gyro_scale_error.map(Into::into);
        scaled.known_accel_scale_error = sensors.calibration.accel_scale_error.map(Into::into);
        let config = &scaled;
        let (best, evaluations) =
            profile_imu_time_offset(input, &calibration_poses, &edges, config, start);
        if let Some(offset_ns) = best {
            tracing::info!(
                "IMU time offset by graph cost: {start} -> {offset_ns} ns ({evaluations} solves, {:.2} s)",
                t.elapsed().as_secs_f64()
            );
            let mut with_offset = config.clone();
            with_offset.known_imu_time_offset_ns = Some(offset_ns);
            let refined = calibrate_sensors(input, &calibration_poses, &with_offset);
            if refined.imu.is_some() && refined.robot.is_some() == sensors.robot.is_some() {
                sensors = refined;
                sensors.calibration.imu_time_offset_correlation = correlation;
            }
        }
        seconds.imu_offset_profile = t.elapsed().as_secs_f64();
    }
    warnings.append(&mut sensors.warnings);
    let setup = GraphSetup {
        frame_timestamps_ns: times.to_vec(),
        initial_world_from_camera: sensors.initial,
        imu: sensors.imu,
        robot: sensors.robot,
        calibration: sensors.calibration,
    };
    let mut result = solve_graph(&setup, &edges, config)?;
    seconds.pose_graph = t3.elapsed().as_secs_f64() - seconds.imu_offset_profile;
    tracing::info!("pose graph: {:.2} s", seconds.pose_graph);
    result.edges.failed_registrations = failed;
    result.stage_seconds = seconds;
    warnings.append(&mut result.warnings);
    result.warnings = warnings;
    Ok(result)
}

/// Minimises the solved full graph's cost over the IMU time offset (IMU clock
/// minus frame clock, ns) within `start ± imu_offset_profile_range_s`: a grid
/// of 9 offsets, then steps at halving spacing (down to
/// `imu_offset_profile_min_step_s`) and a parabolic vertex. The
/// graph is registration + IMU only; the camera-IMU rotation and gravity
/// follow each candidate offset. Returns the best offset (None if no
/// candidate solved) and the number of graph solves.
fn profile_imu_time_offset(
    input: &FusionInput<'_>,
    poses: &[Se3],
    edges: &[RegistrationEdge],
    config: &FusionConfig,
    start_ns: i64,
) -> (Option<i64>, usize) {
    let cost_at = |offset_ns: i64| -> Option<f64> {
        // Registration and IMU only: the arm's clock offset is calibrated
        // against the gyro, so with the arm in the graph a common shift of
        // both clocks blurs the minimum (measured: 8-22 ms off on robot scans
        // that the registration + IMU graph gets within a few ms).
        let mut trial_config = config.clone();
        trial_config.known_imu_time_offset_ns = Some(offset_ns);
        trial_config.use_robot = false;
        let sensors = calibrate_sensors(input, poses, &trial_config);
        sensors.imu.as_ref()?;
        let setup = GraphSetup {
            frame_timestamps_ns: input.frame_timestamps_ns.to_vec(),
            initial_world_from_camera: sensors.initial,
            imu: sensors.imu,
            robot: sensors.robot,
            calibration: sensors.calibration,
        };
        let cost = solve_graph_to(
            &setup,
            edges,
            &trial_config,
            config.imu_offset_profile_cost_tolerance,
            false,
        )
        .ok()?
        .report
        .final_cost;
        cost.is_finite().then_some(cost)
    };
    let mut evaluations = 0usize;
    let range_ns = (config.imu_offset_profile_range_s * 1e9).round() as i64;
    let mut step_ns = (range_ns / 4).max(1_000_000);
    let mut best: Option<(i64, f64)> = None;
    let mut costs: Vec<(i64, f64)> = Vec::new();
    let grid: Vec<(i64, Option<f64>)> = (-4..=4i64)
        .into_par_iter()
        .map(|k| (start_ns + k * step_ns, cost_at(start_ns + k * step_ns)))
        .collect();
    evaluations += grid.len();
    for (d, r) in grid {
        if let Some(c) = r {
            costs.push((d, c));
            if best.as_ref().is_none_or(|b| c < b.1) {
                best = Some((d, c));
            }
        }
    }
    let min_step_ns = (config.imu_offset_profile_min_step_s * 1e9).round() as i64;
    while step_ns > min_step_ns {
        step_ns /= 2;
        let Some(centre) = best.as_ref().map(|b| b.0) else {
            break;
        };
        let trials: Vec<i64> = [centre - step_ns, centre + step_ns]
            .into_iter()
            .filter(|d| !costs.iter().any(|(x, _)| x == d))
            .collect();
        evaluations += trials.len();
        let results: Vec<(i64, Option<f64>)> =
            trials.into_par_iter().map(|d| (d, cost_at(d))).collect();
        for (d, r) in results {
            if let Some(c) = r {
                costs.push((d, c));
                if best.as_ref().is_none_or(|b| c < b.1) {
                    best = Some((d, c));
                }
            }
        }
    }
    // The vertex of the parabola through the best offset and its nearest
    // evaluated neighbours on either side.
    if let Some((centre, c0)) = best {
        let left = costs
            .iter()
            .filter(|(x, _)| *x < centre)
            .max_by_key(|(x, _)| *x);
        let right = costs
            .iter()
            .filter(|(x, _)| *x > centre)
            .min_by_key(|(x, _)| *x);
        if let (Some(&(xl, cl)), Some(&(xr, cr))) = (left, right) {
            // Vertex of the parabola through the three points.
            let (a, b) = ((centre - xl) as f64, (centre - xr) as f64);
            let denom = a * (c0 - cr) - b * (c0 - cl);
            let numer = a * a * (c0 - cr) - b * b * (c0 - cl);
            if denom.abs() > 0.0 && (c0 <= cl && c0 <= cr) {
                let shift = (-0.5 * numer / denom).clamp(-a, -b);
                let vertex = centre + shift.round() as i64;
                evaluations += usize::from(vertex != centre);
                if vertex != centre
                    && let Some(c) = cost_at(vertex)
                    && c < c0
                {
                    best = Some((vertex, c));
                }
            }
        }
    }
    (best.map(|(d, _)| d), evaluations)
}

/// What the closed-form calibration found.
struct Sensors {
    imu: Option<ImuSetup>,
    robot: Option<RobotSetup>,
    /// Initial `world_from_camera`: the arm's kinematics, else `trajectory`.
    initial: Vec<Se3>,
    calibration: Calibration,
    warnings: Vec<String>,
}

/// An IMU scale error is corrected only where it stands out of its
/// uncertainty by this many standard deviations (a spurious 0.2 %
/// correction costs more than it saves)...
const IMU_SCALE_SIGNIFICANCE_SIGMAS: f64 = 3.0;

/// ... on an axis whose scale is determined this well or better (on the
/// axes a free-hand sweep hardly turns about, the estimate against the
/// registration-only graph came out 1-6 % off, 0.25-0.35 % its sigma).
const IMU_SCALE_MAX_SIGMA: f64 = 1.5e-3;

/// The correction of an IMU scale estimate `(estimate, sigma)`: its
/// significant part, logged; `None` without one (a scan too short for it:
/// the IMU is then taken as exact, as before there was an estimate).
fn scale_correction(what: &str, estimate: Option<(Vec3, Vec3)>) -> Option<Vec3> {
    match estimate {
        Some((value, sigma)) => {
            let significant = significant_scale_error(
                &value,
                &sigma,
                IMU_SCALE_SIGNIFICANCE_SIGMAS,
                IMU_SCALE_MAX_SIGMA,
            );
            tracing::debug!(
                "{what} scale error {:?} +- {:?}: corrected {:?}",
                value.as_slice(),
                sigma.as_slice(),
                significant.as_slice()
            );
            Some(significant)
        }
        None => {
            tracing::debug!("{what} scale not estimated (taken as exact)");
            None
        }
    }
}

/// Closed-form calibration of the IMU and the arm against a vision
/// trajectory of the frames.
fn calibrate_sensors(input: &FusionInput<'_>, chain: &[Se3], config: &FusionConfig) -> Sensors {
    let times = input.frame_timestamps_ns;
    let mut warnings = Vec::new();
    let mut calibration = Calibration::default();
    // 2. The IMU onto the frames' clock.
    let use_imu = config.use_imu && input.imu.len() >= 4;
    let mut imu_samples: Vec<ImuMeasurement> = Vec::new();
    if use_imu {
        imu_samples = input.imu.to_vec();
        let estimate = match config.known_imu_time_offset_ns {
            Some(known) => Some(calibrate::OffsetEstimate {
                offset_ns: -known,
                correlation: f64::NAN,
            }),
            None => {
                calibrate::imu_time_offset(input.imu, times, chain, config.max_imu_time_offset_s)
            }
        };
        match estimate {
            Some(off) => {
                for s in &mut imu_samples {
                    s.timestamp_ns += off.offset_ns;
                }
                calibration.imu_time_offset_ns = Some(-off.offset_ns);
                calibration.imu_time_offset_correlation = Some(off.correlation);
            }
            None => warnings.push("IMU time offset not estimated (assumed 0)".into()),
        }
    }

    // 3. The arm: clock offset, hand-eye, initial poses in the base frame.
    let mut robot_setup = None;
    let mut initial = chain.to_vec();
    if let (true, Some((joints, model))) = (config.use_robot, input.joints) {
        match calibrate_robot(joints, model, times, chain, &imu_samples, use_imu, config) {
            Some((setup, off)) => {
                initial = times
                    .iter()
                    .map(|t| {
                        setup
                            .track
                            .base_from_flange(setup.track.relative_s(t + setup.clock_offset_ns))
                            * setup.flange_from_camera
                    })
                    .collect();
                calibration.joints_clock_offset_ns = Some(setup.clock_offset_ns);
                calibration.joints_clock_offset_correlation =
                    (!off.correlation.is_nan()).then_some(off.correlation);
                calibration.flange_from_camera = Some(setup.flange_from_camera);
                robot_setup = Some(setup);
            }
            None => warnings.push("robot calibration failed: the joint log is not used".into()),
        }
    }

    // 4. Camera-IMU rotation and gravity.
    let mut imu_setup = None;
    if use_imu {
        let params = PreintegrationParams::z_up(config.gravity_mps2);
        match calibrate::imu_from_camera_rotation(
            &imu_samples,
            times,
            chain,
            config.calibration_step_frames.min(3),
            &params,
        ) {
            Some(found) => {
                let rot = found.rotation;
                if found.assumed_axis_aligned {
                    warnings.push(
                        "the phone turned about one axis only: the camera-IMU rotation about it \
                         is assumed axis-aligned (turn the phone about a second axis too while \
                         sweeping)"
                            .into(),
                    );
                }
                // The arm's poses where there is one (they do not drift; over
                // 3 s its encoders' noise is small against the turn), else
                // the registration poses (drift: 1 s).
                let (reference, gyro_interval_s) = if robot_setup.is_some() {
                    (&initial[..], 3.0)
                } else {
                    (chain, 1.0)
                };
                let gyro = match config.known_gyro_scale_error {
                    Some(known) => Some(Vec3::from(known)),
                    None if config.estimate_gyro_scale => scale_correction(
                        "gyro",
                        calibrate::gyro_scale(
                            &imu_samples,
                            times,
                            reference,
                            &rot,
                            &params,
                            gyro_interval_s,
                        )
                        .map(|e| (e.scale_error, e.scale_error_sigma)),
                    ),
                    None => None,
                };
                if let Some(s) = gyro {
                    imu_samples = correct_gyro_scale(&imu_samples, &s);
                    calibration.gyro_scale_error = Some(s);
                }
                // The accelerometer only against the arm: against the
                // registration-only graph the estimate came out 1-3 % off on
                // free-hand scans whose accelerometer had no error.
                let accel = match config.known_accel_scale_error {
                    Some(known) => Some(Vec3::from(known)),
                    None if config.estimate_accel_scale && robot_setup.is_some() => {
                        scale_correction(
                            "accelerometer",
                            calibrate::accel_scale(
                                &imu_samples,
                                times,
                                reference,
                                &rot,
                                config.gravity_mps2,
                            )
                            .map(|e| (e.scale_error, e.scale_error_sigma)),
                        )
                    }
                    None => None,
                };
                if let Some(s) = accel {
                    imu_samples = correct_accel_scale(&imu_samples, &s);
                    calibration.accel_scale_error = Some(s);
                }
                match calibrate::gravity_in_world(
                    &imu_samples,
                    times,
                    &initial,
                    &rot,
                    config.gravity_mps2,
                ) {
                    Some(g) => {
                        calibration.gravity_in_world_mps2 = Some(g);
                        imu_setup = Some(ImuSetup {
                            samples: imu_samples,
                            imu_from_camera: Se3::from_rotation(rot),
                            gravity_in_world: g,
                        });
                    }
                    None => warnings.push("gravity not estimated: IMU not used".into()),
                }
            }
            None => warnings.push("camera-IMU rotation not estimated: IMU not used".into()),
        }
    }
    Sensors {
        imu: imu_setup,
        robot: robot_setup,
        initial,
        calibration,
        warnings,
    }
}

fn validate_input(input: &FusionInput<'_>) -> Result<(), FusionError> {
    let n = input.frame_timestamps_ns.len();
    if n < 2 {
        return Err(FusionError::BadInput(format!(
            "{n} frames; need at least 2"
        )));
    }
    if input.clouds.len() != n {
        return Err(FusionError::BadInput(format!(
            "{n} timestamps but {} clouds",
            input.clouds.len()
        )));
    }
    if input.frame_timestamps_ns.windows(2).any(|w| w[1] <= w[0]) {
        return Err(FusionError::BadInput(
            "frame timestamps are not strictly increasing".into(),
        ));
    }
    Ok(())
}

/// `world_from_camera` by chaining consecutive edges (identity where one is
/// missing, with a warning).
fn chain_from_consecutive(
    n: usize,
    edges: &[RegistrationEdge],
    warnings: &mut Vec<String>,
) -> Vec<Se3> {
    let mut out = vec![Se3::identity(); n];
    for j in 1..n {
        let step = edges
            .iter()
            .find(|e| e.i == j - 1 && e.j == j)
            .map(|e| e.camera_i_from_camera_j);
        if step.is_none() {
            warnings.push(format!("frames {} and {j} did not register", j - 1));
        }
        out[j] = out[j - 1] * step.unwrap_or_else(Se3::identity);
    }
    out
}

fn calibrate_robot(
    joints: &[JointMeasurement],
    model: RobotModel,
    times: &[i64],
    chain: &[Se3],
    imu_on_frame_clock: &[ImuMeasurement],
    use_imu: bool,
    config: &FusionConfig,
) -> Option<(RobotSetup, calibrate::OffsetEstimate)> {
    let track = Arc::new(JointTrack::new(model, joints)?);
    let joint_times: Vec<i64> = joints.iter().map(|j| j.timestamp_ns).collect();
    let off = match config.known_joint_clock_offset_ns {
        Some(offset_ns) => calibrate::OffsetEstimate {
            offset_ns,
            correlation: f64::NAN,
        },
        None => {
            let reference = if use_imu {
                angular_speed_from_gyro(imu_on_frame_clock)
            } else {
                let rot: Vec<(i64, So3)> = times
                    .iter()
                    .zip(chain)
                    .map(|(t, p)| (*t, p.rotation))
                    .collect();
                angular_speed_from_rotations(&rot).ok()?
            };
            calibrate::joint_clock_offset(
                &track,
                &joint_times,
                times[0],
                &reference,
                config.max_joint_clock_offset_s,
            )?
        }
    };
    let flanges: Vec<Se3> = times
        .iter()
        .map(|t| track.base_from_flange(track.relative_s(t + off.offset_ns)))
        .collect();
    let x = calibrate::hand_eye(&flanges, chain, config.calibration_step_frames)?;
    Some((
        RobotSetup {
            track,
            flange_from_camera: x,
            clock_offset_ns: off.offset_ns,
        },
        off,
    ))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use f2e_geom::Vec3;

    /// A smooth joint log at 10 Hz on the arm's clock, the frames at 10 Hz
    /// on their own, and camera poses from the arm through a hand-eye `x`.
    fn rig(clock_ns: i64, x: &Se3) -> (Vec<JointMeasurement>, Vec<i64>, Vec<Se3>) {
        let joints: Vec<JointMeasurement> = (0..80)
            .map(|k| {
                let t = k as f64 * 0.1;
                let mut q = [0.1, -0.3, 0.4, 0.2, -0.5, 0.3];
                for (j, v) in q.iter_mut().enumerate() {
                    *v += 0.3 * (0.5 * t + j as f64).sin();
                }
                JointMeasurement {
                    timestamp_ns: 7_000_000_000 + k * 100_000_000,
                    joints_rad: q,
                }
            })
            .collect();
        let track = JointTrack::new(RobotModel::Ned, &joints).unwrap();
        let times: Vec<i64> = (0..60).map(|k| 1_000_000_000 + k * 100_000_000).collect();
        let chain = times
            .iter()
            .map(|t| track.base_from_flange(track.relative_s(t + clock_ns)) * *x)
            .collect();
        (joints, times, chain)
    }

    /// A known clock offset is used as is (even one off the truth), with no
    /// correlation reported; the hand-eye is solved on it.
    #[test]
    fn a_known_joint_clock_offset_is_used_as_is() {
        let clock_ns = 6_000_000_000 + 123_456_789;
        let x = Se3::new(
            So3::exp(&Vec3::new(0.01, -0.015, 0.02)),
            Vec3::new(0.03, 0.0, 0.02),
        );
        let (joints, times, chain) = rig(clock_ns, &x);
        let calibrate = |config: &FusionConfig| {
            calibrate_robot(&joints, RobotModel::Ned, &times, &chain, &[], false, config).unwrap()
        };
        for known in [clock_ns, clock_ns + 5_000_000] {
            let (setup, off) = calibrate(&FusionConfig {
                known_joint_clock_offset_ns: Some(known),
                ..FusionConfig::default()
            });
            assert_eq!((setup.clock_offset_ns, off.offset_ns), (known, known));
            assert!(off.correlation.is_nan());
            if known == clock_ns {
                let err = x.inverse() * setup.flange_from_camera;
                assert!(err.translation.norm() < 1e-6 && err.rotation.angle() < 1e-6);
            }
        }
        // Not known: estimated from the arm's and the frames' angular speed.
        let (_, off) = calibrate(&FusionConfig::default());
        assert!(
            (off.offset_ns - clock_ns).abs() < 5_000_000,
            "{}",
            off.offset_ns
        );
        assert!(off.correlation > 0.9);
    }
}
