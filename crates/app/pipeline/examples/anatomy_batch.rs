//! Every canal track the anatomy detector considers on the ear models of a
//! `fit2ear batch` output, against the simulator's true canal: which track
//! was chosen, and whether the true canal was among the candidates. For
//! tuning the detector on reconstructed (not true) ear models.
//!
//! ```sh
//! cargo run --release -p f2e_pipeline --example anatomy_batch -- BATCH_OUT DATASET [--all|--csv|--detect] [--hint]
//! ```
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use f2e_geom::Se3;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(&args[0]);
    let dataset = PathBuf::from(&args[1]);
    let all = args.iter().any(|a| a == "--all");
    let use_hint = args.iter().any(|a| a == "--hint");
    let csv = args.iter().any(|a| a == "--csv");
    let detect = args.iter().any(|a| a == "--detect");
    let config = f2e_earplug::EarplugConfig::default();
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("ear.ply").exists() && e.path().join("summary.json").exists())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let (mut chosen_ok, mut present, mut total) = (0, 0, 0);
    println!("recording   rank  score   seen_mm r_mm  cover  entr_mm depth_mm axis_deg inward_deg");
    for name in names {
        let dir = out.join(&name);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        let Some(g) = summary.pointer("/eval/trajectory/gt_from_est") else {
            continue;
        };
        let gt_from_est: Se3 = serde_json::from_value(g.clone()).unwrap();
        let Some(gt) = f2e_io::read_groundtruth(&dataset.join(&name)).unwrap() else {
            continue;
        };
        let ear = f2e_io::read_ply_mesh(&dir.join("ear.ply")).unwrap();
        let skin = f2e_earplug::plug_surface(&ear, &config);
        let hint = use_hint.then(|| {
            let poses: Vec<Se3> = f2e_io::read_tum(&dir.join("trajectory.tum"))
                .unwrap()
                .into_iter()
                .map(|(_, p)| p)
                .collect();
            let region = f2e_surface::estimate_ear_region(
                &poses,
                f2e_pipeline::reconstruct::EAR_CROP_RADIUS_M,
            )
            .unwrap();
            f2e_earplug::EarHint {
                ear_center: region.center_in_world,
                outward: region.outward_in_world,
            }
        });
        if let Some(h) = &hint
            && args.iter().any(|a| a == "--print-hint")
        {
            let c = h.ear_center;
            let o = h.outward;
            println!(
                "hint {name} --hint-center {},{},{} --hint-outward {},{},{}",
                c.x, c.y, c.z, o.x, o.y, o.z
            );
            continue;
        }
        if detect {
            // What the pipeline's first attempt builds on: detect_anatomy.
            total += 1;
            match f2e_earplug::detect_anatomy(&skin, hint.as_ref()) {
                Ok(a) => {
                    let m =
                        f2e_pipeline::evaluate::anatomy_metrics(&gt.truth, &gt_from_est, &a, None)
                            .unwrap();
                    chosen_ok += m.found() as usize;
                    present += (m.entrance_error_m > 6e-3 || m.axis_error_deg > 30.0) as usize;
                    println!(
                        "{name:11} entrance {:6.2} mm ({:+6.2} along) axis {:5.1} deg{}",
                        m.entrance_error_m * 1e3,
                        m.entrance_depth_error_m * 1e3,
                        m.axis_error_deg,
                        if m.found() { "  ok" } else { "" }
                    );
                }
                Err(e) => println!("{name:11} error {e}"),
            }
            continue;
        }
        let (tracks, outward, center) = match f2e_earplug::canal_candidates(&skin, hint.as_ref()) {
            Ok(s) => (s.candidates, s.outward, s.center),
            Err(e) => {
                println!("{name:11} error {e}");
                continue;
            }
        };
        total += 1;
        let mut any = false;
        for (k, t) in tracks.iter().enumerate() {
            let a = f2e_earplug::EarAnatomy {
                canal_entrance: t.entrance,
                canal_axis: t.axis,
                canal_radius_m: t.radius_m,
                canal_seen_depth_m: t.seen_depth_m,
                concha_center: t.entrance,
                concha_radius_m: 0.0,
                outward,
                concha_depth_m: 0.0,
            };
            let m =
                f2e_pipeline::evaluate::anatomy_metrics(&gt.truth, &gt_from_est, &a, None).unwrap();
            any |= m.found() && t.score.is_finite();
            if k == 0 && m.found() {
                chosen_ok += 1;
            }
            if csv {
                let rel = t.entrance - center;
                let deep = (skin.vertices[t.deepest_vertex] - center).dot(&outward);
                println!(
                    "csv,{name},{k},{},{},{},{},{},{},{},{},{},{},{}",
                    t.seed_rank,
                    t.score,
                    t.seen_depth_m * 1e3,
                    t.radius_m * 1e3,
                    t.ring_coverage,
                    (-t.axis.dot(&outward)).clamp(-1.0, 1.0).acos().to_degrees(),
                    (rel - outward * rel.dot(&outward)).norm() * 1e3,
                    deep * 1e3,
                    m.entrance_error_m * 1e3,
                    m.entrance_depth_error_m * 1e3,
                    m.axis_error_deg,
                );
                continue;
            }
            if k == 0 || all {
                println!(
                    "{:11} {:4} {:7.4} {:6.1} {:5.2} {:5.2} {:7.2} {:8.2} {:8.1} {:8.1}{}",
                    if k == 0 { name.as_str() } else { "" },
                    t.seed_rank,
                    t.score,
                    t.seen_depth_m * 1e3,
                    t.radius_m * 1e3,
                    t.ring_coverage,
                    m.entrance_error_m * 1e3,
                    m.entrance_depth_error_m * 1e3,
                    m.axis_error_deg,
                    (-t.axis.dot(&outward)).clamp(-1.0, 1.0).acos().to_degrees(),
                    if m.found() { "  ok" } else { "" }
                );
            }
        }
        present += any as usize;
    }
    if detect {
        println!(
            "detected anatomy in the canal: {chosen_ok}/{total}; far off (> 6 mm or > 30 deg): {present}/{total}"
        );
    } else {
        println!(
            "chosen track in the canal: {chosen_ok}/{total}; a candidate in the canal: {present}/{total}"
        );
    }
}
