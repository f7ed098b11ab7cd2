//! End-to-end checks on simulated recordings: trajectory accuracy against the
//! ground truth (ATE after Umeyama alignment) and recovered calibration.
//! The full ablation table over seeds is the ignored `ablation_table` test:
//! `cargo test -p f2e_fusion --release --test sim -- --ignored --nocapture`.
#![allow(clippy::unwrap_used)]

use f2e_fusion::{FusionConfig, FusionInput, FusionResult, JointMeasurement, fuse};
use f2e_geom::Se3;
use f2e_imu::ImuMeasurement;
use f2e_io::Capture;
use f2e_register::{
    DepthToCloudConfig, PreparedCloud, RegistrationConfig, depth_to_cloud, prepare,
};
use f2e_robot::RobotModel;
use f2e_sim::{GroundTruthData, SimConfig, simulate_in_memory};

struct Run {
    result: FusionResult,
    truth: GroundTruthData,
    ate_m: f64,
}

fn sim_config(capture: Capture, card: bool, seed: u64, frames: u32) -> SimConfig {
    let mut cfg = match capture {
        Capture::Robot => SimConfig::robot_default(seed),
        Capture::Hand => SimConfig::hand_default(seed),
    };
    cfg.frames = frames;
    cfg.feature_card = card;
    cfg.camera.width = 320;
    cfg.camera.height = 240;
    cfg.imu.time_offset_ns = 25_000_000;
    cfg
}

fn clouds(rec: &f2e_io::Recording, reg: &RegistrationConfig) -> Vec<PreparedCloud> {
    use rayon::prelude::*;
    rec.frames
        .par_iter()
        .map(|f| {
            let c = depth_to_cloud(
                &f.depth.depth_m,
                f.depth.width,
                f.depth.height,
                &f.camera,
                None,
                &DepthToCloudConfig::default(),
            )
            .unwrap();
            prepare(c, reg).unwrap()
        })
        .collect()
}

fn run_on(
    rec: &f2e_io::Recording,
    truth: GroundTruthData,
    prepared: &[PreparedCloud],
    fusion: &FusionConfig,
) -> Run {
    let reg = RegistrationConfig::default();
    let times: Vec<i64> = rec.frames.iter().map(|f| f.timestamp_ns).collect();
    let imu: Vec<ImuMeasurement> = rec
        .imu
        .iter()
        .map(|s| ImuMeasurement::new(s.timestamp_ns, s.accel_mps2, s.gyro_radps))
        .collect();
    let joints: Option<Vec<JointMeasurement>> = rec.joints.as_ref().map(|js| {
        js.iter()
            .map(|j| JointMeasurement {
                timestamp_ns: j.timestamp_ns,
                joints_rad: j.joints_rad,
            })
            .collect()
    });
    let input = FusionInput {
        frame_timestamps_ns: &times,
        clouds: prepared,
        imu: &imu,
        joints: joints.as_deref().map(|j| (j, RobotModel::Ned)),
    };
    let result = fuse(&input, &reg, fusion).unwrap();
    let gt: Vec<Se3> = truth.world_from_camera.iter().map(|(_, p)| *p).collect();
    let (errors, _) = f2e_eval::ate(&result.world_from_camera, &gt).unwrap();
    let ate_m = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    Run {
        result,
        truth,
        ate_m,
    }
}

fn sources(imu: bool, robot: bool) -> FusionConfig {
    FusionConfig {
        use_imu: imu,
        use_robot: robot,
        ..FusionConfig::default()
    }
}

#[test]
#[ignore = "slow (minutes on 2 shared cores); run with --ignored"]
fn robot_scan_fuses_and_calibrates() {
    let (rec, truth) = simulate_in_memory(&sim_config(Capture::Robot, false, 3, 40)).unwrap();
    let prepared = clouds(&rec, &RegistrationConfig::default());
    let vision = run_on(&rec, truth.clone(), &prepared, &sources(false, false));
    let all = run_on(&rec, truth, &prepared, &sources(true, true));
    eprintln!(
        "robot: vision ATE {:.4} mm, all {:.4} mm",
        vision.ate_m * 1e3,
        all.ate_m * 1e3
    );
    eprintln!("{:#?}", all.result.calibration);
    let c = &all.result.calibration;
    let x_true = all.truth.flange_from_camera.unwrap();
    let x = c.flange_from_camera.unwrap();
    let dx = x_true.inverse() * x;
    eprintln!(
        "hand-eye error {:.3} deg {:.3} mm",
        dx.rotation.angle().to_degrees(),
        dx.translation.norm() * 1e3
    );
    let y = c.imu_from_camera.unwrap();
    let dy = all.truth.imu_from_camera.rotation.inverse() * y.rotation;
    eprintln!(
        "camera-imu rotation error {:.3} deg",
        dy.angle().to_degrees()
    );
    let clock_true = all.truth.truth["joints_clock_offset_ns"].as_i64().unwrap();
    let imu_true = all.truth.truth["imu_time_offset_ns"].as_i64().unwrap();
    eprintln!(
        "clock offset error {:.3} ms, imu offset error {:.3} ms",
        (c.joints_clock_offset_ns.unwrap() - clock_true) as f64 * 1e-6,
        (c.imu_time_offset_ns.unwrap() - imu_true) as f64 * 1e-6
    );
    assert!(all.result.edges.robot > 30);
    assert!(all.ate_m < 1e-3, "ATE {} m", all.ate_m);
    assert!(dx.rotation.angle().to_degrees() < 1.0 && dx.translation.norm() < 3e-3);
    assert!(((c.joints_clock_offset_ns.unwrap() - clock_true) as f64).abs() < 10e6);
}

