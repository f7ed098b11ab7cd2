//! The simulator's one-call entry points: build the subject's scene, plan
//! the camera path, render each frame (ray cast, depth model, colour), sample
//! the IMU and the arm's joint log, and either stream everything to a
//! recording folder through `f2e_io` or return it in memory.

use crate::color_render::render_rgb;
use crate::config::SimConfig;
use crate::depth_filter::DepthFilter;
use crate::depth_noise::{round_to_f16, sense_depth};
use crate::error::SimError;
use crate::head_mesh::Material;
use crate::head_motion::{HeadMotion, MIN_FREQUENCY_HZ};

/// Fastest head motion the simulator draws, Hz: a head sways, it does not
/// shake (and faster would alias at the frame rate).
const MAX_HEAD_FREQUENCY_HZ: f64 = 2.0;
use crate::imu_sim::{ImuSimulation, imu_from_camera, simulate_imu};
use crate::raycast::cast_image_through;
use crate::robot_plan::plan_robot_sweep;
use crate::scene::{Landmarks, Scene};
use crate::subject::{build_scene, derive_seed, ear_shape, subject_seed};
use crate::trajectory::{CameraTrajectory, HandheldArc, RobotSweep};
use f2e_geom::{LensDistortion, PinholeCamera, Se3, TriangleMesh, Vec3};
use f2e_io::{
    Capture, DepthMap, Frame, JointSample, Recording, RecordingMeta, RecordingName, RecordingWriter,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Everything true about a simulated recording.
#[derive(Clone, Debug)]
pub struct GroundTruthData {
    /// Camera poses at the frames: (frame time in seconds on the frame clock, world_from_camera).
    pub world_from_camera: Vec<(f64, Se3)>,
    /// The true surface of the subject (skin of head and ear), world frame,
    /// metres.
    pub surface: TriangleMesh,
    /// The feature card, when there is one (world frame, metres): it is in
    /// the depth frames and hides skin, but it is not part of the subject.
    pub card: Option<TriangleMesh>,
    /// Ear landmarks, world frame.
    pub landmarks: Landmarks,
    /// Camera-to-IMU extrinsic.
    pub imu_from_camera: Se3,
    /// Robot base in the world (robot captures): in the lab, which is the
    /// head frame only while the head is still (`[head]`).
    pub world_from_base: Option<Se3>,
    /// Camera on the flange (robot captures).
    pub flange_from_camera: Option<Se3>,
    /// True (noise-free) joints at each frame time (robot captures).
    pub joints_at_frames_rad: Option<Vec<[f64; 6]>>,
    /// True IMU biases per IMU sample: (IMU timestamp ns, accel bias m/s², gyro bias rad/s).
    pub imu_biases: Vec<(i64, Vec3, Vec3)>,
    /// Frame-clock time of trajectory time 0, ns.
    pub frame_clock_origin_ns: i64,
    /// `truth.json`.
    pub truth: serde_json::Value,
}

/// What [`simulate`] did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SimSummary {
    /// The recording folder.
    pub out_dir: PathBuf,
    /// Frames written.
    pub frames: usize,
    /// IMU samples written.
    pub imu_samples: usize,
    /// Joint samples written (0 for free hand).
    pub joint_samples: usize,
    /// Fraction of valid depth pixels over all frames.
    pub valid_depth_fraction: f64,
    /// Scene build time, s.
    pub scene_s: f64,
    /// Rendering time (ray casting, depth model, colour), s.
    pub render_s: f64,
    /// Total wall time, s.
    pub total_s: f64,
}

