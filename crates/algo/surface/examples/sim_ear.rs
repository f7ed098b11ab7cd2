//! The surface targets on simulated recordings: fuse the frames of
//! `f2e_sim` robot scans at their TRUE poses, build the ear model, and
//! measure it against the true surface inside the 25 mm ear ball
//! (completeness on the part the cameras saw). Prints a markdown table and
//! writes rendered views to `docs/surface/`:
//! `cargo run --release -p f2e_surface --example sim_ear -- [seeds] [--card] [--voxel-mm 0.5] [--carve-guard 0] [--png]`.

use f2e_geom::{PinholeCamera, Se3, Vec3};
use f2e_sim::{SimConfig, simulate_in_memory};
use f2e_surface::{
    EarModelConfig, SurfaceMetricsConfig, TsdfConfig, TsdfVolume, VisibilityConfig, ear_model,
    estimate_ear_region, render_views, surface_metrics_with, visible_triangles,
};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let card = args.iter().any(|a| a == "--card");
    let png = args.iter().any(|a| a == "--png");
    let voxel_mm: f64 = args
        .iter()
        .position(|a| a == "--voxel-mm")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.5);
    let guard_at = args.iter().position(|a| a == "--carve-guard");
    let carve_guard_px: u32 = guard_at
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(TsdfConfig::default().carve_guard_px);
    let seeds: Vec<u64> = args
        .iter()
        .enumerate()
        .filter(|(i, _)| guard_at.is_none_or(|g| *i != g + 1))
        .filter_map(|(_, a)| a.parse().ok())
        .filter(|s| *s as f64 != voxel_mm)
        .collect();
    let seeds = if seeds.is_empty() { vec![1] } else { seeds };
    println!(
        "| seed | card | voxel | frames | fuse s | Chamfer mm | acc mm | compl mm | compl@0.5 (seen) | p95 mm | ear Chamfer mm | ear compl@0.5 | region err mm |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for seed in seeds {
        let config = SimConfig {
            feature_card: card,
            ..SimConfig::robot_default(seed)
        };
        let (rec, truth) = simulate_in_memory(&config)?;
        let tsdf = TsdfConfig {
            voxel_size_m: voxel_mm * 1e-3,
            carve_guard_px,
            ..TsdfConfig::default()
        };
        let mut volume = TsdfVolume::new(&tsdf)?;
        let t0 = Instant::now();
        let mut views: Vec<(PinholeCamera, Se3)> = Vec::new();
        for (frame, (_, pose)) in rec.frames.iter().zip(&truth.world_from_camera) {
            let rgb = frame.rgb_view();
            volume.integrate(
                &frame.depth.depth_m,
                frame.depth.width,
                frame.depth.height,
                &frame.camera,
                pose,
                rgb,
            )?;
            views.push((frame.camera, *pose));
        }
        let mesh = volume.extract_mesh();
        let fuse_s = t0.elapsed().as_secs_f64();
        let center = truth.landmarks.ear_center;
        let radius = 0.025;
        let seen = visible_triangles(
            &truth.surface,
            &views,
            Some((center, radius)),
            &VisibilityConfig::default(),
        );
        let mcfg = SurfaceMetricsConfig::default();
        let m = surface_metrics_with(&mesh, &truth.surface, Some(&seen), &center, radius, &mcfg);
        let poses: Vec<Se3> = views.iter().map(|(_, p)| *p).collect();
        let region = estimate_ear_region(&poses, radius)?;
        let ear = ear_model(&mesh, &region, &EarModelConfig::default())?;
        let e = surface_metrics_with(
            &ear.mesh,
            &truth.surface,
            Some(&seen),
            &center,
            radius,
            &mcfg,
        );
        println!(
            "| {seed} | {card} | {voxel_mm} mm | {} | {fuse_s:.2} | {:.4} | {:.4} | {:.4} | {:.3} | {:.4} | {:.4} | {:.3} | {:.1} |",
            rec.frames.len(),
            m.chamfer_m * 1e3,
            m.accuracy_mean_m * 1e3,
            m.completeness_mean_m * 1e3,
            m.thresholds[1].completeness,
            m.p95_m * 1e3,
            e.chamfer_m * 1e3,
            e.thresholds[1].completeness,
            (region.center_in_world - center).norm() * 1e3
        );
        eprintln!("ear model report: {:?}", ear.report);
        if png {
            let out =
                std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../docs/surface");
            std::fs::create_dir_all(&out)?;
            let out_dir = region.outward_in_world;
            let side = out_dir
                .cross(&Vec3::z())
                .try_normalize(1e-9)
                .unwrap_or(Vec3::x());
            let dirs = [
                out_dir,
                (out_dir + side * 0.8).normalize(),
                (out_dir - side * 0.8).normalize(),
            ];
            let img = render_views(&[(&ear.mesh, [210, 160, 140])], 480, 480, &dirs);
            let name = format!(
                "ear_model_seed{seed}{}.png",
                if card { "_card" } else { "" }
            );
            image::save_buffer(
                out.join(&name),
                &img.pixels,
                img.width,
                img.height,
                image::ColorType::Rgb8,
            )?;
            let mut plain = ear.mesh.clone();
            plain.colors = None;
            let img = render_views(&[(&plain, [225, 185, 165])], 480, 480, &dirs);
            let name = format!(
                "ear_model_seed{seed}{}_shaded.png",
                if card { "_card" } else { "" }
            );
            image::save_buffer(
                out.join(&name),
                &img.pixels,
                img.width,
                img.height,
                image::ColorType::Rgb8,
            )?;
            let mut full = mesh.clone();
            full.colors = mesh.colors.clone();
            let img = render_views(&[(&full, [200, 200, 200])], 480, 480, &dirs[..1]);
            let name = format!(
                "fused_scan_seed{seed}{}.png",
                if card { "_card" } else { "" }
            );
            image::save_buffer(
                out.join(&name),
                &img.pixels,
                img.width,
                img.height,
                image::ColorType::Rgb8,
            )?;
        }
    }
    Ok(())
}
