//! Accuracy and speed of f2e_register on simulated recordings (f2e_sim).
//!
//! ```text
//! cargo run --release -p f2e_register --example register_eval -- eval [--seeds 0,1,2] [--frames 40] [--method point-to-plane|gicp|colored] [--noise FILE]
//! cargo run --release -p f2e_register --example register_eval -- export DIR [--seed 0] [--frames 40] [--gap 3] [--repeat 1] [--noise FILE]
//! ```
//! `eval` registers every pair 1, 3 and 6 frames apart with `register_pair`
//! (global, then local) on robot and hand captures of each seed and prints
//! success rate, median and 99th-percentile errors. `export` writes the
//! clouds of one recording (`cloud_{k}.xyzn`), the pairs with their true
//! `target_from_source` and our per-stage timings (`ours.json`) for
//! `bench/register/open3d_bench.py`, which runs Open3D on the same clouds;
//! `time DIR [--repeat N]` times them again, keeping the faster of each
//! stage (`bench/register/run.sh` alternates rounds of both sides).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use f2e_geom::{PointCloud, Se3};
use f2e_register::icp::icp_point_to_plane_with_index;
use f2e_register::*;
use f2e_sim::{SimConfig, simulate_in_memory};
use std::io::Write;
use std::time::Instant;

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Radius of the crop around the true ear centre, metres: the registration
/// edges of the pipeline work on the ear region, not the whole head.
const EAR_CROP_RADIUS_M: f64 = 0.045;

/// Simulates `frames` frames with the default per-frame motion (the arc is
/// scaled from the default 100 frames), returns ear-cropped camera-frame
/// clouds and the true `world_from_camera` of each frame.
fn clouds(config: &SimConfig) -> (Vec<PointCloud>, Vec<Se3>) {
    let mut config = config.clone();
    config.trajectory.arc_deg *= config.frames as f64 / 100.0;
    let t0 = Instant::now();
    let (rec, gt) = simulate_in_memory(&config).expect("simulation");
    eprintln!(
        "simulated {} frames in {:.1} s",
        rec.frames.len(),
        t0.elapsed().as_secs_f64()
    );
    // 1 mm voxels, as the issue's targets and the Open3D tables have them.
    let mut cfg = DepthToCloudConfig {
        voxel_size_m: 0.001,
        periphery_radius_m: 0.0,
        ..Default::default()
    };
    if let Some(v) = std::env::var("F2E_VOXEL").ok().and_then(|v| v.parse().ok()) {
        cfg.voxel_size_m = v;
    }
    if let Some(v) = std::env::var("F2E_NRAD").ok().and_then(|v| v.parse().ok()) {
        cfg.normal.radius_m = v;
        cfg.normal.max_neighbors = 100;
    }
    let poses: Vec<Se3> = gt.world_from_camera.iter().map(|p| p.1).collect();
    let clouds = rec
        .frames
        .iter()
        .zip(&poses)
        .map(|(f, world_from_camera)| {
            let rgb = f
                .image
                .as_ref()
                .map(|i| (i.rgb.as_slice(), i.width, i.height));
            let c = depth_to_cloud(
                &f.depth.depth_m,
                f.depth.width,
                f.depth.height,
                &f.camera,
                rgb,
                &cfg,
            )
            .expect("cloud");
            let centre = world_from_camera
                .inverse()
                .transform_point(&gt.landmarks.ear_center);
            c.filter_indices(|i| (c.points[i] - centre).norm() < EAR_CROP_RADIUS_M)
        })
        .collect();
    (clouds, poses)
}

/// `--noise FILE`: a TOML table of `DepthNoiseConfig` fields replacing the
/// simulator's default depth noise (e.g. `correlated_fraction = 0.0` for
/// white noise of the same variance, or `enabled = false`).
fn apply_noise_override(args: &[String], sim: &mut SimConfig) {
    if let Some(path) = args
        .iter()
        .position(|a| a == "--noise")
        .and_then(|i| args.get(i + 1))
    {
        let text = std::fs::read_to_string(path).expect("--noise file");
        sim.noise = toml::from_str(&text).expect("--noise: a DepthNoiseConfig table");
    }
}

