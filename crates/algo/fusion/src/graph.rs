//! The pose graph of the paper (§4), built from registration edges and the
//! calibrated sensor setup, solved robustly with Levenberg-Marquardt:
//! 1. variables: one `world_from_camera` per frame; with IMU a velocity per
//!    frame, one bias and `imu_from_camera`; with the arm `flange_from_camera`,
//!    `world_from_base` (held at identity: the world is the base) and the clock
//!    offset;
//! 2. registration edges (`BetweenSe3`, Cauchy kernel), IMU edges between
//!    adjacent frames, robot pose factors for every frame inside the joint log;
//! 3. solve, drop registration edges whose error is far above the median,
//!    solve again.

use crate::FusionError;
use crate::config::FusionConfig;
use crate::edges::{EdgeKind, RegistrationEdge};
use crate::factors::{GravityMagnitudeFactor, ImuFactor, RobotPoseFactor, RobotSample};
use crate::joint_track::JointTrack;
use crate::result::{Calibration, EdgeStats, FrameSigma, FusionResult, StageSeconds};
use f2e_geom::{Se3, Vec3, Vec6};
use f2e_imu::{ImuBias, ImuMeasurement, PreintegrationParams, preintegrate_between};
use f2e_solver::{
    BetweenSe3, FactorId, LmConfig, PriorSe3, PriorVector, Problem, RobustKernel, SolveReport,
    VarId, VarKey, levenberg_marquardt, marginal_covariances,
};
use nalgebra::DMatrix;
use std::sync::Arc;

/// The IMU after calibration.
#[derive(Clone, Debug)]
pub struct ImuSetup {
    /// Samples with timestamps moved onto the frames' clock.
    pub samples: Vec<ImuMeasurement>,
    /// Initial `imu_from_camera` (closed-form rotation, zero lever arm).
    pub imu_from_camera: Se3,
    /// Gravity in the world frame, m/s².
    pub gravity_in_world: Vec3,
}

/// The arm after calibration.
#[derive(Clone, Debug)]
pub struct RobotSetup {
    /// The joint log.
    pub track: Arc<JointTrack>,
    /// Initial `flange_from_camera` (closed-form hand-eye).
    pub flange_from_camera: Se3,
    /// Initial joint-log clock offset (`t_arm = t_frame + offset`), ns.
    pub clock_offset_ns: i64,
}

/// Everything the graph needs besides the registration edges.
#[derive(Clone, Debug)]
pub struct GraphSetup {
    /// Frame timestamps, ns.
    pub frame_timestamps_ns: Vec<i64>,
    /// Initial `world_from_camera` per frame.
    pub initial_world_from_camera: Vec<Se3>,
    /// IMU, if used.
    pub imu: Option<ImuSetup>,
    /// Arm, if used.
    pub robot: Option<RobotSetup>,
    /// Calibration found before the graph (offsets, correlations).
    pub calibration: Calibration,
}

struct Vars {
    poses: Vec<VarId<Se3>>,
    velocities: Vec<VarId<Vec3>>,
    bias: Option<VarId<Vec6>>,
    imu_from_camera: Option<VarId<Se3>>,
    gravity_in_world: Option<VarId<Vec3>>,
    flange_from_camera: Option<VarId<Se3>>,
    world_from_base: Option<VarId<Se3>>,
    clock_offset_s: Option<VarId<f64>>,
}

/// Builds and solves the graph.
pub fn solve_graph(
    setup: &GraphSetup,
    edges: &[RegistrationEdge],
    config: &FusionConfig,
) -> Result<FusionResult, FusionError> {
    solve_graph_to(
        setup,
        edges,
        config,
        LmConfig::default().relative_cost_tolerance,
        true,
    )
}