fn validate(cfg: &SimConfig) -> Result<(), SimError> {
    let bad = |m: &str| Err(SimError::InvalidConfig(m.to_string()));
    if cfg.frames < 2 {
        return bad("frames must be at least 2");
    }
    if cfg.subject.is_empty() || cfg.subject.contains('_') || cfg.subject.contains('/') {
        return bad("subject must be non-empty without '_' or '/'");
    }
    let c = &cfg.camera;
    if c.width < 8 || c.height < 8 || c.rgb_scale == 0 || c.rgb_scale > 8 {
        return bad("camera.width/height must be >= 8 and camera.rgb_scale in 1..=8");
    }
    if !(c.frame_rate_hz > 0.0 && c.fx_at_640_px > 0.0) {
        return bad("camera.frame_rate_hz and camera.fx_at_640_px must be positive");
    }
    let period_s = 1.0 / c.frame_rate_hz;
    if !(c.frame_time_jitter_s >= 0.0 && c.frame_time_jitter_s <= 0.4 * period_s) {
        return bad("camera.frame_time_jitter_s must be in [0, 0.4 / frame_rate_hz]");
    }
    if !(0.0..=0.9).contains(&c.frame_drop_probability) {
        return bad("camera.frame_drop_probability must be in [0, 0.9]");
    }
    let imu = &cfg.imu;
    if !(0.0..=0.9).contains(&imu.sample_drop_probability) {
        return bad("imu.sample_drop_probability must be in [0, 0.9]");
    }
    let scales = imu.gyro_scale_error.iter().chain(&imu.accel_scale_error);
    if scales.clone().any(|v| !(v.is_finite() && v.abs() < 0.5)) {
        return bad("imu.gyro_scale_error and accel_scale_error must be finite, within +-0.5");
    }
    let f = &cfg.noise.filter;
    let in_range = |v: f64, hi: f64| v.is_finite() && (0.0..=hi).contains(&v);
    if !(in_range(f.smoothing_radius_px, 16.0)
        && in_range(f.smoothing_range_fraction, 1.0)
        && f.colour_sigma_levels.is_finite()
        && f.colour_sigma_levels > 0.0
        && in_range(f.temporal_weight, 0.95)
        && in_range(f.temporal_max_change_fraction, 1.0)
        && in_range(f.fill_rings_px, 64.0)
        && f.hold_frames <= 100)
    {
        return bad(
            "noise.filter: smoothing_radius_px in [0, 16], fill_rings_px in [0, 64], \
             temporal_weight in [0, 0.95], fractions in [0, 1], colour_sigma_levels > 0, \
             hold_frames <= 100",
        );
    }
    cfg.noise.hair.validate().map_err(SimError::InvalidConfig)?;
    let h = &cfg.head;
    if !(in_range(h.rotation_rms_deg, 10.0)
        && in_range(h.translation_rms_m, 0.02)
        && (MIN_FREQUENCY_HZ..=MAX_HEAD_FREQUENCY_HZ).contains(&h.max_frequency_hz)
        && in_range(h.pivot_below_head_center_m, 0.5))
    {
        return bad(
            "head: rotation_rms_deg in [0, 10], translation_rms_m in [0, 0.02], \
             max_frequency_hz in [0.03, 2], pivot_below_head_center_m in [0, 0.5]",
        );
    }
    if !(1..=100).contains(&cfg.jpeg_quality) {
        return bad("jpeg_quality must be in 1..=100");
    }
    let t = &cfg.trajectory;
    if !(t.arc_deg > 0.0 && t.arc_deg < 300.0 && t.distance_m > 0.05 && t.imu_margin_s >= 0.0) {
        return bad("trajectory.arc_deg must be in (0, 300), distance_m > 0.05, imu_margin_s >= 0");
    }
    if !(cfg.imu.rate_hz > 0.0 && cfg.robot.joint_rate_hz > 0.0) {
        return bad("imu.rate_hz and robot.joint_rate_hz must be positive");
    }
    if !(cfg.shape.ear_edge_m >= 5e-5 && cfg.shape.head_edge_m >= cfg.shape.ear_edge_m) {
        return bad("shape.ear_edge_m must be >= 0.05 mm and head_edge_m >= ear_edge_m");
    }
    if !(cfg.noise.min_range_m >= 0.0 && cfg.noise.max_range_m > cfg.noise.min_range_m) {
        return bad("noise.min_range_m must be >= 0 and below noise.max_range_m");
    }
    Ok(())
}

/// The depth camera of the configuration.
pub fn depth_camera(cfg: &SimConfig) -> Result<PinholeCamera, SimError> {
    let c = &cfg.camera;
    let s = c.width as f64 / 640.0;
    PinholeCamera::new(
        c.fx_at_640_px * s,
        c.fx_at_640_px * s,
        c.width as f64 / 2.0 + c.principal_offset_at_640_px[0] * s,
        c.height as f64 / 2.0 + c.principal_offset_at_640_px[1] * s,
        c.width,
        c.height,
    )
    .map_err(|e| SimError::InvalidConfig(format!("camera: {e}")))
}

/// Samples of the simulated lens distortion tables (as many as iOS
/// devices report).
const DISTORTION_TABLE_SAMPLES: usize = 42;