fn error(est: &Se3, truth: &Se3) -> (f64, f64) {
    let e = truth.inverse() * *est;
    (e.rotation_angle().to_degrees(), e.translation.norm() * 1e3)
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn eval(args: &[String]) {
    let seeds: Vec<u64> = arg(args, "--seeds", "0,1,2".to_string())
        .split(',')
        .filter_map(|s| s.parse().ok())
        .collect();
    let frames: u32 = arg(args, "--frames", 40);
    let method = match arg(args, "--method", "point-to-plane".to_string()).as_str() {
        "gicp" => LocalMethod::Gicp,
        "colored" => LocalMethod::Colored,
        _ => LocalMethod::PointToPlane,
    };
    let config = RegistrationConfig {
        method,
        ..Default::default()
    };
    println!(
        "| capture | seed | gap | pairs | success | median deg | median mm | p99 deg | p99 mm | ms/pair |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let mut all = (0usize, 0usize, Vec::new(), Vec::new());
    for capture in ["robot", "hand"] {
        for &seed in &seeds {
            let mut sim = if capture == "robot" {
                SimConfig::robot_default(seed)
            } else {
                SimConfig::hand_default(seed)
            };
            sim.frames = frames;
            apply_noise_override(args, &mut sim);
            let (clouds, poses) = clouds(&sim);
            let prepared: Vec<PreparedCloud> = clouds
                .into_iter()
                .map(|c| prepare(c, &config).expect("prepare"))
                .collect();
            for gap in [1usize, 3, 6] {
                let (mut ok, mut n, mut rot, mut tra) = (0, 0, Vec::new(), Vec::new());
                let t0 = Instant::now();
                for s in 0..prepared.len().saturating_sub(gap) {
                    let t = s + gap;
                    let truth = poses[t].inverse() * poses[s];
                    let r = register_pair(&prepared[s], &prepared[t], None, &config).expect("pair");
                    let (d, m) = error(&r.target_from_source, &truth);
                    n += 1;
                    if r.converged && d < 1.0 && m < 2.0 {
                        ok += 1;
                    }
                    rot.push(d);
                    tra.push(m);
                }
                let ms = t0.elapsed().as_secs_f64() * 1e3 / n.max(1) as f64;
                all.0 += ok;
                all.1 += n;
                all.2.extend(rot.iter().copied());
                all.3.extend(tra.iter().copied());
                println!(
                    "| {capture} | {seed} | {gap} | {n} | {:.1} % | {:.4} | {:.4} | {:.4} | {:.4} | {ms:.0} |",
                    100.0 * ok as f64 / n.max(1) as f64,
                    percentile(&mut rot.clone(), 0.5),
                    percentile(&mut tra.clone(), 0.5),
                    percentile(&mut rot, 0.99),
                    percentile(&mut tra, 0.99),
                );
            }
        }
    }
    println!(
        "| all | | | {} | {:.2} % | {:.4} | {:.4} | {:.4} | {:.4} | |",
        all.1,
        100.0 * all.0 as f64 / all.1.max(1) as f64,
        percentile(&mut all.2.clone(), 0.5),
        percentile(&mut all.3.clone(), 0.5),
        percentile(&mut all.2, 0.99),
        percentile(&mut all.3, 0.99),
    );
}

/// Parameters shared with `open3d_bench.py` (written to `params.json`).
fn bench_params() -> (FpfhConfig, RansacConfig, IcpConfig) {
    let fpfh = FpfhConfig {
        radius_m: 0.005,
        max_neighbors: 100,
    };
    let ransac = RansacConfig {
        refine_with_inliers: false,
        ..Default::default()
    };
    // Open3D's ICPConvergenceCriteria defaults (relative fitness and RMSE
    // 1e-6, also ours, and 30 iterations) on top of our step thresholds.
    let icp = IcpConfig {
        max_correspondence_distance_m: 0.002,
        max_iterations: 30,
        kernel: RobustKernel::None,
        relative_fitness: 1e-6,
        relative_rmse_m: 1e-6,
        ..Default::default()
    };
    (fpfh, ransac, icp)
}

/// The three stages of one pair, timed exactly like the Open3D side: FPFH
/// of both clouds, RANSAC (seeded by the source frame), ICP; each stage's
/// time is the fastest of `repeat` runs (the results are identical: every
/// stage is deterministic), which keeps other processes on a shared
/// machine out of the numbers. Each stage builds the indices it needs, as
/// Open3D's do: FPFH its neighbourhood search, RANSAC the target index of
/// its final evaluation, ICP its correspondence search.
/// Generalized ICP as Open3D's `registration_generalized_icp` runs it
/// (covariances of the 20 nearest neighbours, ε = 1e-3, no kernel) with
/// the bench's stopping rule, or with covariances from the normals (what
/// the pipeline uses; Open3D is given the same covariances).
fn bench_gicp(normals: bool) -> IcpConfig {
    IcpConfig {
        gicp_covariance: if normals {
            GicpCovariance::Normals
        } else {
            GicpCovariance::Neighbors
        },
        gicp_num_neighbors: 20,
        gicp_epsilon: 1e-3,
        ..bench_params().2
    }
}

/// The stages of one pair timed by [`time_pair`].
const STAGES: [&str; 5] = ["fpfh_s", "ransac_s", "icp_s", "gicp_s", "gicp_normals_s"];

/// What one timed pair gives: the global result and each local one.
struct PairRun {
    global: GlobalResult,
    icp: icp::IcpResult,
    gicp: icp::IcpResult,
    gicp_normals: icp::IcpResult,
}

fn time_pair(src: &PointCloud, tgt: &PointCloud, seed: u64, repeat: usize) -> ([f64; 5], PairRun) {
    let (fpfh_cfg, ransac_cfg, icp_cfg) = bench_params();
    let ransac_cfg = RansacConfig { seed, ..ransac_cfg };
    let mut times = [f64::INFINITY; 5];
    let mut run = None;
    for _ in 0..repeat.max(1) {
        let t0 = Instant::now();
        let fs = compute_fpfh(src, &fpfh_cfg).unwrap();
        let ft = compute_fpfh(tgt, &fpfh_cfg).unwrap();
        let t1 = Instant::now();
        let g = ransac_fpfh(src, &fs, tgt, &ft, &ransac_cfg).unwrap();
        let t2 = Instant::now();
        let icp = icp_point_to_plane(src, tgt, &g.target_from_source, &icp_cfg).unwrap();
        let t3 = Instant::now();
        let gicp = icp::gicp(src, tgt, &g.target_from_source, &bench_gicp(false)).unwrap();
        let t4 = Instant::now();
        let gicp_normals = icp::gicp(src, tgt, &g.target_from_source, &bench_gicp(true)).unwrap();
        let t5 = Instant::now();
        for (best, t) in times
            .iter_mut()
            .zip([t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4])
        {
            *best = best.min(t.as_secs_f64());
        }
        run = Some(PairRun {
            global: g,
            icp,
            gicp,
            gicp_normals,
        });
    }
    (times, run.unwrap())
}

/// Times the pairs of an `export` DIR again (`time DIR [--repeat N]`) and
/// keeps, per pair and stage, the faster of this round and those before in
/// `ours.json`: `bench/register/run.sh` alternates rounds of ours and
/// Open3D's, so a slow spell of the machine does not fall on one side only.
fn time_again(args: &[String]) {
    let dir = std::path::PathBuf::from(args.get(1).expect("time DIR"));
    let repeat: usize = arg(args, "--repeat", 1usize).max(1);
    let path = dir.join("ours.json");
    let mut ours: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut cache = std::collections::HashMap::new();
    for pair in ours["pairs"].as_array_mut().unwrap() {
        let (s, t) = load_pair(&dir, pair, &mut cache);
        let (times, run) = time_pair(&cache[&s], &cache[&t], s as u64, repeat);
        // Same clouds, same seed: the same result as the export's.
        assert_eq!(
            pair["ours"]["ransac_iterations"].as_u64(),
            Some(run.global.iterations as u64)
        );
        for (key, t) in STAGES.iter().zip(times) {
            let old = pair["ours"][*key].as_f64().unwrap_or(f64::INFINITY);
            pair["ours"][*key] = serde_json::json!(old.min(t));
        }
    }
    let pairs = ours["pairs"].as_array().map_or(0, |a| a.len());
    std::fs::write(&path, serde_json::to_string_pretty(&ours).unwrap()).unwrap();
    eprintln!("re-timed {pairs} pairs in {}", dir.display());
}

fn export(args: &[String]) {
    let dir = std::path::PathBuf::from(args.get(1).expect("export DIR"));
    std::fs::create_dir_all(&dir).unwrap();
    let seed: u64 = arg(args, "--seed", 0);
    let frames: u32 = arg(args, "--frames", 40);
    let gap: usize = arg(args, "--gap", 3);
    let capture = arg(args, "--capture", "robot".to_string());
    let repeat: usize = arg(args, "--repeat", 1usize).max(1);
    let mut sim = if capture == "hand" {
        SimConfig::hand_default(seed)
    } else {
        SimConfig::robot_default(seed)
    };
    sim.frames = frames;
    apply_noise_override(args, &mut sim);
    let (simulated, poses) = clouds(&sim);
    for (k, c) in simulated.iter().enumerate() {
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(dir.join(format!("cloud_{k}.xyzn"))).unwrap(),
        );
        let normals = c.normals.as_ref().unwrap();
        for (p, n) in c.points.iter().zip(normals) {
            writeln!(
                f,
                "{:.9} {:.9} {:.9} {:.9} {:.9} {:.9}",
                p.x, p.y, p.z, n.x, n.y, n.z
            )
            .unwrap();
        }
    }
    // Timed on the clouds as written (nanometre-rounded), the very input
    // Open3D and `time` read.
    let clouds: Vec<PointCloud> = (0..simulated.len())
        .map(|k| read_xyzn(&dir.join(format!("cloud_{k}.xyzn"))))
        .collect();
    let (fpfh_cfg, ransac_cfg, icp_cfg) = bench_params();
    let mut pairs = Vec::new();
    for s in 0..clouds.len().saturating_sub(gap) {
        let t = s + gap;
        let truth = poses[t].inverse() * poses[s];
        let (src, tgt) = (&clouds[s], &clouds[t]);
        let (times, run) = time_pair(src, tgt, s as u64, repeat);
        let PairRun {
            global: g,
            icp,
            gicp,
            gicp_normals,
        } = run;
        let [fpfh_s, ransac_s, icp_s, gicp_s, gicp_normals_s] = times;
        let (gd, gm) = error(&g.target_from_source, &truth);
        let (d, m) = error(&icp.target_from_source, &truth);
        let (gicp_d, gicp_m) = error(&gicp.target_from_source, &truth);
        let (gicpn_d, gicpn_m) = error(&gicp_normals.target_from_source, &truth);
        let mt = truth.matrix();
        let mg = g.target_from_source.matrix();
        eprintln!(
            "pair {s}->{t}: {} / {} points, fpfh {:.3} s ransac {:.3} s ({} it) icp {:.3} s, err {d:.4} deg {m:.4} mm",
            src.len(),
            tgt.len(),
            fpfh_s,
            ransac_s,
            g.iterations,
            icp_s
        );
        pairs.push(serde_json::json!({
            "source": s, "target": t,
            "truth": (0..4).map(|r| (0..4).map(|c| mt[(r, c)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "global_target_from_source": (0..4).map(|r| (0..4).map(|c| mg[(r, c)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "ours": {
                "fpfh_s": fpfh_s, "ransac_s": ransac_s, "icp_s": icp_s,
                "ransac_iterations": g.iterations, "icp_iterations": icp.iterations,
                "global_rot_deg": gd, "global_trans_mm": gm, "rot_deg": d, "trans_mm": m,
                "fitness": icp.fitness, "rmse_m": icp.rmse_m,
                "gicp_s": gicp_s, "gicp_iterations": gicp.iterations,
                "gicp_rot_deg": gicp_d, "gicp_trans_mm": gicp_m,
                "gicp_normals_s": gicp_normals_s, "gicp_normals_iterations": gicp_normals.iterations,
                "gicp_normals_rot_deg": gicpn_d, "gicp_normals_trans_mm": gicpn_m,
            }
        }));
    }
    let out = serde_json::json!({
        "params": {
            "fpfh_radius_m": fpfh_cfg.radius_m, "fpfh_max_nn": fpfh_cfg.max_neighbors,
            "ransac_max_correspondence_distance_m": ransac_cfg.max_correspondence_distance_m,
            "ransac_n": ransac_cfg.ransac_n, "ransac_max_iterations": ransac_cfg.max_iterations,
            "ransac_confidence": ransac_cfg.confidence, "mutual_filter": ransac_cfg.mutual_filter,
            "edge_length_ratio": ransac_cfg.checkers.edge_length_ratio, "distance_check_m": ransac_cfg.checkers.distance_m,
            "icp_max_correspondence_distance_m": icp_cfg.max_correspondence_distance_m, "icp_max_iterations": icp_cfg.max_iterations,
            "icp_relative_fitness": icp_cfg.relative_fitness, "icp_relative_rmse": icp_cfg.relative_rmse_m,
            "gicp_epsilon": bench_gicp(false).gicp_epsilon, "gicp_num_neighbors": bench_gicp(false).gicp_num_neighbors,
            "threads": rayon::current_num_threads(), "repeat": repeat,
        },
        "pairs": pairs,
    });
    std::fs::write(
        dir.join("ours.json"),
        serde_json::to_string_pretty(&out).unwrap(),
    )
    .unwrap();
    eprintln!(
        "wrote {} clouds and {} pairs to {}",
        clouds.len(),
        out["pairs"].as_array().map_or(0, |a| a.len()),
        dir.display()
    );
}

/// The source and target frame numbers of an `ours.json` pair, their clouds
/// read into `cache` (from `dir`) if not there yet.
fn load_pair(
    dir: &std::path::Path,
    pair: &serde_json::Value,
    cache: &mut std::collections::HashMap<usize, PointCloud>,
) -> (usize, usize) {
    let (s, t) = (
        pair["source"].as_u64().unwrap() as usize,
        pair["target"].as_u64().unwrap() as usize,
    );
    for k in [s, t] {
        cache
            .entry(k)
            .or_insert_with(|| read_xyzn(&dir.join(format!("cloud_{k}.xyzn"))));
    }
    (s, t)
}

/// Reads a `cloud_{k}.xyzn` file `export` wrote.
fn read_xyzn(path: &std::path::Path) -> PointCloud {
    let text = std::fs::read_to_string(path).unwrap();
    let (mut points, mut normals) = (Vec::new(), Vec::new());
    for line in text.lines() {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        points.push(f2e_geom::Vec3::new(v[0], v[1], v[2]));
        normals.push(f2e_geom::Vec3::new(v[3], v[4], v[5]));
    }
    let mut c = PointCloud::from_points(points);
    c.normals = Some(normals);
    c
}

fn mat4(v: &serde_json::Value) -> Se3 {
    let m = f2e_geom::Mat4::from_fn(|r, c| v[r][c].as_f64().unwrap());
    Se3::from_matrix(&m).unwrap()
}

/// ICP alone on the pairs an `export` wrote, from its RANSAC results, with
/// the bench parameters: the fastest of `--repeat` runs per pair, with and
/// without the target k-d tree build (Open3D's `registration_icp` builds
/// its own), iterations and accuracy. `bench/register/open3d_icp.py DIR`
/// is the Open3D side. `--repeat 0 --cpu-only` runs no ICP at all, so a
/// profiler's counts of `--repeat 1 --cpu-only` minus those are one ICP run
/// per pair. `--open3d-criteria` drops our step thresholds.
fn icp_only(args: &[String]) {
    let dir = std::path::PathBuf::from(args.get(1).expect("icp DIR"));
    let repeat: usize = arg(args, "--repeat", 5usize);
    // Only the CPU-time phase (for instruction-counting profilers).
    let cpu_only = args.iter().any(|a| a == "--cpu-only");
    let ours: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("ours.json")).unwrap()).unwrap();
    let (_, _, mut icp_cfg) = bench_params();
    // `--open3d-criteria`: Open3D's ICPConvergenceCriteria alone (relative
    // fitness and RMSE, iteration cap), without our step thresholds.
    if args.iter().any(|a| a == "--open3d-criteria") {
        icp_cfg.translation_eps_m = 0.0;
        icp_cfg.rotation_eps_rad = 0.0;
    }
    let mut cache = std::collections::HashMap::new();
    let (mut t_icp, mut t_all, mut iters, mut ok, mut n) = (0.0, 0.0, 0, 0, 0);
    let (mut rot, mut tra) = (Vec::new(), Vec::new());
    for pair in ours["pairs"].as_array().unwrap() {
        let (s, t) = load_pair(&dir, pair, &mut cache);
        let (src, tgt) = (&cache[&s], &cache[&t]);
        let guess = mat4(&pair["global_target_from_source"]);
        let truth = mat4(&pair["truth"]);
        let (mut best_icp, mut best_all) = (f64::INFINITY, f64::INFINITY);
        let mut result = None;
        for _ in 0..if cpu_only { 0 } else { repeat } {
            let t0 = Instant::now();
            let tree = f2e_geom::KdTree::new(&tgt.points);
            let t1 = Instant::now();
            let r = icp_point_to_plane_with_index(src, tgt, &tree, &guess, &icp_cfg).unwrap();
            let t2 = Instant::now();
            best_icp = best_icp.min((t2 - t1).as_secs_f64());
            best_all = best_all.min((t2 - t0).as_secs_f64());
            result = Some(r);
        }
        let Some(r) = result else { continue };
        let (d, m) = error(&r.target_from_source, &truth);
        t_icp += best_icp;
        t_all += best_all;
        iters += r.iterations;
        n += 1;
        ok += usize::from(d < 1.0 && m < 2.0);
        rot.push(d);
        tra.push(m);
    }
    // CPU time of all the pairs' ICP, `repeat` times over: less sensitive
    // than wall time to other processes on a shared machine.
    let prepared: Vec<_> = ours["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|pair| {
            let (s, t) = (
                pair["source"].as_u64().unwrap() as usize,
                pair["target"].as_u64().unwrap() as usize,
            );
            let guess = mat4(&pair["global_target_from_source"]);
            (s, t, f2e_geom::KdTree::new(&cache[&t].points), guess)
        })
        .collect();
    let (cpu0, wall0) = (process_cpu_s(), Instant::now());
    for _ in 0..repeat {
        for (s, t, tree, guess) in &prepared {
            icp_point_to_plane_with_index(&cache[s], &cache[t], tree, guess, &icp_cfg).unwrap();
        }
    }
    let runs = (repeat * prepared.len()) as f64;
    println!(
        "{n} pairs: icp CPU {:.2} ms/pair (wall {:.2}, {} threads), best wall {:.2} ms/pair, with tree build {:.2} ms/pair, {:.2} iterations/pair, success {ok}/{n}, median {:.4} deg {:.4} mm, p99 {:.4} deg {:.4} mm",
        (process_cpu_s() - cpu0) * 1e3 / runs,
        wall0.elapsed().as_secs_f64() * 1e3 / runs,
        rayon::current_num_threads(),
        t_icp * 1e3 / n as f64,
        t_all * 1e3 / n as f64,
        iters as f64 / n as f64,
        percentile(&mut rot.clone(), 0.5),
        percentile(&mut tra.clone(), 0.5),
        percentile(&mut rot, 0.99),
        percentile(&mut tra, 0.99),
    );
}

/// User + system CPU time of this process so far, seconds (Linux).
fn process_cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name: utime and stime are the
    // 12th and 13th, in clock ticks (100 per second on Linux).
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .map(|x| x.parse().unwrap_or(0.0))
        .collect();
    f.iter().sum::<f64>() / 100.0
}

/// ICP started from the true relative pose, on noise-free and noisy
/// frames: with no noise it must stay at the truth (the simulator and the
/// back-projection agree); with noise it shows the error the noise alone causes.
fn diag(args: &[String]) {
    let seed = arg(args, "--seed", 0);
    let frames: u32 = arg(args, "--frames", 8);
    let capture = arg(args, "--capture", "robot".to_string());
    for noise in [false, true] {
        let mut sim = if capture == "hand" {
            SimConfig::hand_default(seed)
        } else {
            SimConfig::robot_default(seed)
        };
        sim.frames = frames;
        sim.noise.enabled = noise;
        sim.noise.sigma_z_per_m2 = arg(args, "--sigma", sim.noise.sigma_z_per_m2);
        sim.noise.correlated_fraction = arg(args, "--corr", sim.noise.correlated_fraction);
        sim.noise.flying_pixel_probability = arg(args, "--fly", sim.noise.flying_pixel_probability);
        sim.noise.quantize_float16 = arg(args, "--f16", sim.noise.quantize_float16);
        sim.noise.projector_shadows = arg(args, "--shadows", sim.noise.projector_shadows);
        let (clouds, poses) = clouds(&sim);
        let cfg = IcpConfig::default();
        for s in 0..clouds.len().saturating_sub(1) {
            let (src, tgt) = (&clouds[s], &clouds[s + 1]);
            let tree = f2e_geom::KdTree::new(&tgt.points);
            let truth = poses[s + 1].inverse() * poses[s];
            let r = if std::env::var("F2E_GICP").is_ok() {
                f2e_register::icp::gicp(src, tgt, &truth, &cfg).unwrap()
            } else {
                icp_point_to_plane_with_index(src, tgt, &tree, &truth, &cfg).unwrap()
            };
            let (d, m) = error(&r.target_from_source, &truth);
            // Cramér-Rao-style bound: point-to-plane residual noise of both
            // clouds (σ_z at the mean depth, √2), inflated by the number of
            // points per correlation area of the noise field.
            let (info, _) = information::information_matrix(src, tgt, &tree, &truth, 0.002);
            let z = src.points.iter().map(|p| p.z).sum::<f64>() / src.len() as f64;
            let sigma = sim.noise.sigma_z_per_m2 * z * z;
            let px_per_voxel = 0.001 * sim.camera.fx_at_640_px / z;
            let kern = sim.noise.correlation_kernel_sigma_px;
            let inflation = sim.noise.correlated_fraction
                * (4.0 * std::f64::consts::PI * kern * kern / (px_per_voxel * px_per_voxel))
                    .max(1.0)
                + (1.0 - sim.noise.correlated_fraction);
            let cov = info.try_inverse().unwrap() * (2.0 * sigma * sigma * inflation);
            let t_std = (cov[(0, 0)] + cov[(1, 1)] + cov[(2, 2)]).sqrt() * 1e3;
            let r_std = (cov[(3, 3)] + cov[(4, 4)] + cov[(5, 5)])
                .sqrt()
                .to_degrees();
            let el = r.target_from_source * truth.inverse();
            eprintln!(
                "    bound: {r_std:.4} deg {t_std:.4} mm (left error {:.4} deg {:.4} mm)",
                el.rotation_angle().to_degrees(),
                el.translation.norm() * 1e3
            );
            eprintln!(
                "noise {noise} pair {s}: {} pts, icp from truth converged {} fitness {:.3} rmse {:.3} mm, err {d:.4} deg {m:.4} mm",
                src.len(),
                r.converged,
                r.fitness,
                r.rmse_m * 1e3
            );
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("eval") => eval(&args),
        Some("export") => export(&args),
        Some("diag") => diag(&args),
        Some("icp") => icp_only(&args),
        Some("time") => time_again(&args),
        _ => eprintln!(
            "usage: register_eval eval [--seeds 0,1,2] [--frames 40] | export DIR [--seed 0] [--gap 3] [--capture robot|hand] [--repeat 1] | time DIR [--repeat 1] | icp DIR [--repeat 5]"
        ),
    }
}
