//! The IMU integrated between frames reproduces the true motion within its
//! noise; FK of the logged joints reproduces the camera poses (in the lab,
//! which is the head's frame while the head is still).

mod common;
use common::small;
use f2e_geom::{Se3, So3, Vec3};
use f2e_io::Recording;
use f2e_sim::ned_kinematics::ned_base_from_flange;
use f2e_sim::{GroundTruthData, SimConfig, simulate_in_memory};

fn tiny(mut cfg: SimConfig, frames: u32) -> SimConfig {
    cfg = small(cfg, frames);
    cfg.camera.width = 160;
    cfg.camera.height = 120;
    cfg.shape.ear_edge_m = 0.001;
    cfg
}

fn quiet_imu(cfg: &mut SimConfig) {
    let i = &mut cfg.imu;
    i.accel_noise_density = 0.0;
    i.gyro_noise_density = 0.0;
    i.accel_bias_random_walk = 0.0;
    i.gyro_bias_random_walk = 0.0;
}

/// Dead-reckons the IMU from rest at the first sample (the arm is still
/// before the sweep) with second-order (trapezoidal) integration, removing the
/// true biases; returns world_from_imu at every sample.
fn dead_reckon(rec: &Recording, gt: &GroundTruthData, gravity: f64) -> Vec<(i64, Se3)> {
    let imu_from_camera = gt.imu_from_camera;
    let start = gt.world_from_camera[0].1 * imu_from_camera.inverse();
    let g = Vec3::new(0.0, 0.0, -gravity);
    let mut r = start.rotation;
    let mut p = start.translation;
    let mut v = Vec3::zeros();
    let mut out = vec![(rec.imu[0].timestamp_ns, Se3::new(r, p))];
    for k in 0..rec.imu.len() - 1 {
        let (s0, s1) = (&rec.imu[k], &rec.imu[k + 1]);
        let dt = (s1.timestamp_ns - s0.timestamp_ns) as f64 * 1e-9;
        let (b0, b1) = (&gt.imu_biases[k], &gt.imu_biases[k + 1]);
        let w0 = s0.gyro_radps - b0.2;
        let w1 = s1.gyro_radps - b1.2;
        let r1 = r * So3::exp(&((w0 + w1) * 0.5 * dt));
        let a0 = r * (s0.accel_mps2 - b0.1) + g;
        let a1 = r1 * (s1.accel_mps2 - b1.1) + g;
        p += v * dt + (a0 * 2.0 + a1) * (dt * dt / 6.0);
        v += (a0 + a1) * 0.5 * dt;
        r = r1;
        out.push((s1.timestamp_ns, Se3::new(r, p)));
    }
    out
}

fn imu_errors(cfg: &SimConfig) -> (f64, f64, f64) {
    let (rec, gt) = simulate_in_memory(cfg).expect("simulate");
    let traj = dead_reckon(&rec, &gt, cfg.imu.gravity_mps2);
    let camera_from_imu = gt.imu_from_camera.inverse();
    let (mut pos, mut rot, mut rel_rot) = (0.0_f64, 0.0_f64, 0.0_f64);
    let at = |t_ns: i64| {
        traj.iter()
            .min_by_key(|(t, _)| (t - t_ns).abs())
            .map(|(_, x)| *x)
            .expect("samples")
    };
    for (k, frame) in rec.frames.iter().enumerate() {
        let truth = gt.world_from_camera[k].1 * camera_from_imu;
        let est = at(frame.timestamp_ns);
        pos = pos.max((est.translation - truth.translation).norm());
        rot = rot.max((est.rotation.inverse() * truth.rotation).angle());
        if k > 0 {
            let truth0 = gt.world_from_camera[k - 1].1 * camera_from_imu;
            let est0 = at(rec.frames[k - 1].timestamp_ns);
            let d_true = truth0.rotation.inverse() * truth.rotation;
            let d_est = est0.rotation.inverse() * est.rotation;
            rel_rot = rel_rot.max((d_est.inverse() * d_true).angle());
        }
    }
    (pos, rot, rel_rot)
}