/// The lens distortion of the configuration at the depth map's size, if
/// any: centred on the principal point, a magnification growing with the
/// squared radius to `camera.lens_distortion_at_corner` at the farthest
/// corner (the inverse table computed from it).
pub fn lens_distortion(cfg: &SimConfig) -> Result<Option<LensDistortion>, SimError> {
    let corner = cfg.camera.lens_distortion_at_corner;
    if corner == 0.0 {
        return Ok(None);
    }
    let camera = depth_camera(cfg)?;
    let last = (DISTORTION_TABLE_SAMPLES - 1) as f64;
    let table = (0..DISTORTION_TABLE_SAMPLES)
        .map(|i| corner * (i as f64 / last).powi(2))
        .collect();
    LensDistortion::new(
        [camera.cx, camera.cy],
        camera.width as f64,
        camera.height as f64,
        table,
        None,
    )
    .map(Some)
    .map_err(|e| SimError::InvalidConfig(format!("camera.lens_distortion_at_corner: {e}")))
}

enum Path3 {
    Robot(RobotSweep),
    Hand(HandheldArc),
}

impl Path3 {
    fn traj(&self) -> &dyn CameraTrajectory {
        match self {
            Path3::Robot(r) => r,
            Path3::Hand(h) => h,
        }
    }
}

struct Plan {
    path: Path3,
    duration_s: f64,
    origin_ns: i64,
    imu_from_camera: Se3,
    /// The frames that are taken: (nominal frame number, trajectory time s),
    /// in time order.
    shots: Vec<(u32, f64)>,
    /// The head's motion in the lab, if it moves (`[head]`).
    head: Option<HeadMotion>,
}

/// When each frame is taken (camera.frame_time_jitter_s) and which are
/// dropped (camera.frame_drop_probability). A regular stream draws nothing,
/// so the defaults leave every other random stream as it was.
fn shot_schedule(cfg: &SimConfig, duration_s: f64) -> Vec<(u32, f64)> {
    let c = &cfg.camera;
    let period_s = 1.0 / c.frame_rate_hz;
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, "shots", 0));
    let last = cfg.frames - 1;
    (0..cfg.frames)
        .filter_map(|k| {
            let mut t = k as f64 / c.frame_rate_hz;
            if c.frame_time_jitter_s > 0.0 {
                let z: f64 = rng.sample(StandardNormal);
                let dt = (z * c.frame_time_jitter_s).clamp(-0.4 * period_s, 0.4 * period_s);
                t = (t + dt).clamp(0.0, duration_s);
            }
            let dropped = c.frame_drop_probability > 0.0
                && rng.random::<f64>() < c.frame_drop_probability
                && k != 0
                && k != last;
            (!dropped).then_some((k, t))
        })
        .collect()
}

fn plan(cfg: &SimConfig, scene: &Scene) -> Result<Plan, SimError> {
    let duration_s = (cfg.frames - 1) as f64 / cfg.camera.frame_rate_hz;
    let path = match cfg.capture {
        Capture::Robot => Path3::Robot(plan_robot_sweep(
            &scene.landmarks,
            &cfg.robot,
            &cfg.trajectory,
            duration_s,
        )?),
        Capture::Hand => {
            let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, "hand", 0));
            Path3::Hand(HandheldArc::new(
                scene.landmarks,
                &cfg.trajectory,
                duration_s,
                &mut rng,
            ))
        }
    };
    Ok(Plan {
        path,
        duration_s,
        origin_ns: 1_000_000_000_000 + (cfg.seed % 1000) as i64 * 1_000_000_000,
        imu_from_camera: imu_from_camera(&cfg.imu),
        shots: shot_schedule(cfg, duration_s),
        head: HeadMotion::new(
            &cfg.head,
            duration_s,
            &mut ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, "head", 0)),
        ),
    })
}