#[test]
#[ignore = "slow (minutes on 2 shared cores); run with --ignored"]
fn hand_scan_fuses_with_imu() {
    let (rec, truth) = simulate_in_memory(&sim_config(Capture::Hand, false, 5, 40)).unwrap();
    let prepared = clouds(&rec, &RegistrationConfig::default());
    let vision = run_on(&rec, truth.clone(), &prepared, &sources(false, false));
    let imu = run_on(&rec, truth, &prepared, &sources(true, false));
    eprintln!(
        "hand: vision ATE {:.4} mm, vision+imu {:.4} mm",
        vision.ate_m * 1e3,
        imu.ate_m * 1e3
    );
    eprintln!("{:?}", imu.result.edges);
    let dy = imu.truth.imu_from_camera.rotation.inverse()
        * imu.result.calibration.imu_from_camera.unwrap().rotation;
    eprintln!(
        "camera-imu rotation error {:.3} deg",
        dy.angle().to_degrees()
    );
    assert!(imu.result.edges.imu > 30);
    assert!(imu.ate_m < 2e-3, "ATE {} m", imu.ate_m);
    assert!(dy.angle().to_degrees() < 1.0);
}

/// Prints the ablation table (ATE RMSE, mm) over seeds for the four capture kinds.
#[test]
#[ignore = "slow: the measurement behind the closing note"]
fn ablation_table() {
    let seeds: Vec<u64> = std::env::var("F2E_SEEDS")
        .ok()
        .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| vec![1, 2, 3]);
    let frames: u32 = std::env::var("F2E_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    println!("| capture | seed | vision | vision+IMU | vision+robot | all |");
    println!("|---|---|---|---|---|---|");
    for (capture, card) in [
        (Capture::Robot, false),
        (Capture::Robot, true),
        (Capture::Hand, false),
        (Capture::Hand, true),
    ] {
        for &seed in &seeds {
            let (rec, truth) =
                simulate_in_memory(&sim_config(capture, card, seed, frames)).unwrap();
            let prepared = clouds(&rec, &RegistrationConfig::default());
            let mut row = Vec::new();
            for (imu, robot) in [(false, false), (true, false), (false, true), (true, true)] {
                if robot && capture == Capture::Hand {
                    row.push("-".to_string());
                    continue;
                }
                let t = std::time::Instant::now();
                let r = run_on(&rec, truth.clone(), &prepared, &sources(imu, robot));
                row.push(format!(
                    "{:.3} ({:.1}s)",
                    r.ate_m * 1e3,
                    t.elapsed().as_secs_f64()
                ));
            }
            println!(
                "| {:?}{} | {seed} | {} |",
                capture,
                if card { "+card" } else { "" },
                row.join(" | ")
            );
        }
    }
}

/// The IMU time offset comes out within 3 ms of the truth (25 ms) on a short
/// hand scan, where the angular-speed correlation alone is often 10 ms off:
/// the graph-cost profile over the offset is what gets it there.
#[test]
fn hand_scan_recovers_imu_time_offset() {
    let (rec, truth) = simulate_in_memory(&sim_config(Capture::Hand, false, 2, 40)).unwrap();
    let prepared = clouds(&rec, &RegistrationConfig::default());
    let imu_true = truth.truth["imu_time_offset_ns"].as_i64().unwrap();
    let correlation_only = run_on(
        &rec,
        truth.clone(),
        &prepared,
        &FusionConfig {
            use_robot: false,
            imu_offset_profile_range_s: 0.0,
            ..FusionConfig::default()
        },
    );
    let profiled = run_on(&rec, truth, &prepared, &sources(true, false));
    let err_ms =
        |r: &Run| (r.result.calibration.imu_time_offset_ns.unwrap() - imu_true) as f64 * 1e-6;
    eprintln!(
        "IMU offset error: correlation {:.2} ms (ATE {:.3} mm), graph profile {:.2} ms (ATE {:.3} mm)",
        err_ms(&correlation_only),
        correlation_only.ate_m * 1e3,
        err_ms(&profiled),
        profiled.ate_m * 1e3
    );
    assert!(
        err_ms(&profiled).abs() < 3.0,
        "offset error {} ms",
        err_ms(&profiled)
    );
    assert!(profiled.ate_m < 0.6e-3, "ATE {} m", profiled.ate_m);
}