/// [`solve_graph`] with each Levenberg-Marquardt run stopping when an
/// accepted step lowers the cost by less than `relative_cost_tolerance`,
/// and the calibration's sigmas (a factorisation more) only when asked.
pub(crate) fn solve_graph_to(
    setup: &GraphSetup,
    edges: &[RegistrationEdge],
    config: &FusionConfig,
    relative_cost_tolerance: f64,
    with_sigmas: bool,
) -> Result<FusionResult, FusionError> {
    config.validate()?;
    let n = setup.frame_timestamps_ns.len();
    if setup.initial_world_from_camera.len() != n || n < 2 {
        return Err(FusionError::BadInput(format!(
            "{n} timestamps and {} initial poses",
            setup.initial_world_from_camera.len()
        )));
    }
    let mut warnings = Vec::new();
    let mut stats = EdgeStats::default();
    let mut problem = Problem::new();
    let vars = add_variables(&mut problem, setup);
    let reg_ids = add_registration_edges(&mut problem, &vars, edges, config, &mut stats)?;
    if let Some(imu) = &setup.imu {
        stats.imu = add_imu_edges(&mut problem, &vars, setup, imu, config, &mut warnings)?;
    }
    if let Some(robot) = &setup.robot {
        stats.robot = add_robot_factors(&mut problem, &vars, setup, robot, config)?;
    }
    let lm = LmConfig {
        max_iterations: config.max_iterations,
        relative_cost_tolerance,
        ..LmConfig::default()
    };
    let mut report = levenberg_marquardt(&mut problem, &lm)?;
    let rejected = reject_outliers(&mut problem, &reg_ids, config)?;
    if !rejected.is_empty() {
        stats.rejected_outliers = rejected.len();
        report = merge(report, levenberg_marquardt(&mut problem, &lm)?);
    }
    if !report.converged {
        warnings.push(format!(
            "pose graph stopped without converging ({:?})",
            report.termination
        ));
    }
    let kept: Vec<RegistrationEdge> = edges
        .iter()
        .zip(&reg_ids)
        .filter(|(_, id)| problem.is_active(**id))
        .map(|(e, _)| e.clone())
        .collect();
    collect(
        &problem,
        &vars,
        setup,
        config,
        with_sigmas,
        report,
        stats,
        kept,
        warnings,
    )
}

fn add_variables(problem: &mut Problem, setup: &GraphSetup) -> Vars {
    let poses: Vec<VarId<Se3>> = setup
        .initial_world_from_camera
        .iter()
        .map(|p| problem.add_variable(*p))
        .collect();
    let mut vars = Vars {
        poses,
        velocities: Vec::new(),
        bias: None,
        imu_from_camera: None,
        gravity_in_world: None,
        flange_from_camera: None,
        world_from_base: None,
        clock_offset_s: None,
    };
    if let Some(imu) = &setup.imu {
        let (t, p) = (&setup.frame_timestamps_ns, &setup.initial_world_from_camera);
        let n = t.len();
        vars.velocities = (0..n)
            .map(|i| {
                let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
                let dt = (t[b] - t[a]) as f64 * 1e-9;
                let v = if dt > 0.0 {
                    (p[b].translation - p[a].translation) / dt
                } else {
                    Vec3::zeros()
                };
                problem.add_variable(v)
            })
            .collect();
        vars.bias = Some(problem.add_variable(Vec6::zeros()));
        vars.imu_from_camera = Some(problem.add_variable(imu.imu_from_camera));
        vars.gravity_in_world = Some(problem.add_variable(imu.gravity_in_world));
    }
    if let Some(robot) = &setup.robot {
        vars.flange_from_camera = Some(problem.add_variable(robot.flange_from_camera));
        let wb = problem.add_variable(Se3::identity());
        problem.set_constant(wb);
        vars.world_from_base = Some(wb);
        vars.clock_offset_s = Some(problem.add_variable(0.0f64));
    } else {
        problem.set_constant(vars.poses[0]);
    }
    vars
}