#[test]
fn imu_integrates_to_the_true_motion() {
    // Noise-free at 1 kHz so that the test's own integration error (O(dt²)) is negligible.
    let mut cfg = tiny(SimConfig::robot_default(21), 31);
    quiet_imu(&mut cfg);
    cfg.imu.rate_hz = 1000.0;
    let (pos, rot, rel) = imu_errors(&cfg);
    assert!(
        pos < 5e-5 && rot < 5e-6 && rel < 1e-6,
        "noise-free: pos {pos} m, rot {rot} rad, frame-to-frame {rel} rad"
    );
    // With phone-grade noise: frame-to-frame rotation within ~5 σ of the gyro
    // white noise over 0.1 s, dead-reckoned position within a few σ.
    let cfg = tiny(SimConfig::robot_default(21), 31);
    let (pos, rot, rel) = imu_errors(&cfg);
    let sigma_rel = cfg.imu.gyro_noise_density * 0.1_f64.sqrt();
    assert!(
        rel < 6.0 * sigma_rel,
        "frame-to-frame rotation {rel} rad vs sigma {sigma_rel}"
    );
    assert!(rel > 0.3 * sigma_rel, "no gyro noise? {rel}");
    assert!(
        pos < 0.03 && rot < 0.003,
        "noisy: pos {pos} m, rot {rot} rad"
    );
}

#[test]
fn imu_at_rest_reads_gravity_up() {
    let mut cfg = tiny(SimConfig::robot_default(22), 3);
    quiet_imu(&mut cfg);
    let (rec, gt) = simulate_in_memory(&cfg).expect("simulate");
    // First sample: the arm is still; specific force = R^T (0, 0, +g) + bias.
    let s = &rec.imu[0];
    let r_wi = (gt.world_from_camera[0].1 * gt.imu_from_camera.inverse()).rotation;
    let f_world = r_wi * (s.accel_mps2 - gt.imu_biases[0].1);
    assert!(
        (f_world - Vec3::new(0.0, 0.0, cfg.imu.gravity_mps2)).norm() < 1e-6,
        "{f_world:?}"
    );
    assert!((s.gyro_radps - gt.imu_biases[0].2).norm() < 1e-9);
}