/// Renders the `i`-th frame taken (`plan.shots[i]`), written as frame `i`.
fn render_frame(cfg: &SimConfig, p: &Prepared, i: usize) -> (Frame, Se3) {
    let (scene, plan, camera) = (&p.scene, &p.plan, &p.camera);
    let distortion = p.distortion.as_ref();
    let (k, t) = plan.shots[i];
    // The path is the camera's in the lab; the scene is the head, which
    // moves in it: render (and record as the truth) the camera relative to
    // the head.
    let lab_from_camera = plan.path.traj().world_from_camera(t);
    let pose = match &plan.head {
        Some(head) => head.lab_from_head(t).inverse() * lab_from_camera,
        None => lab_from_camera,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, "frame", k as u64));
    let max_m = cfg.noise.max_range_m * 1.2;
    let rays = cast_image_through(scene, camera, distortion, &pose, max_m);
    let depth = sense_depth(
        &rays,
        scene,
        &pose,
        &cfg.noise,
        t / plan.duration_s.max(1e-9),
        &mut rng,
    );
    let image = if cfg.camera.rgb_scale == 1 {
        render_rgb(scene, &rays, &pose, cfg.noise.rgb_noise_levels, &mut rng)
    } else {
        let big = camera.scaled_to(
            camera.width * cfg.camera.rgb_scale,
            camera.height * cfg.camera.rgb_scale,
        );
        let big_distortion = distortion.map(|d| d.scaled_to(big.width, big.height));
        let rays_big = cast_image_through(scene, &big, big_distortion.as_ref(), &pose, max_m);
        render_rgb(
            scene,
            &rays_big,
            &pose,
            cfg.noise.rgb_noise_levels,
            &mut rng,
        )
    };
    let frame = Frame {
        index: i as u32,
        timestamp_ns: plan.origin_ns + (t * 1e9).round() as i64,
        camera: *camera,
        depth: DepthMap {
            width: camera.width,
            height: camera.height,
            depth_m: depth,
        },
        image: Some(image),
    };
    (frame, pose)
}

/// The frames as the phone delivers them: rendered in the order taken,
/// through iOS's depth filter when `noise.filter` turns it on.
struct FrameStream<'a> {
    cfg: &'a SimConfig,
    prepared: &'a Prepared,
    filter: Option<DepthFilter>,
}

impl<'a> FrameStream<'a> {
    fn new(cfg: &'a SimConfig, prepared: &'a Prepared) -> Self {
        let filter = cfg.noise.filter.enabled.then(|| {
            DepthFilter::new(
                &cfg.noise.filter,
                prepared.camera.width,
                prepared.camera.height,
            )
        });
        Self {
            cfg,
            prepared,
            filter,
        }
    }

    /// The `i`-th frame taken; frames must be asked for in order.
    fn frame(&mut self, i: usize) -> (Frame, Se3) {
        let (mut frame, pose) = render_frame(self.cfg, self.prepared, i);
        if let Some(filter) = &mut self.filter {
            let mut depth = filter.apply(&frame.depth.depth_m, frame.image.as_ref());
            if self.cfg.noise.quantize_float16 {
                depth.iter_mut().for_each(|z| *z = round_to_f16(*z));
            }
            frame.depth.depth_m = depth;
        }
        (frame, pose)
    }
}

fn joint_log(cfg: &SimConfig, plan: &Plan) -> Option<(Vec<JointSample>, Vec<[f64; 6]>)> {
    let Path3::Robot(sweep) = &plan.path else {
        return None;
    };
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, "joints", 0));
    let dt = 1.0 / cfg.robot.joint_rate_hz;
    let phase: f64 = rng.random_range(0.0..dt);
    let (t0, t1) = (-0.2 + phase, plan.duration_s + 0.2);
    let n = ((t1 - t0) / dt).floor() as usize + 1;
    let samples = (0..n)
        .map(|i| {
            let t = t0 + i as f64 * dt;
            let mut q = sweep.joints_at(t);
            for v in &mut q {
                *v += cfg.robot.encoder_noise_rad * rng.sample::<f64, _>(StandardNormal);
            }
            JointSample {
                timestamp_ns: plan.origin_ns + (t * 1e9).round() as i64 + cfg.robot.clock_offset_ns,
                joints_rad: q,
            }
        })
        .collect();
    let at_frames = plan
        .shots
        .iter()
        .map(|&(_, t)| sweep.joints_at(t))
        .collect();
    Some((samples, at_frames))
}

fn imu(cfg: &SimConfig, plan: &Plan) -> ImuSimulation {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, "imu", 0));
    let m = cfg.trajectory.imu_margin_s;
    simulate_imu(
        plan.path.traj(),
        &plan.imu_from_camera,
        &cfg.imu,
        -m,
        plan.duration_s + m,
        plan.origin_ns,
        &mut rng,
    )
}