fn add_registration_edges(
    problem: &mut Problem,
    vars: &Vars,
    edges: &[RegistrationEdge],
    config: &FusionConfig,
    stats: &mut EdgeStats,
) -> Result<Vec<FactorId>, FusionError> {
    let mut ids = Vec::with_capacity(edges.len());
    for e in edges {
        if e.i >= vars.poses.len() || e.j >= vars.poses.len() || e.i == e.j {
            return Err(FusionError::BadInput(format!(
                "edge ({}, {}) names a missing frame",
                e.i, e.j
            )));
        }
        let info = DMatrix::from_column_slice(6, 6, e.information.as_slice());
        let factor = BetweenSe3::new(vars.poses[e.i], vars.poses[e.j], e.camera_i_from_camera_j);
        ids.push(problem.add_factor(
            factor,
            &info,
            RobustKernel::Cauchy(config.registration_kernel_sigmas),
        )?);
        match e.kind {
            EdgeKind::Consecutive => stats.consecutive += 1,
            EdgeKind::Group => stats.group += 1,
            EdgeKind::LoopClosure => stats.loop_closure += 1,
        }
    }
    Ok(ids)
}

fn add_imu_edges(
    problem: &mut Problem,
    vars: &Vars,
    setup: &GraphSetup,
    imu: &ImuSetup,
    config: &FusionConfig,
    warnings: &mut Vec<String>,
) -> Result<usize, FusionError> {
    let (Some(bias), Some(y)) = (vars.bias, vars.imu_from_camera) else {
        return Ok(0);
    };
    let params = PreintegrationParams::with_gravity(imu.gravity_in_world);
    let t = &setup.frame_timestamps_ns;
    let mut count = 0;
    for i in 0..t.len() - 1 {
        let pim =
            match preintegrate_between(&imu.samples, t[i], t[i + 1], &params, &ImuBias::zero()) {
                Ok(p) => p,
                Err(e) => {
                    warnings.push(format!("no IMU edge between frames {i} and {}: {e}", i + 1));
                    continue;
                }
            };
        let cov = DMatrix::from_column_slice(9, 9, pim.covariance().as_slice())
            + DMatrix::identity(9, 9) * 1e-12;
        let Some(info) = cov.try_inverse() else {
            warnings.push(format!(
                "singular IMU covariance between frames {i} and {}",
                i + 1
            ));
            continue;
        };
        let info = (&info + info.transpose()) * 0.5;
        let factor = ImuFactor {
            pose_i: vars.poses[i],
            vel_i: vars.velocities[i],
            pose_j: vars.poses[i + 1],
            vel_j: vars.velocities[i + 1],
            bias,
            imu_from_camera: y,
            gravity_in_world: vars.gravity_in_world,
            pim,
        };
        problem.add_factor(factor, &info, RobustKernel::None)?;
        count += 1;
    }
    let bias_sigmas = Vec6::new(
        config.accel_bias_prior_sigma_mps2,
        config.accel_bias_prior_sigma_mps2,
        config.accel_bias_prior_sigma_mps2,
        config.gyro_bias_prior_sigma_radps,
        config.gyro_bias_prior_sigma_radps,
        config.gyro_bias_prior_sigma_radps,
    );
    problem.add_factor(
        PriorVector::new(bias, Vec6::zeros()),
        &diag_information(&bias_sigmas),
        RobustKernel::None,
    )?;
    // Gravity: its magnitude is known; its direction is refined around the
    // closed-form estimate, which an accelerometer bias tilts (a 0.1 m/s²
    // bias tilts it by 0.6°) and which the device's rotation during the scan
    // separates from the bias.
    if let Some(g) = vars.gravity_in_world {
        problem.add_factor(
            GravityMagnitudeFactor {
                gravity_in_world: g,
                magnitude_mps2: imu.gravity_in_world.norm(),
            },
            &DMatrix::from_element(1, 1, 1e6),
            RobustKernel::None,
        )?;
        let s = config.gravity_direction_prior_sigma_rad * imu.gravity_in_world.norm();
        problem.add_factor(
            PriorVector::new(g, imu.gravity_in_world),
            &(DMatrix::identity(3, 3) / (s * s)),
            RobustKernel::None,
        )?;
    }
    let s = (
        config.imu_lever_arm_prior_sigma_m,
        config.imu_rotation_prior_sigma_rad,
    );
    let extrinsic_sigmas = Vec6::new(s.0, s.0, s.0, s.1, s.1, s.1);
    let prior = Se3::new(imu.imu_from_camera.rotation, Vec3::zeros());
    problem.add_factor(
        PriorSe3::new(y, prior),
        &diag_information(&extrinsic_sigmas),
        RobustKernel::None,
    )?;
    Ok(count)
}

