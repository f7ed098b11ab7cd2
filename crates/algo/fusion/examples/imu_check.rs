//! The simulator's IMU against its own ground truth, through the reader's
//! conventions and f2e_imu's preintegration: for frame pairs `--gap` frames
//! apart, the preintegrated rotation, velocity and position (with the true
//! biases) against the true motion of the IMU body (true poses, true
//! `imu_from_camera`, velocities by central differences at a high frame rate).
//!
//! ```text
//! cargo run --release -p f2e_fusion --example imu_check -- [--capture robot|hand] [--gap 10] [--offset-ms 0] [--sim-offset-ms 0]
//! ```
#![allow(clippy::unwrap_used, clippy::expect_used)]

use f2e_geom::{Se3, Vec3};
use f2e_imu::{ImuBias, ImuMeasurement, PreintegrationParams, preintegrate_between};
use f2e_sim::{SimConfig, simulate_in_memory};

#[path = "common/args.rs"]
mod args;
use args::arg;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let capture = arg(&args, "--capture", "robot".to_string());
    let gap: usize = arg(&args, "--gap", 10);
    let offset_ms: f64 = arg(&args, "--offset-ms", 0.0);
    let mut sim = if capture == "hand" {
        SimConfig::hand_default(3)
    } else {
        SimConfig::robot_default(3)
    };
    // A fast, tiny camera: the frames only carry timestamps and true poses.
    sim.camera.width = 160;
    sim.camera.height = 120;
    sim.camera.frame_rate_hz = 100.0;
    sim.frames = 300;
    sim.trajectory.arc_deg *= 0.3;
    sim.imu.time_offset_ns = (arg(&args, "--sim-offset-ms", 0.0) * 1e6) as i64;
    let (rec, gt) = simulate_in_memory(&sim).expect("simulation");
    let imu: Vec<ImuMeasurement> = rec
        .imu
        .iter()
        .map(|s| ImuMeasurement::new(s.timestamp_ns, s.accel_mps2, s.gyro_radps))
        .collect();
    let camera_from_imu = gt.imu_from_camera.inverse();
    let world_from_imu: Vec<Se3> = gt
        .world_from_camera
        .iter()
        .map(|(_, p)| *p * camera_from_imu)
        .collect();
    let times: Vec<i64> = rec.frames.iter().map(|f| f.timestamp_ns).collect();
    let n = times.len();
    let vel = |k: usize| -> Vec3 {
        let dt = (times[k + 1] - times[k - 1]) as f64 * 1e-9;
        (world_from_imu[k + 1].translation - world_from_imu[k - 1].translation) / dt
    };
    let g = Vec3::new(0.0, 0.0, -sim.imu.gravity_mps2);
    let params = PreintegrationParams::with_gravity(g);
    let bias_at = |t: i64| {
        let b = gt
            .imu_biases
            .iter()
            .min_by_key(|(tb, _, _)| (tb - t).abs())
            .unwrap();
        ImuBias::new(b.1, b.2)
    };
    println!(
        "world gravity assumed {g:?}; imu_from_camera {:?}",
        gt.imu_from_camera
    );
    let (mut er, mut ev, mut ep) = (Vec::new(), Vec::new(), Vec::new());
    let shift = (offset_ms * 1e6) as i64;
    for i in (1..n - gap - 1).step_by(gap) {
        let j = i + gap;
        let pim = preintegrate_between(
            &imu,
            times[i] + shift,
            times[j] + shift,
            &params,
            &bias_at(times[i]),
        )
        .expect("preintegration");
        let (wi, wj) = (world_from_imu[i], world_from_imu[j]);
        let dt = pim.delta_t_s();
        let (vi, vj) = (vel(i), vel(j));
        let r_true = wi.rotation.inverse() * wj.rotation;
        let v_true = wi.rotation.inverse() * (vj - vi - g * dt);
        let p_true = wi.rotation.inverse()
            * (wj.translation - wi.translation - vi * dt - g * (0.5 * dt * dt));
        let dr = (r_true.inverse() * pim.delta_rotation())
            .log()
            .norm()
            .to_degrees();
        let dv = (pim.delta_velocity() - v_true).norm();
        let dp = (pim.delta_position() - p_true).norm();
        er.push(dr);
        ev.push(dv);
        ep.push(dp);
        if i < 5 * gap {
            println!(
                "pair {i}->{j}: dR err {dr:.5} deg, dv err {:.3} mm/s (|dv| {:.1} mm/s), dp err {:.4} mm (|dp| {:.3} mm)",
                dv * 1e3,
                v_true.norm() * 1e3,
                dp * 1e3,
                p_true.norm() * 1e3
            );
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "{} pairs {gap} frames apart ({:.0} ms): mean errors rotation {:.5} deg, velocity {:.3} mm/s, position {:.4} mm",
        er.len(),
        gap as f64 * 10.0,
        mean(&er),
        mean(&ev) * 1e3,
        mean(&ep) * 1e3
    );
}