fn mat_rows(t: &Se3) -> [[f64; 4]; 4] {
    let m = t.matrix();
    [0, 1, 2, 3].map(|r| [0, 1, 2, 3].map(|c| m[(r, c)]))
}

fn truth_json(
    cfg: &SimConfig,
    scene: &Scene,
    plan: &Plan,
    imu: &ImuSimulation,
) -> serde_json::Value {
    let (base, flange) = match &plan.path {
        Path3::Robot(s) => (
            Some(mat_rows(&s.world_from_base)),
            Some(mat_rows(&s.flange_from_camera)),
        ),
        Path3::Hand(_) => (None, None),
    };
    let lm = &scene.landmarks;
    let v3 = |v: &Vec3| [v.x, v.y, v.z];
    let first_ba = imu.accel_bias_mps2.first().copied().unwrap_or_default();
    let first_bg = imu.gyro_bias_radps.first().copied().unwrap_or_default();
    let last_ba = imu.accel_bias_mps2.last().copied().unwrap_or_default();
    let last_bg = imu.gyro_bias_radps.last().copied().unwrap_or_default();
    serde_json::json!({
        "format": "fit2ear-groundtruth/1",
        "simulator": "f2e_sim",
        "seed": cfg.seed,
        "subject": cfg.subject,
        "subject_seed": subject_seed(cfg),
        "capture": match cfg.capture { Capture::Robot => "robot", Capture::Hand => "hand" },
        "side": match cfg.side { f2e_io::Side::Left => "L", f2e_io::Side::Right => "R" },
        "feature_card": cfg.feature_card,
        "world_frame": "head frame: origin at the head ellipsoid centre, x forward (nose), y left, z up; gravity -z",
        "gravity_mps2": cfg.imu.gravity_mps2,
        "imu_from_camera": mat_rows(&plan.imu_from_camera),
        "flange_from_camera": flange,
        "flange_frame": "tool_link of the Ned URDF (the TCP with no tool offset)",
        "world_from_base": base,
        "robot": "niryo-ned",
        "joints_clock_offset_ns": cfg.robot.clock_offset_ns,
        "imu_time_offset_ns": cfg.imu.time_offset_ns,
        "frame_clock_origin_ns": plan.origin_ns,
        "accel_bias_mps2": v3(&first_ba),
        "gyro_bias_radps": v3(&first_bg),
        "accel_bias_final_mps2": v3(&last_ba),
        "gyro_bias_final_radps": v3(&last_bg),
        "magnetometer_hard_iron_ut": v3(&imu.hard_iron_ut),
        "attitude_convention": "attitude_xyzw = rotation world_from_imu (reference frame z up) with attitude_noise_rad error",
        "ear_center_in_world": v3(&lm.ear_center),
        "ear_outward_in_world": v3(&lm.ear_outward),
        "ear_up_in_world": v3(&lm.ear_up),
        "canal_entrance_in_world": v3(&lm.canal_entrance),
        "canal_axis_in_world": v3(&lm.canal_axis),
        "noise": cfg.noise,
        "imu": cfg.imu,
        "camera": cfg.camera,
        "trajectory": cfg.trajectory,
        "robot_config": cfg.robot,
        "head_motion": cfg.head,
        "head_motion_convention": "the camera poses are relative to the head; joints and IMU measure the camera in the lab (the head frame at rest), in which the head moves by head_motion",
        "shape": ear_shape(cfg),
        "shape_config": cfg.shape,
        "frames": cfg.frames,
        "frames_written": plan.shots.len(),
        "invalid_as_zero": cfg.invalid_as_zero,
    })
}