fn add_robot_factors(
    problem: &mut Problem,
    vars: &Vars,
    setup: &GraphSetup,
    robot: &RobotSetup,
    config: &FusionConfig,
) -> Result<usize, FusionError> {
    let (Some(x), Some(wb), Some(tau)) = (
        vars.flange_from_camera,
        vars.world_from_base,
        vars.clock_offset_s,
    ) else {
        return Ok(0);
    };
    if !config.refine_clock_offset || config.known_joint_clock_offset_ns.is_some() {
        problem.set_constant(tau);
    }
    let (st, sr) = (
        config.robot_translation_sigma_m,
        config.robot_rotation_sigma_rad,
    );
    let floor = nalgebra::SMatrix::<f64, 6, 6>::from_diagonal(&Vec6::new(
        st * st,
        st * st,
        st * st,
        sr * sr,
        sr * sr,
        sr * sr,
    ));
    let camera_from_flange_ad = robot.flange_from_camera.inverse().adjoint();
    let sq = config.robot_joint_sigma_rad;
    let mut count = 0;
    for (i, &t) in setup.frame_timestamps_ns.iter().enumerate() {
        let frame_time_s = robot.track.relative_s(t + robot.clock_offset_ns);
        if !robot.track.contains(frame_time_s) {
            continue;
        }
        // Joint noise through the kinematics: F(q + dq) = F exp(J dq), so the
        // camera pose moves by exp(Ad(X⁻¹) J dq); its covariance is strongly
        // correlated (a base-joint error swings the camera about the base), which
        // an isotropic model throws away. Plus the isotropic floor.
        let q = robot.track.joints_at(frame_time_s);
        let a = camera_from_flange_ad * robot.track.model().jacobian(&q);
        let cov = a * a.transpose() * (sq * sq) + floor;
        let Some(info6) = cov.try_inverse() else {
            continue;
        };
        let info6 = (info6 + info6.transpose()) * 0.5;
        let info = DMatrix::from_column_slice(6, 6, info6.as_slice());
        let factor = RobotPoseFactor {
            pose: vars.poses[i],
            world_from_base: wb,
            flange_from_camera: x,
            clock_offset_s: tau,
            sample: RobotSample {
                track: robot.track.clone(),
                frame_time_s,
            },
        };
        problem.add_factor(factor, &info, RobustKernel::Huber(3.0))?;
        count += 1;
    }
    Ok(count)
}

/// Deactivates registration edges with `χ² > max(ratio · median, 3²·6)`.
fn reject_outliers(
    problem: &mut Problem,
    ids: &[FactorId],
    config: &FusionConfig,
) -> Result<Vec<FactorId>, FusionError> {
    if ids.len() < 4 {
        return Ok(Vec::new());
    }
    let chi2: Vec<f64> = ids
        .iter()
        .map(|id| problem.factor_chi2(*id))
        .collect::<Result<_, _>>()?;
    let mut sorted = chi2.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let threshold = (config.outlier_chi2_ratio * median).max(54.0);
    let mut rejected = Vec::new();
    for (id, c) in ids.iter().zip(chi2) {
        if c > threshold {
            problem.set_active(*id, false)?;
            rejected.push(*id);
        }
    }
    Ok(rejected)
}

fn merge(first: SolveReport, second: SolveReport) -> SolveReport {
    SolveReport {
        iterations: first.iterations + second.iterations,
        accepted_steps: first.accepted_steps + second.accepted_steps,
        initial_cost: first.initial_cost,
        time_s: first.time_s + second.time_s,
        ..second
    }
}

fn diag_information(sigmas: &Vec6) -> DMatrix<f64> {
    DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        6,
        sigmas.iter().map(|s| 1.0 / (s * s)),
    ))
}