fn catmull_rom(samples: &[(i64, [f64; 6])], t_ns: i64) -> [f64; 6] {
    let i = samples
        .partition_point(|(t, _)| *t <= t_ns)
        .clamp(2, samples.len() - 2)
        - 1;
    let (t1, t2) = (samples[i].0, samples[i + 1].0);
    let u = (t_ns - t1) as f64 / (t2 - t1) as f64;
    let mut q = [0.0; 6];
    for (j, qj) in q.iter_mut().enumerate() {
        let (p0, p1, p2, p3) = (
            samples[i - 1].1[j],
            samples[i].1[j],
            samples[i + 1].1[j],
            samples[i + 2].1[j],
        );
        *qj = 0.5
            * (2.0 * p1
                + (-p0 + p2) * u
                + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * u * u
                + (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * u * u * u);
    }
    q
}

fn fk_errors(cfg: &SimConfig) -> (f64, f64) {
    let (rec, gt) = simulate_in_memory(cfg).expect("simulate");
    // The true joints at the frames give the poses exactly.
    let base = gt.world_from_base.expect("base");
    let flange = gt.flange_from_camera.expect("flange");
    for (q, (_, truth)) in gt
        .joints_at_frames_rad
        .as_ref()
        .expect("true joints")
        .iter()
        .zip(&gt.world_from_camera)
    {
        let est = base * ned_base_from_flange(q) * flange;
        assert!((est.translation - truth.translation).norm() < 1e-9);
        assert!((est.rotation.inverse() * truth.rotation).angle() < 1e-9);
    }
    let offset = gt.truth["joints_clock_offset_ns"].as_i64().expect("offset");
    let joints: Vec<(i64, [f64; 6])> = rec
        .joints
        .as_ref()
        .expect("joints")
        .iter()
        .map(|s| (s.timestamp_ns - offset, s.joints_rad))
        .collect();
    let (mut pos, mut rot) = (0.0_f64, 0.0_f64);
    for (frame, (_, truth)) in rec.frames.iter().zip(&gt.world_from_camera) {
        let q = catmull_rom(&joints, frame.timestamp_ns);
        let est = base * ned_base_from_flange(&q) * flange;
        pos = pos.max((est.translation - truth.translation).norm());
        rot = rot.max((est.rotation.inverse() * truth.rotation).angle());
    }
    (pos, rot)
}

#[test]
fn fk_of_logged_joints_reproduces_the_camera_poses() {
    let mut cfg = tiny(SimConfig::robot_default(23), 41);
    cfg.robot.encoder_noise_rad = 0.0;
    let (pos, rot) = fk_errors(&cfg);
    // Only the interpolation of the 10 Hz log remains.
    assert!(pos < 1e-4 && rot < 1e-3, "noise-free: {pos} m, {rot} rad");
    let cfg = tiny(SimConfig::robot_default(23), 41);
    let (pos, rot) = fk_errors(&cfg);
    assert!(
        pos < 4e-3 && rot < 0.012,
        "encoder noise: {pos} m, {rot} rad"
    );
    assert!(pos > 1e-4, "encoder noise missing? {pos}");
}

#[test]
fn an_irregular_stream_is_stamped_with_the_times_the_frames_were_taken() {
    let mut cfg = tiny(SimConfig::robot_default(29), 41);
    cfg.robot.encoder_noise_rad = 0.0;
    let (regular, _) = simulate_in_memory(&cfg).expect("simulate");
    let stamps = |r: &Recording| r.frames.iter().map(|f| f.timestamp_ns).collect::<Vec<_>>();
    let t0 = stamps(&regular);
    assert_eq!(t0.len(), 41);
    assert!(t0.windows(2).all(|w| w[1] - w[0] == 100_000_000), "{t0:?}");

    cfg.camera.frame_time_jitter_s = 0.008;
    cfg.camera.frame_drop_probability = 0.25;
    let (rec, gt) = simulate_in_memory(&cfg).expect("simulate");
    let t = stamps(&rec);
    let n = t.len();
    assert!((20..38).contains(&n), "{n} frames kept of 41");
    assert!(
        rec.frames
            .iter()
            .enumerate()
            .all(|(i, f)| f.index == i as u32)
    );
    assert_eq!(gt.world_from_camera.len(), n);
    assert!(t.windows(2).all(|w| w[1] > w[0]), "{t:?}");
    // The first and last frame are kept, within the jitter of their slots.
    assert!((t[0] - t0[0]).abs() <= 32_000_000 && (t[n - 1] - t0[40]).abs() <= 32_000_000);
    let gaps: Vec<i64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(
        gaps.iter().any(|&g| g > 170_000_000),
        "no dropped frame shows: {gaps:?}"
    );
    let off_slot = t
        .iter()
        .filter(|&&s| (s - t0[0]) % 100_000_000 != 0)
        .count();
    assert!(
        off_slot > n / 2,
        "jitter missing: {off_slot} of {n} off the 10 Hz slots"
    );
    // Each stamp is the time of its pose: the arm's joints at the stamp give it.
    let (pos, rot) = fk_errors(&cfg);
    assert!(
        pos < 1e-4 && rot < 1e-3,
        "irregular stream: {pos} m, {rot} rad"
    );
}

/// Scale-factor errors scale each axis's reading and nothing else; dropped
/// samples leave the others on their clock ticks, bias and all.
#[test]
fn imu_scale_errors_and_dropped_samples() {
    let mut cfg = tiny(SimConfig::hand_default(24), 5);
    quiet_imu(&mut cfg);
    cfg.imu.gyro_bias_sigma_radps = 0.0;
    cfg.imu.accel_bias_sigma_mps2 = 0.0;
    let (exact, _) = simulate_in_memory(&cfg).expect("simulate");
    let mut scaled = cfg.clone();
    scaled.imu.gyro_scale_error = [0.005, -0.004, 0.003];
    scaled.imu.accel_scale_error = [0.01, -0.008, 0.006];
    let (rec, _) = simulate_in_memory(&scaled).expect("simulate scaled");
    assert_eq!(rec.imu.len(), exact.imu.len());
    for (a, b) in exact.imu.iter().zip(&rec.imu) {
        assert_eq!(a.timestamp_ns, b.timestamp_ns);
        for k in 0..3 {
            let want_g = a.gyro_radps[k] * (1.0 + scaled.imu.gyro_scale_error[k]);
            let want_a = a.accel_mps2[k] * (1.0 + scaled.imu.accel_scale_error[k]);
            assert!((b.gyro_radps[k] - want_g).abs() < 1e-12, "gyro axis {k}");
            assert!((b.accel_mps2[k] - want_a).abs() < 1e-9, "accel axis {k}");
        }
    }
    let mut dropping = cfg.clone();
    dropping.imu.sample_drop_probability = 0.1;
    let (rec, _) = simulate_in_memory(&dropping).expect("simulate dropping");
    let lost = 1.0 - rec.imu.len() as f64 / exact.imu.len() as f64;
    assert!(lost > 0.05 && lost < 0.15, "lost {lost}");
    assert!(
        rec.imu
            .windows(2)
            .all(|w| w[1].timestamp_ns > w[0].timestamp_ns)
    );
    for s in &rec.imu {
        let e = exact.imu.iter().find(|e| e.timestamp_ns == s.timestamp_ns);
        let e = e.expect("a kept sample is on its tick");
        assert!((e.gyro_radps - s.gyro_radps).norm() < 1e-12);
    }
}

/// With `[head]` motion, the arm's joints still give the camera in the lab,
/// while the ground truth is the camera relative to the moving head: the two
/// differ at the ear by about the configured sway, and by nothing without it.
#[test]
fn a_moving_head_separates_the_arm_from_the_truth() {
    let disagreement = |rotation_rms_deg: f64, translation_rms_m: f64| {
        let mut cfg = tiny(SimConfig::robot_default(23), 41);
        cfg.head.rotation_rms_deg = rotation_rms_deg;
        cfg.head.translation_rms_m = translation_rms_m;
        let (_, gt) = simulate_in_memory(&cfg).expect("simulate");
        let base = gt.world_from_base.expect("base");
        let flange = gt.flange_from_camera.expect("flange");
        let ear = gt.landmarks.ear_center;
        let sq: Vec<f64> = gt
            .joints_at_frames_rad
            .as_ref()
            .expect("true joints")
            .iter()
            .zip(&gt.world_from_camera)
            .map(|(q, (_, head_from_camera))| {
                let lab_from_camera = base * ned_base_from_flange(q) * flange;
                // Where the ear is seen from the camera, in the lab.
                let seen = lab_from_camera * head_from_camera.inverse();
                (seen.transform_point(&ear) - ear).norm_squared()
            })
            .collect();
        (sq.iter().sum::<f64>() / sq.len() as f64).sqrt()
    };
    assert!(disagreement(0.0, 0.0) < 1e-9);
    // A 0.3 degree turn about the neck (about 0.15 m from the ear) and a
    // 0.5 mm shift move the ear by about 0.8 mm RMS (the RMS over the
    // recording, sampled at 41 frames here).
    let moved = disagreement(0.3, 0.5e-3);
    assert!((5e-4..1.2e-3).contains(&moved), "{moved} m");
    let bad = {
        let mut cfg = tiny(SimConfig::robot_default(23), 3);
        cfg.head.max_frequency_hz = f64::NAN;
        simulate_in_memory(&cfg)
    };
    assert!(bad.is_err());
}