fn meta_json(cfg: &SimConfig, p: &Prepared) -> serde_json::Value {
    let plan = &p.plan;
    let flange = match &plan.path {
        Path3::Robot(s) => Some(mat_rows(&s.flange_from_camera)),
        Path3::Hand(_) => None,
    };
    let rgb_w = cfg.camera.width * cfg.camera.rgb_scale;
    let rgb_h = cfg.camera.height * cfg.camera.rgb_scale;
    let mut meta = serde_json::json!({
        "format": "fit2ear-recording/1",
        "device": "iPhone 11 Pro (simulated by f2e_sim)",
        "depth": {"width": cfg.camera.width, "height": cfg.camera.height, "encoding": "float32", "unit": "m",
                  "invalid": if cfg.invalid_as_zero { "0" } else { "NaN" },
                  "filtered": cfg.noise.filter.enabled},
        "intrinsics": {"reference_width": rgb_w, "reference_height": rgb_h},
        "time_unit": "ns",
        "imu": {"acceleration_unit": "g", "encoding": "binary", "rate_hz": cfg.imu.rate_hz},
        "extrinsics": {"imu_from_camera": mat_rows(&plan.imu_from_camera), "flange_from_camera": flange},
        "simulated": true,
    });
    if cfg.capture == Capture::Robot {
        meta["robot"] = serde_json::json!("niryo-ned");
    }
    // The tables at the intrinsics' reference size, as iOS reports them.
    if let Some(d) = &p.distortion {
        let d = d.scaled_to(rgb_w, rgb_h);
        meta["intrinsics"]["lens_distortion_center"] = serde_json::json!(d.center_px);
        meta["intrinsics"]["lens_distortion_lookup_table"] = serde_json::json!(d.lookup_table);
        meta["intrinsics"]["inverse_lens_distortion_lookup_table"] =
            serde_json::json!(d.inverse_lookup_table);
    }
    meta
}

/// The scene and all the true values of a run, before any frame is rendered.
struct Prepared {
    scene: Scene,
    plan: Plan,
    camera: PinholeCamera,
    /// The lens distortion both images carry, at the depth map's size
    /// (frames rendered in memory keep it: only a reader of the written
    /// recording rectifies them).
    distortion: Option<LensDistortion>,
    scene_s: f64,
}

fn prepare(cfg: &SimConfig, scene: Option<Scene>) -> Result<Prepared, SimError> {
    validate(cfg)?;
    let t0 = Instant::now();
    let scene = match scene {
        Some(s) => s,
        None => build_scene(cfg),
    };
    let scene_s = t0.elapsed().as_secs_f64();
    let plan = plan(cfg, &scene)?;
    Ok(Prepared {
        camera: depth_camera(cfg)?,
        distortion: lens_distortion(cfg)?,
        scene,
        plan,
        scene_s,
    })
}

fn ground_truth(
    cfg: &SimConfig,
    p: &Prepared,
    poses: Vec<(f64, Se3)>,
    imu: &ImuSimulation,
    joints_true: Option<Vec<[f64; 6]>>,
) -> GroundTruthData {
    let (base, flange) = match &p.plan.path {
        Path3::Robot(s) => (Some(s.world_from_base), Some(s.flange_from_camera)),
        Path3::Hand(_) => (None, None),
    };
    GroundTruthData {
        world_from_camera: poses,
        surface: p.scene.mesh_of(Material::Skin),
        card: p
            .scene
            .card
            .is_some()
            .then(|| p.scene.mesh_of(Material::Card)),
        landmarks: p.scene.landmarks,
        imu_from_camera: p.plan.imu_from_camera,
        world_from_base: base,
        flange_from_camera: flange,
        joints_at_frames_rad: joints_true,
        imu_biases: imu
            .samples
            .iter()
            .zip(imu.accel_bias_mps2.iter().zip(&imu.gyro_bias_radps))
            .map(|(s, (a, g))| (s.timestamp_ns, *a, *g))
            .collect(),
        frame_clock_origin_ns: p.plan.origin_ns,
        truth: truth_json(cfg, &p.scene, &p.plan, imu),
    }
}

fn zero_invalid(frame: &Frame) -> Frame {
    let mut f = frame.clone();
    for d in &mut f.depth.depth_m {
        if !d.is_finite() {
            *d = 0.0;
        }
    }
    f
}

/// Simulates a recording in memory (keep it small: 10–20 frames at 320x240).
/// Depth is `NaN` where invalid whatever `invalid_as_zero` says.
pub fn simulate_in_memory(config: &SimConfig) -> Result<(Recording, GroundTruthData), SimError> {
    simulate_in_memory_with_scene(config, None)
}

