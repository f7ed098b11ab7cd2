//! The earplug (and its mould) on every distinct simulated ear, measured
//! against the true skin; or on one reconstructed ear model.
//!
//! ```sh
//! # all 24 ears (12 subjects x L/R) of the 96-recording dataset, plug built from the true surface:
//! cargo run --release -p f2e_earplug --example earplug_dataset
//! # ... and the mould of each plug:
//! cargo run --release -p f2e_earplug --example earplug_dataset -- --mould
//! # a few: --subjects 1,2 --sides L; other plugs: --vent-mm 0 (solid), --no-tab;
//! # --no-cores: mould the vent as part of the cavity instead of with core pins;
//! # --mould-voxel-mm 0.125: sample the mould finer (default 0.25)
//! # --soluble-insert: moulds with the soluble insert (the halves' undercut
//! # column then shows what it leaves)
//! # a reconstructed ear model (e.g. from `fit2ear demo --out /tmp/demo-ep`), measured on the true surface:
//! cargo run --release -p f2e_earplug --example earplug_dataset -- \
//!     --ear /tmp/demo-ep/result/ear.ply --truth /tmp/demo-ep/sim01_R_R_F/groundtruth/surface.ply \
//!     --trajectories /tmp/demo-ep/result/trajectory.tum /tmp/demo-ep/sim01_R_R_F/groundtruth/trajectory.tum \
//!     --subjects 1 --sides R --card --mould
//! ```
//!
//! Per ear: time, volume, canal length, smallest wall, the skin-contact fit
//! to the true surface plus the allowance (target ±0.1 mm), the deepest
//! penetration of the true skin beyond the allowance (target ≤ 0, with the
//! mesh-sampling tolerance) and where it is; with `--mould`, the undercut
//! left (target depth ≤ 0.2 mm), cavity vs plug volume (target 1 %), the
//! measured key clearance and the halves' checks. Then the worst case.
#![allow(clippy::unwrap_used)]

#[path = "../tests/common/sim_ear.rs"]
mod sim_ear;

use std::time::Instant;

use f2e_earplug::orientation::orient_consistently;
use f2e_earplug::{
    EarplugConfig, EarplugResult, MouldConfig, MouldCore, TriangleBvh, build_earplug,
    build_mould_with_cores, detect_anatomy,
};
use f2e_geom::Vec3;
use f2e_io::Side;

struct Args {
    subjects: Vec<usize>,
    sides: Vec<Side>,
    mould: bool,
    ear: Option<std::path::PathBuf>,
    truth: Option<std::path::PathBuf>,
    /// Estimated and true camera trajectories: the ear model is moved into
    /// the truth's frame by their best rigid fit (as `fit2ear eval` does).
    trajectories: Option<(std::path::PathBuf, std::path::PathBuf)>,
    card: bool,
    vent_mm: Option<f64>,
    pull_tab: bool,
    cores: bool,
    /// The mould's sampling voxel, mm (default: `MouldConfig`'s).
    mould_voxel_mm: Option<f64>,
    /// Moulds with the soluble insert.
    soluble_insert: bool,
}

fn parse() -> Args {
    let mut a = Args {
        subjects: (1..=12).collect(),
        sides: vec![Side::Left, Side::Right],
        mould: false,
        ear: None,
        truth: None,
        trajectories: None,
        card: false,
        vent_mm: None,
        pull_tab: true,
        cores: true,
        mould_voxel_mm: None,
        soluble_insert: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        match flag.as_str() {
            "--mould" => a.mould = true,
            "--soluble-insert" => a.soluble_insert = true,
            "--card" => a.card = true,
            "--no-tab" => a.pull_tab = false,
            "--no-cores" => a.cores = false,
            "--mould-voxel-mm" => a.mould_voxel_mm = it.next().map(|s| s.parse().unwrap()),
            "--vent-mm" => a.vent_mm = it.next().map(|s| s.parse().unwrap()),
            "--subjects" => a.subjects = sim_ear::parse_subjects(&it.next().unwrap()),
            "--sides" => a.sides = sim_ear::parse_sides(&it.next().unwrap()),
            "--ear" => a.ear = it.next().map(Into::into),
            "--truth" => a.truth = it.next().map(Into::into),
            "--trajectories" => {
                let est = it.next().unwrap().into();
                let gt = it.next().unwrap().into();
                a.trajectories = Some((est, gt));
            }
            other => panic!("unknown argument {other}"),
        }
    }
    a
}

