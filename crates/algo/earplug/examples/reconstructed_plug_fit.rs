//! The earplugs of a `fit2ear batch` output (built from reconstructed ear
//! models at estimated poses) against the simulator's true skin, with the
//! closed-form side test of `tests/common/sim_ear.rs`: how far each plug
//! passes into the true tissue beyond its fit allowance, and how far the
//! true skin is from where the allowance puts its contact surface.
//!
//! ```sh
//! cargo run --release -p f2e_earplug --example reconstructed_plug_fit -- BATCH_OUT DATASET [--where]
//! ```
//!
//! Each plug is placed in the true frame as `fit2ear eval` places it
//! (`f2e_eval::scene_alignment`). Contact vertices are those within
//! 0.05 mm of the allowance from the ear model (`ear.ply`) the plug was
//! built from. Why not the true mesh's own normals: the simulator's true
//! surface is a soup of trimmed pieces whose seams and thin lids over the
//! canal mouth flip its pseudonormal side (a mesh-sign reading put
//! S01_L_R's plug 1.1 mm into the skin where the closed form says 0.14 mm).
#![allow(clippy::unwrap_used)]

#[path = "../tests/common/sim_ear.rs"]
mod sim_ear;

use f2e_earplug::TriangleBvh;
use f2e_earplug::orientation::orient_consistently;
use f2e_io::Side;
use rayon::prelude::*;

/// Contact band around the allowance, from the ear model, m.
const CONTACT_BAND_M: f64 = 0.05e-3;
/// Penetration beyond the allowance that counts, m (the ±0.1 mm fit target).
const TOLERANCE_M: f64 = 0.1e-3;
/// The eval's ear region, m.
const EAR_REGION_M: f64 = 0.025;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (out, dataset) = (
        std::path::PathBuf::from(&args[0]),
        std::path::PathBuf::from(&args[1]),
    );
    // --where: also print where each plug's worst contact vertex is.
    let show_where = args.iter().any(|a| a == "--where");
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("earplug.stl").exists())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    println!(
        "| recording | contact n | contact median mm | p95 mm | max mm | beyond allowance max mm | vertices > 0.1 mm |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut worst = (f64::NEG_INFINITY, String::new());
    let mut p95s = Vec::new();
    for name in names {
        // SNN_L_... : subject and side.
        let (Some(subject), Some(side)) = (
            name.get(1..3).and_then(|s| s.parse::<usize>().ok()),
            match name.get(4..5) {
                Some("L") => Some(Side::Left),
                Some("R") => Some(Side::Right),
                _ => None,
            },
        ) else {
            continue;
        };
        let (rec, res) = (dataset.join(&name), out.join(&name));
        let gt = f2e_io::read_groundtruth(&rec).unwrap().unwrap();
        let est: Vec<(f64, f2e_geom::Se3)> = f2e_io::read_tum(&res.join("trajectory.tum")).unwrap();
        let ear = sim_ear::sim_ear(subject, side, false);
        let gt_from_est = f2e_eval::scene_alignment(
            &est,
            &gt.world_from_camera,
            &ear.scene.landmarks.ear_center,
            EAR_REGION_M,
        )
        .unwrap();
        let plug = f2e_io::read_stl(&res.join("earplug.stl"))
            .unwrap()
            .transformed(&gt_from_est);
        let model = f2e_io::read_ply_mesh(&res.join("ear.ply"))
            .unwrap()
            .transformed(&gt_from_est);
        let truth = TriangleBvh::new(&orient_consistently(&ear.mesh).0);
        let model = TriangleBvh::new(&orient_consistently(&model).0);
        // The default allowance (`EarplugConfig`), as `fit2ear batch` builds.
        let fit_m = f2e_earplug::EarplugConfig::default().fit_allowance_m;
        // Per vertex: (signed distance to the model, closed-form signed
        // distance to the truth), negative in the tissue.
        let d: Vec<(f64, f64)> = plug
            .vertices
            .par_iter()
            .map(|v| {
                let m = model.signed_distance(v, 0.01).unwrap_or(f64::INFINITY);
                let t = truth
                    .closest_point(v, f64::INFINITY)
                    .map_or(f64::INFINITY, |h| h.distance_sq.sqrt());
                (m, if ear.in_tissue(v) { -t } else { t })
            })
            .collect();
        let mut contact: Vec<f64> = d
            .iter()
            .filter(|(m, _)| (m + fit_m).abs() <= CONTACT_BAND_M)
            .map(|(_, t)| (t + fit_m).abs())
            .collect();
        if show_where {
            let lm = &ear.scene.landmarks;
            if let Some((err, v)) = d
                .iter()
                .zip(&plug.vertices)
                .filter(|((m, _), _)| (m + fit_m).abs() <= CONTACT_BAND_M)
                .map(|((_, t), v)| ((t + fit_m).abs(), *v))
                .max_by(|a, b| a.0.total_cmp(&b.0))
            {
                let rel = v - lm.canal_entrance;
                eprintln!(
                    "{name}: worst contact {:.2} mm at {:+.1} mm along the canal, {:.1} off, {:+.1} mm outward of the ear centre, in tissue {} xyz {} {} {}",
                    err * 1e3,
                    rel.dot(&lm.canal_axis) * 1e3,
                    (rel - lm.canal_axis * rel.dot(&lm.canal_axis)).norm() * 1e3,
                    (v - lm.ear_center).dot(&lm.ear_outward) * 1e3,
                    ear.in_tissue(&v),
                    v.x,
                    v.y,
                    v.z
                );
            }
        }
        contact.sort_by(f64::total_cmp);
        let q = |x: f64| contact[((contact.len() - 1) as f64 * x).round() as usize];
        let beyond: Vec<f64> = d.iter().map(|(_, t)| -t - fit_m).collect();
        let (max_beyond, at, at_model) = beyond
            .iter()
            .zip(&plug.vertices)
            .zip(&d)
            .map(|((b, v), (m, _))| (*b, *v, *m))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or((f64::NEG_INFINITY, f2e_geom::Vec3::zeros(), f64::NAN));
        // Where: depth past the true entrance along the true axis, and off it.
        let lm = &ear.scene.landmarks;
        let rel = at - lm.canal_entrance;
        let depth = rel.dot(&lm.canal_axis);
        let off_axis = (rel - lm.canal_axis * depth).norm();
        let share =
            beyond.iter().filter(|&&b| b > TOLERANCE_M).count() as f64 / beyond.len() as f64;
        println!(
            "| {name} | {} | {:.3} | {:.3} | {:.3} | {:.3} ({:+.1} mm along the canal, {:.1} off its axis; {:+.2} from the model) | {:.2} % |",
            contact.len(),
            q(0.5) * 1e3,
            q(0.95) * 1e3,
            contact.last().copied().unwrap_or(f64::NAN) * 1e3,
            max_beyond * 1e3,
            depth * 1e3,
            off_axis * 1e3,
            at_model * 1e3,
            share * 100.0
        );
        p95s.push(q(0.95));
        if max_beyond > worst.0 {
            worst = (max_beyond, name.clone());
        }
    }
    p95s.sort_by(f64::total_cmp);
    if let Some(m) = p95s.get(p95s.len() / 2) {
        println!(
            "median contact p95 {:.3} mm; deepest beyond the allowance {:.3} mm ({})",
            m * 1e3,
            worst.0 * 1e3,
            worst.1
        );
    }
}