/// [`simulate_in_memory`] with a prebuilt scene (e.g. an external head mesh).
pub fn simulate_in_memory_with_scene(
    config: &SimConfig,
    scene: Option<Scene>,
) -> Result<(Recording, GroundTruthData), SimError> {
    let p = prepare(config, scene)?;
    let mut frames = Vec::with_capacity(p.plan.shots.len());
    let mut poses = Vec::with_capacity(p.plan.shots.len());
    let mut stream = FrameStream::new(config, &p);
    for i in 0..p.plan.shots.len() {
        let (frame, pose) = stream.frame(i);
        poses.push((frame.timestamp_ns as f64 * 1e-9, pose));
        frames.push(frame);
    }
    let imu = imu(config, &p.plan);
    let joints = joint_log(config, &p.plan);
    let (joint_samples, joints_true) = match joints {
        Some((s, t)) => (Some(s), Some(t)),
        None => (None, None),
    };
    let meta = meta_json(config, &p);
    let recording = Recording {
        name: Some(RecordingName {
            label: config.subject.clone(),
            side: config.side,
            capture: config.capture,
            feature_card: config.feature_card,
        }),
        frames,
        imu: imu.samples.clone(),
        joints: joint_samples,
        meta: RecordingMeta {
            device: meta["device"].as_str().map(str::to_string),
            imu_from_camera: Some(mat_rows(&p.plan.imu_from_camera)),
            flange_from_camera: match &p.plan.path {
                Path3::Robot(s) => Some(mat_rows(&s.flange_from_camera)),
                Path3::Hand(_) => None,
            },
            robot: (config.capture == Capture::Robot).then(|| "niryo-ned".to_string()),
            incomplete: false,
            // Frames as captured: a distorting lens stays in them (and in `raw`).
            rectified: false,
            depth_filtered: Some(config.noise.filter.enabled),
            raw: meta,
        },
        warnings: Vec::new(),
    };
    let gt = ground_truth(config, &p, poses, &imu, joints_true);
    Ok((recording, gt))
}

/// Simulates a recording and writes it to `out_dir` (the recording folder
/// itself, created; it must not exist or be empty) with `groundtruth/`.
/// Frames are streamed: memory stays bounded whatever the frame count.
pub fn simulate(config: &SimConfig, out_dir: &Path) -> Result<SimSummary, SimError> {
    simulate_with_scene(config, None, out_dir, &mut |_, _| {})
}

/// [`simulate`] with an optional prebuilt scene and a progress callback
/// `(frames done, frames total)`.
pub fn simulate_with_scene(
    config: &SimConfig,
    scene: Option<Scene>,
    out_dir: &Path,
    progress: &mut dyn FnMut(u32, u32),
) -> Result<SimSummary, SimError> {
    let start = Instant::now();
    let p = prepare(config, scene)?;
    let werr = |e: f2e_io::IoError| SimError::Write(e.to_string());
    let mut writer = RecordingWriter::create(out_dir).map_err(werr)?;
    let shots = p.plan.shots.len();
    let mut poses = Vec::with_capacity(shots);
    let (mut valid, mut total) = (0usize, 0usize);
    let mut render_s = 0.0;
    let mut stream = FrameStream::new(config, &p);
    for i in 0..shots {
        let t = Instant::now();
        let (frame, pose) = stream.frame(i);
        render_s += t.elapsed().as_secs_f64();
        valid += frame.depth.depth_m.iter().filter(|d| d.is_finite()).count();
        total += frame.depth.depth_m.len();
        poses.push((frame.timestamp_ns as f64 * 1e-9, pose));
        let to_write = if config.invalid_as_zero {
            zero_invalid(&frame)
        } else {
            frame
        };
        writer
            .write_frame(&to_write, config.jpeg_quality)
            .map_err(werr)?;
        progress(i as u32 + 1, shots as u32);
    }
    let imu = imu(config, &p.plan);
    writer.append_imu(&imu.samples).map_err(werr)?;
    let joints = joint_log(config, &p.plan);
    let joint_samples = joints.as_ref().map_or(0, |(s, _)| s.len());
    let joints_true = match joints {
        Some((s, t)) => {
            writer.append_joints(&s).map_err(werr)?;
            Some(t)
        }
        None => None,
    };
    let gt = ground_truth(config, &p, poses, &imu, joints_true);
    f2e_io::write_groundtruth(
        out_dir,
        &gt.world_from_camera,
        &gt.surface,
        gt.card.as_ref(),
        &gt.truth,
    )
    .map_err(werr)?;
    writer.finish(&meta_json(config, &p)).map_err(werr)?;
    Ok(SimSummary {
        out_dir: out_dir.to_path_buf(),
        frames: shots,
        imu_samples: imu.samples.len(),
        joint_samples,
        valid_depth_fraction: valid as f64 / total.max(1) as f64,
        scene_s: p.scene_s,
        render_s,
        total_s: start.elapsed().as_secs_f64(),
    })
}