/// A robot scan whose IMU axes misread (gyro 0.5 / -0.4 / 0.3 %,
/// accelerometer 1 / -0.8 / 0.6 %): the calibration finds the errors on the
/// axes the sweep determines (measured: the accelerometer's x, 1.08 %; a
/// 6 s sweep determines no gyro axis well enough), and the trajectory is
/// better for correcting them (0.62 -> 0.18 mm). About 7 s in release.
#[test]
fn robot_scan_calibrates_imu_scale_factors() {
    let mut cfg = sim_config(Capture::Robot, false, 7, 60);
    cfg.imu.gyro_scale_error = [0.005, -0.004, 0.003];
    cfg.imu.accel_scale_error = [0.01, -0.008, 0.006];
    let (rec, truth) = simulate_in_memory(&cfg).unwrap();
    let prepared = clouds(&rec, &RegistrationConfig::default());
    let asked = FusionConfig {
        estimate_gyro_scale: true,
        estimate_accel_scale: true,
        ..sources(true, true)
    };
    let estimated = run_on(&rec, truth.clone(), &prepared, &asked);
    // The default leaves the scale factors alone.
    let ignored = sources(true, true);
    assert!(!ignored.estimate_gyro_scale && !ignored.estimate_accel_scale);
    let ignored = run_on(&rec, truth, &prepared, &ignored);
    let left_alone = &ignored.result.calibration;
    assert!(
        [left_alone.gyro_scale_error, left_alone.accel_scale_error]
            .iter()
            .all(|s| s.is_none_or(|v| v.iter().all(|x| *x == 0.0))),
        "scale factors corrected by default: {left_alone:?}"
    );
    let c = &estimated.result.calibration;
    let (g, a) = (c.gyro_scale_error.unwrap(), c.accel_scale_error.unwrap());
    eprintln!(
        "ATE {:.4} mm corrected, {:.4} mm not; gyro {g:?}, accel {a:?}",
        estimated.ate_m * 1e3,
        ignored.ate_m * 1e3
    );
    // Each axis is either left alone (0) or found within 0.2 %.
    for (est, truth) in [
        (g, cfg.imu.gyro_scale_error),
        (a, cfg.imu.accel_scale_error),
    ] {
        for k in 0..3 {
            assert!(
                est[k] == 0.0 || (est[k] - truth[k]).abs() < 2e-3,
                "axis {k}: {est:?}"
            );
        }
    }
    assert!(g.iter().chain(a.iter()).any(|v| *v != 0.0), "nothing found");
    assert!(
        estimated.ate_m < 0.5 * ignored.ate_m,
        "{} vs {}",
        estimated.ate_m,
        ignored.ate_m
    );
}

/// The camera-IMU rotation's sigma says what the sweep determined: a
/// free-hand arc with no angular wobble turns the phone about one axis (the
/// closed form then takes the nearest axis-aligned mounting about it, and
/// the IMU is used), which leaves the rotation about that axis poorly known
/// (a wide sigma and the warning), while the same arc with 10 degrees of
/// wobble pins it; the estimate's error stays within a few sigma either
/// way. About 7 s in release.
#[test]
fn a_one_axis_sweep_leaves_the_camera_imu_rotation_about_it_uncertain() {
    let sigma_and_error = |wobble_deg: f64| {
        let mut cfg = sim_config(Capture::Hand, false, 4, 30);
        cfg.trajectory.wobble_deg = wobble_deg;
        cfg.trajectory.tremor_deg = 0.0;
        let (rec, truth) = simulate_in_memory(&cfg).unwrap();
        let prepared = clouds(&rec, &RegistrationConfig::default());
        let run = run_on(&rec, truth, &prepared, &sources(true, false));
        let c = &run.result.calibration;
        eprintln!(
            "warnings {:?} edges {:?}",
            run.result.warnings, run.result.edges
        );
        let sigma = c.imu_from_camera_rotation_sigma_rad.unwrap();
        let error = (run.truth.imu_from_camera.rotation.inverse()
            * c.imu_from_camera.unwrap().rotation)
            .log();
        let warned = run
            .result
            .warnings
            .iter()
            .any(|w| w.contains("camera-IMU rotation about"));
        eprintln!(
            "wobble {wobble_deg} deg: sigma {:?} deg, error {:?} deg, warned {warned}, ATE {:.3} mm",
            sigma.map(f64::to_degrees),
            error.map(f64::to_degrees),
            run.ate_m * 1e3
        );
        (sigma, error, warned)
    };
    let (flat, flat_error, flat_warned) = sigma_and_error(0.0);
    let (wobbly, wobbly_error, wobbly_warned) = sigma_and_error(10.0);
    // The sweep turns about the camera's x axis.
    assert!(flat.x > 3.0 * flat.y.max(flat.z), "{flat:?}");
    assert!(flat.x > 2.0 * wobbly.x, "{flat:?} vs {wobbly:?}");
    assert!(flat_warned && !wobbly_warned);
    for (e, s) in [(flat_error, flat), (wobbly_error, wobbly)] {
        for a in 0..3 {
            assert!(e[a].abs() < 4.0 * s[a], "axis {a}: error {e:?} sigma {s:?}");
        }
    }
}