/// Where `p` is relative to the plug's anatomy: height over the faceplate,
/// depth along the canal axis and distance from it, mm.
fn locate(plug: &EarplugResult, p: &Vec3) -> String {
    let a = &plug.anatomy;
    let h = (p - a.concha_center).dot(&a.outward);
    let t = (p - a.canal_entrance).dot(&a.canal_axis);
    let r = ((p - a.canal_entrance) - a.canal_axis * t).norm();
    format!("face{:+.1} canal{:+.1}/r{:.1}", h * 1e3, t * 1e3, r * 1e3)
}

#[derive(Default)]
struct Worst {
    contact_max_m: f64,
    penetration_m: f64,
    penetration_label: String,
    undercut_depth_m: f64,
    undercut_area_m2: f64,
    halves_undercut_depth_m: f64,
    halves_undercut_area_m2: f64,
    cavity_error: f64,
    key_error_m: f64,
    failures: usize,
}

fn main() {
    let args = parse();
    let mut config = EarplugConfig {
        pull_tab: args.pull_tab,
        ..EarplugConfig::default()
    };
    if let Some(v) = args.vent_mm {
        config.vent_diameter_m = (v > 0.0).then_some(v * 1e-3);
    }
    let mut mould_config = MouldConfig::default();
    if let Some(v) = args.mould_voxel_mm {
        mould_config.voxel_size_m = v * 1e-3;
    }
    mould_config.soluble_insert = args.soluble_insert;
    let mut worst = Worst::default();
    println!(
        "| ear | plug s | volume mm³ | canal mm | wall mm | contact n | fit p99 mm | fit max mm | fit max closed-form side mm | penetration mm | at |{}",
        if args.mould {
            " mould s | undercut mm² | undercut depth mm | halves' undercut mm² | halves' depth mm | insert mm³ | cavity err % | key gap mm | halves solid |"
        } else {
            ""
        }
    );
    println!(
        "|---|---|---|---|---|---|---|---|---|---|---|{}",
        if args.mould {
            "---|---|---|---|---|---|---|---|---|"
        } else {
            ""
        }
    );
    for &subject in &args.subjects {
        for &side in &args.sides {
            let ear = sim_ear::sim_ear(subject, side, args.card);
            // The mesh the plug is built from, and the one it is measured on.
            let (input, truth_mesh, label) = match (&args.ear, &args.truth) {
                (Some(e), Some(t)) => (
                    {
                        let mesh = f2e_io::read_ply_mesh(e).unwrap();
                        match &args.trajectories {
                            Some((est, gt)) => mesh.transformed(&sim_ear::gt_from_est(est, gt)),
                            None => mesh,
                        }
                    },
                    f2e_io::read_ply_mesh(t).unwrap(),
                    format!("{} (reconstructed)", ear.label),
                ),
                _ => (ear.mesh.clone(), ear.mesh.clone(), ear.label.clone()),
            };
            let t0 = Instant::now();
            let plug = detect_anatomy(&input, Some(&ear.hint))
                .and_then(|a| build_earplug(&input, &a, &config));
            let plug_s = t0.elapsed().as_secs_f64();
            let plug = match plug {
                Ok(p) => p,
                Err(e) => {
                    println!("| {label} | FAILED: {e} |");
                    worst.failures += 1;
                    continue;
                }
            };
            let truth = TriangleBvh::new(&orient_consistently(&truth_mesh).0);
            let fit =
                sim_ear::measure_fit(&plug, config.fit_allowance_m, &truth, &|p| ear.in_tissue(p));
            if args.ear.is_some() {
                // Reconstructed input: is the plug following its input (the
                // input's own error), or passing through it too?
                let input_bvh = TriangleBvh::new(&orient_consistently(&input).0);
                let worst_in_input = input_bvh
                    .signed_distance(&fit.penetration_at, f64::INFINITY)
                    .unwrap_or(f64::NAN);
                let true_d = truth
                    .closest_point(&fit.penetration_at, f64::INFINITY)
                    .map_or(f64::NAN, |h| h.distance_sq.sqrt());
                let input_to_truth = input_bvh
                    .closest_point(&fit.penetration_at, f64::INFINITY)
                    .map(|h| {
                        truth
                            .closest_point(&h.point, f64::INFINITY)
                            .map_or(f64::NAN, |t| t.distance_sq.sqrt())
                    })
                    .unwrap_or(f64::NAN);
                let pen: Vec<f64> = plug
                    .mesh
                    .vertices
                    .iter()
                    .map(|v| {
                        let d = truth
                            .closest_point(v, f64::INFINITY)
                            .map_or(0.0, |h| h.distance_sq.sqrt());
                        (if ear.in_tissue(v) { d } else { -d }) - config.fit_allowance_m
                    })
                    .collect();
                let frac =
                    |x: f64| pen.iter().filter(|p| **p > x).count() as f64 / pen.len() as f64;
                eprintln!(
                    "reconstructed: worst vertex {:.3} mm from the input ear (signed), {:.3} mm from the truth; the input surface there is {:.3} mm from the truth; vertices beyond the allowance by >0.1 mm {:.2} %, >0.5 mm {:.2} %, >1 mm {:.2} %",
                    worst_in_input * 1e3,
                    true_d * 1e3,
                    input_to_truth * 1e3,
                    100.0 * frac(0.1e-3),
                    100.0 * frac(0.5e-3),
                    100.0 * frac(1e-3)
                );
            }
            let at = format!(
                "{} (fit worst {})",
                locate(&plug, &fit.penetration_at),
                locate(&plug, &fit.contact_at)
            );
            print!(
                "| {label} | {plug_s:.1} | {:.0} | {:.2} | {:.2} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {at} |",
                plug.volume_m3 * 1e9,
                plug.canal_length_m * 1e3,
                plug.min_wall_thickness_m * 1e3,
                fit.contact_count,
                fit.contact_p99_m * 1e3,
                fit.contact_max_m * 1e3,
                fit.contact_closed_form_max_m * 1e3,
                fit.penetration_m * 1e3,
            );
            worst.contact_max_m = worst.contact_max_m.max(fit.contact_max_m);
            if fit.penetration_m > worst.penetration_m || worst.penetration_label.is_empty() {
                worst.penetration_m = fit.penetration_m;
                worst.penetration_label = format!("{label} at {at}");
            }
            if args.mould {
                let t0 = Instant::now();
                // The vent is formed by two core pins (it is an undercut otherwise).
                let cores: Vec<MouldCore> = match (args.cores, &plug.vent) {
                    (true, Some(v)) => MouldCore::for_vent(v).to_vec(),
                    _ => Vec::new(),
                };
                match build_mould_with_cores(&plug.mesh, &cores, &mould_config) {
                    Ok(m) => {
                        let key_err =
                            (m.key_clearance_measured_m - mould_config.key_clearance_m).abs();
                        print!(
                            " {:.1} | {:.2} | {:.3} | {:.2} | {:.3} | {:.1} | {:.3} | {:.3} | {} |",
                            t0.elapsed().as_secs_f64(),
                            m.undercut_area_m2 * 1e6,
                            m.max_undercut_depth_m * 1e3,
                            m.halves_undercut_area_m2 * 1e6,
                            m.halves_max_undercut_depth_m * 1e3,
                            m.insert.as_ref().map_or(0.0, |i| i.volume_m3 * 1e9),
                            m.cavity_volume_error * 100.0,
                            m.key_clearance_measured_m * 1e3,
                            m.checks_a.is_solid() && m.checks_b.is_solid()
                        );
                        worst.undercut_depth_m = worst.undercut_depth_m.max(m.max_undercut_depth_m);
                        worst.undercut_area_m2 = worst.undercut_area_m2.max(m.undercut_area_m2);
                        worst.halves_undercut_depth_m = worst
                            .halves_undercut_depth_m
                            .max(m.halves_max_undercut_depth_m);
                        worst.halves_undercut_area_m2 =
                            worst.halves_undercut_area_m2.max(m.halves_undercut_area_m2);
                        worst.cavity_error = worst.cavity_error.max(m.cavity_volume_error);
                        worst.key_error_m = worst.key_error_m.max(key_err);
                    }
                    Err(e) => {
                        print!(" FAILED: {e} |");
                        worst.failures += 1;
                    }
                }
            }
            println!();
        }
    }
    println!();
    println!(
        "worst: skin-contact fit {:.3} mm (target 0.1), penetration beyond the allowance {:.3} mm ({}), failures {}",
        worst.contact_max_m * 1e3,
        worst.penetration_m * 1e3,
        worst.penetration_label,
        worst.failures
    );
    if args.mould {
        println!(
            "worst mould: undercut depth {:.3} mm (target 0.2), undercut area {:.2} mm²; in the halves {:.3} mm, {:.2} mm²; cavity error {:.3} % (target 1), key clearance error {:.3} mm",
            worst.undercut_depth_m * 1e3,
            worst.undercut_area_m2 * 1e6,
            worst.halves_undercut_depth_m * 1e3,
            worst.halves_undercut_area_m2 * 1e6,
            worst.cavity_error * 100.0,
            worst.key_error_m * 1e3
        );
    }
}