/// The calibration's one-sigma uncertainties from the graph's marginal
/// covariances at the solution; left `None` where the Hessian is singular.
/// No sigma for the arm's clock offset: the graph holds the IMU time offset
/// fixed, and the arm's clock error follows that offset's error one to one
/// (both are tied to the frames only through the registration), so its
/// marginal (0.58 ms on the 96 recordings) understated its errors (1.4 ms
/// RMS).
fn add_sigmas(problem: &Problem, vars: &Vars, calibration: &mut Calibration) {
    let sqrt_diag = |m: &DMatrix<f64>, from: usize| {
        Vec3::new(
            m[(from, from)].max(0.0).sqrt(),
            m[(from + 1, from + 1)].max(0.0).sqrt(),
            m[(from + 2, from + 2)].max(0.0).sqrt(),
        )
    };
    let mut keys = Vec::new();
    keys.extend(vars.imu_from_camera.map(VarKey::from));
    keys.extend(vars.flange_from_camera.map(VarKey::from));
    if keys.is_empty() {
        return;
    }
    let covariances = match marginal_covariances(problem, &keys) {
        Ok(c) => c,
        Err(e) => {
            tracing::warn!("calibration uncertainties not computed: {e}");
            return;
        }
    };
    let mut covariances = covariances.iter();
    if vars.imu_from_camera.is_some() {
        calibration.imu_from_camera_rotation_sigma_rad =
            covariances.next().map(|m| sqrt_diag(m, 3));
    }
    if vars.flange_from_camera.is_some() {
        calibration.flange_from_camera_sigma = covariances.next().map(|m| FrameSigma {
            translation_m: sqrt_diag(m, 0),
            rotation_rad: sqrt_diag(m, 3),
        });
    }
}

#[allow(clippy::too_many_arguments)]
fn collect(
    problem: &Problem,
    vars: &Vars,
    setup: &GraphSetup,
    config: &FusionConfig,
    with_sigmas: bool,
    report: SolveReport,
    edges: EdgeStats,
    registration_edges: Vec<RegistrationEdge>,
    mut warnings: Vec<String>,
) -> Result<FusionResult, FusionError> {
    let world_from_camera = vars
        .poses
        .iter()
        .map(|id| problem.value(*id).copied())
        .collect::<Result<Vec<_>, _>>()?;
    let mut calibration = setup.calibration.clone();
    if let (Some(b), Some(y)) = (vars.bias, vars.imu_from_camera) {
        let bias = problem.value(b)?;
        calibration.accel_bias_mps2 = Some(bias.fixed_rows::<3>(0).into_owned());
        calibration.gyro_bias_radps = Some(bias.fixed_rows::<3>(3).into_owned());
        calibration.imu_from_camera = Some(*problem.value(y)?);
    }
    if let Some(g) = vars.gravity_in_world {
        calibration.gravity_in_world_mps2 = Some(*problem.value(g)?);
    }
    if let (Some(x), Some(wb), Some(tau), Some(robot)) = (
        vars.flange_from_camera,
        vars.world_from_base,
        vars.clock_offset_s,
        &setup.robot,
    ) {
        calibration.flange_from_camera = Some(*problem.value(x)?);
        calibration.world_from_base = Some(*problem.value(wb)?);
        calibration.joints_clock_offset_ns =
            Some(robot.clock_offset_ns + (problem.value(tau)? * 1e9).round() as i64);
    }
    if with_sigmas {
        add_sigmas(problem, vars, &mut calibration);
    }
    if let Some(s) = calibration.imu_from_camera_rotation_sigma_rad
        && s.max() > config.imu_rotation_sigma_warning_rad
    {
        let axis = ["x", "y", "z"][s.imax()];
        warnings.push(format!(
            "camera-IMU rotation about the camera's {axis} axis known to {:.2} deg only (one sigma): \
             the phone turned mostly about that axis; turn it about a second axis too (tilt or roll) while sweeping",
            s.max().to_degrees()
        ));
    }
    let velocities_mps = if vars.velocities.is_empty() {
        None
    } else {
        Some(
            vars.velocities
                .iter()
                .map(|id| problem.value(*id).copied())
                .collect::<Result<Vec<_>, _>>()?,
        )
    };
    Ok(FusionResult {
        world_from_camera,
        velocities_mps,
        calibration,
        report,
        edges,
        registration_edges,
        warnings,
        stage_seconds: StageSeconds::default(),
    })
}
