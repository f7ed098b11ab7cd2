//! The earplug on simulated ears (f2e_sim ground-truth surfaces): anatomy
//! against the simulator's landmarks, the printable-solid checks, and the fit
//! of the plug to the true skin, measured independently of the construction
//! (closed-form side test, exact unsigned distance; `common/sim_ear.rs`).
//!
//! One ear takes a few seconds in release. All 24 distinct ears of the
//! 96-recording dataset (12 subjects x 2 sides; capture and card do not change
//! the ear) run with `cargo test -p f2e_earplug --release --test earplug_sim
//! -- --ignored`, or as a table with `cargo run --release -p f2e_earplug
//! --example earplug_dataset`.
#![allow(clippy::unwrap_used)]

#[path = "common/sim_ear.rs"]
mod sim_ear;

use f2e_earplug::orientation::orient_consistently;
use f2e_earplug::{EarHint, EarplugConfig, TriangleBvh, build_earplug, check_mesh, detect_anatomy};
use f2e_io::Side;
use sim_ear::SimEar;

/// Skin-contact surface vs true skin + allowance (issue 6).
const CONTACT_TOLERANCE_M: f64 = 0.1e-3;
/// Marching cubes cuts corners where the faceplate meets the skin at a
/// grazing angle: the plug may cross the offset skin by a fraction of a
/// voxel there, never more.
const PENETRATION_TOLERANCE_M: f64 = 0.05e-3;

/// Builds and measures; returns (contact max, penetration, entrance error), m, and the axis error, degrees.
fn run_case(ear: &SimEar, config: &EarplugConfig) -> (f64, f64, f64, f64) {
    let anatomy = detect_anatomy(&ear.mesh, Some(&ear.hint)).unwrap();
    let lm = &ear.scene.landmarks;
    let entrance_err = (anatomy.canal_entrance - lm.canal_entrance).norm();
    let angle = anatomy
        .canal_axis
        .dot(&lm.canal_axis)
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    let plug = build_earplug(&ear.mesh, &anatomy, config).unwrap();
    let report = check_mesh(&plug.mesh);
    assert!(report.is_solid(), "{}: {}", ear.label, report.failures());
    assert_eq!(report.components, 1);
    let truth = TriangleBvh::new(&orient_consistently(&ear.mesh).0);
    let fit = sim_ear::measure_fit(&plug, config.fit_allowance_m, &truth, &|p| ear.in_tissue(p));
    eprintln!(
        "{}: entrance err {:.2} mm, axis {:.1} deg, volume {:.0} mm3, canal {:.2} mm, wall {:.2} mm, {} contact vertices, fit p99 {:.3} max {:.4} mm, penetration {:.4} mm",
        ear.label,
        entrance_err * 1e3,
        angle,
        plug.volume_m3 * 1e9,
        plug.canal_length_m * 1e3,
        plug.min_wall_thickness_m * 1e3,
        fit.contact_count,
        fit.contact_p99_m * 1e3,
        fit.contact_max_m * 1e3,
        fit.penetration_m * 1e3
    );
    assert!(
        fit.contact_count > 1000,
        "{}: too few contact vertices",
        ear.label
    );
    // The maximum is bounded by the contact classification (within half a
    // voxel of the offset input skin); the 99th percentile says more.
    assert!(
        fit.contact_p99_m < 0.05e-3,
        "{}: contact fit p99 {} m",
        ear.label,
        fit.contact_p99_m
    );
    (fit.contact_max_m, fit.penetration_m, entrance_err, angle)
}

#[test]
fn earplug_on_one_simulated_ear() {
    let ear = sim_ear::sim_ear(2, Side::Left, false);
    let (contact, penetration, entrance_err, angle) = run_case(&ear, &EarplugConfig::default());
    assert!(
        entrance_err < 3e-3,
        "canal entrance {entrance_err} m from truth"
    );
    assert!(angle < 20.0, "canal axis {angle} deg from truth");
    assert!(contact < CONTACT_TOLERANCE_M, "skin fit {contact} m");
    assert!(
        penetration < PENETRATION_TOLERANCE_M,
        "passes through the true skin by {penetration} m beyond the allowance"
    );
}

/// The vent takes its bore from the plug and nothing more. On this ear the
/// solid has sealed pockets inside (filled): samples of the canal's lumen
/// more than a millimetre from the skin whose nearest skin is the rim of a
/// crack in the simulator's surface (where the canal tube's trimmed edge
/// misses the skin under a steep concha wall), so they count as "behind a
/// hole", i.e. tissue. A bore made before the filling opened them to the
/// air, and the plug lost 1126 of its 2303 mm³ (then), the canal part with them.
#[test]
fn the_vent_takes_only_its_bore() {
    let ear = sim_ear::sim_ear(9, Side::Left, false);
    let anatomy = detect_anatomy(&ear.mesh, Some(&ear.hint)).unwrap();
    let vented = EarplugConfig::default();
    let solid = EarplugConfig {
        vent_diameter_m: None,
        ..vented.clone()
    };
    let with_vent = build_earplug(&ear.mesh, &anatomy, &vented).unwrap();
    let without = build_earplug(&ear.mesh, &anatomy, &solid).unwrap();
    let bore = with_vent.vent.unwrap();
    let length_m = (bore.path[1] - bore.path[0]).norm() + (bore.path[2] - bore.path[1]).norm();
    // The bore's volume if all of its centreline lay in the plug: an upper bound.
    let bore_m3 = std::f64::consts::PI * bore.radius_m.powi(2) * length_m;
    let lost_m3 = without.volume_m3 - with_vent.volume_m3;
    eprintln!(
        "{}: {:.0} mm3 without the vent, {:.0} with it, bore at most {:.1} mm3",
        ear.label,
        without.volume_m3 * 1e9,
        with_vent.volume_m3 * 1e9,
        bore_m3 * 1e9
    );
    assert!(
        lost_m3 > 0.0 && lost_m3 < 1.2 * bore_m3,
        "the vent took {} mm3, its bore at most {} mm3",
        lost_m3 * 1e9,
        bore_m3 * 1e9
    );
    assert!((with_vent.canal_length_m - without.canal_length_m).abs() < 0.5e-3);
}

/// The side test itself: points well above / below the skin of the concha
/// floor and inside the canal lumen are classified as the simulator built them.
#[test]
fn closed_form_side_test_matches_the_landmarks() {
    let ear = sim_ear::sim_ear(2, Side::Left, false);
    let lm = &ear.scene.landmarks;
    // 3 mm into the canal along its axis: air (the lumen).
    assert!(!ear.in_tissue(&(lm.canal_entrance + lm.canal_axis * 3e-3)));
    // 30 mm out of the head over the ear centre: air.
    assert!(!ear.in_tissue(&(lm.ear_center + lm.ear_outward * 0.03)));
    // 15 mm into the head below the ear centre, away from the canal: tissue.
    assert!(ear.in_tissue(&(lm.ear_center - lm.ear_outward * 0.015 + lm.ear_up * 0.012)));
}

/// A phone-derived hint is rough: the outward may be tilted by tens of
/// degrees and the centre off by most of a concha. Under such a tilt the
/// deepest point along the given outward is no longer in the canal (with a
/// single start, "tilt forward" tracked a crevice 32 mm away on this ear).
#[test]
fn anatomy_survives_a_tilted_offset_hint() {
    let ear = sim_ear::sim_ear(2, Side::Left, false);
    let lm = ear.scene.landmarks;
    let tilt = 25f64.to_radians().tan();
    for (name, dir) in [
        ("up", lm.ear_up),
        ("down", -lm.ear_up),
        ("forward", lm.ear_forward),
        ("back", -lm.ear_forward),
    ] {
        let hint = EarHint {
            ear_center: lm.ear_center - dir * 0.008,
            outward: (lm.ear_outward + dir * tilt).normalize(),
        };
        let a = detect_anatomy(&ear.mesh, Some(&hint)).unwrap();
        let entrance_err = (a.canal_entrance - lm.canal_entrance).norm();
        let angle = a.canal_axis.dot(&lm.canal_axis).clamp(-1.0, 1.0).acos();
        assert!(
            entrance_err < 3e-3 && angle < 20f64.to_radians(),
            "tilt {name}: entrance off by {:.2} mm, axis by {:.1} deg",
            entrance_err * 1e3,
            angle.to_degrees()
        );
    }
}

/// With no hint (the centroid and mean normal stand in), the track seeded
/// along the rough outward on these two ears runs along the canal wall it
/// saw and its circle refinement would turn it further than allowed: its
/// axis was 25.6 and 27.8 degrees off. Other seeds' tracks of the same
/// canal, refined, measure it.
#[test]
fn a_refined_track_measures_the_canal() {
    for (subject, side) in [(9, Side::Left), (12, Side::Left)] {
        let ear = sim_ear::sim_ear(subject, side, false);
        let lm = ear.scene.landmarks;
        let a = detect_anatomy(&ear.mesh, None).unwrap();
        let entrance_err = (a.canal_entrance - lm.canal_entrance).norm();
        let angle = a.canal_axis.dot(&lm.canal_axis).clamp(-1.0, 1.0).acos();
        assert!(
            entrance_err < 3e-3 && angle < 15f64.to_radians(),
            "S{subject:02} {side:?}: entrance off by {:.2} mm, axis by {:.1} deg",
            entrance_err * 1e3,
            angle.to_degrees()
        );
        let search = f2e_earplug::canal_candidates(&ear.mesh, None).unwrap();
        assert!(search.candidates[0].refined);
    }
}

/// All 24 ears, raw simulated surfaces (a soup of trimmed pieces, not
/// filtered by `plug_surface` here; `cargo run --release -p f2e_earplug
/// --example earplug_dataset` prints all 24). Known failures (2026-12-21):
/// S08 L, S08 R, S09 L, S09 R, on penetration (0.087, 0.124, 0.100,
/// 0.062 mm beyond the allowance; at most 0.048 mm on the other 20). On
/// these four the concha wall rises so steeply over the canal that it runs
/// nearly along the canal tube, and the simulator's trimmed skin and tube
/// leave a crack between them there (two open edges 0.65 mm apart on S09
/// L): the plug follows the skin into it. The contact fit is within
/// 0.100 mm on all 24, but its 99th percentile, 0.040-0.051 mm, is over
/// [`run_case`]'s 0.05 mm on S04 L and S11 R too (0.006-0.014 mm before the
/// concha bowl was grown across the soup's seams, when these plugs had half
/// the concha the pipeline gives; the larger bowl has more grazing contact).
#[test]
#[ignore = "all 24 ears: about 2 minutes in release on 2 cores; run with --ignored"]
fn earplug_on_all_simulated_ears() {
    let config = EarplugConfig::default();
    let (mut contact, mut penetration) = (0.0f64, f64::NEG_INFINITY);
    for subject in 1..=12 {
        for side in [Side::Left, Side::Right] {
            let r = run_case(&sim_ear::sim_ear(subject, side, false), &config);
            contact = contact.max(r.0);
            penetration = penetration.max(r.1);
            // Anatomy is printed, not asserted here: the detector's entrance
            // (where the canal widens) and axis (a straight fit of the bent
            // canal) differ from the simulator's landmarks by up to 1.1 mm
            // and 6.4 degrees with this rough hint (1.8 mm and 16 degrees
            // before the tenth session's circle-fitted centreline;
            // `--example anatomy_robustness` prints them all).
        }
    }
    eprintln!(
        "worst: fit {:.4} mm, penetration {:.4} mm",
        contact * 1e3,
        penetration * 1e3
    );
    assert!(contact < CONTACT_TOLERANCE_M && penetration < PENETRATION_TOLERANCE_M);
}

/// A scan sees the canal from outside, often only one wall of it. On the
/// part of the true surface a simulated sweep sees, the canal entrance
/// must still be found on the canal's centreline, not pulled towards the
/// seen wall (the slabs' centroids were, by 2-3 mm on reconstructed ears),
/// and the axis along the canal.
#[test]
fn anatomy_on_the_surface_a_sweep_saw() {
    for (subject, side, capture) in [
        (3, Side::Left, f2e_io::Capture::Hand),
        (6, Side::Right, f2e_io::Capture::Robot),
        (10, Side::Left, f2e_io::Capture::Robot),
    ] {
        let cfg = f2e_sim::config::SimConfig {
            subject: format!("S{subject:02}"),
            side,
            capture,
            frames: 20,
            camera: f2e_sim::config::CameraConfig {
                width: 320,
                height: 240,
                ..Default::default()
            },
            ..Default::default()
        };
        let (rec, gt) = f2e_sim::simulate::simulate_in_memory(&cfg).unwrap();
        let ear = sim_ear::sim_ear(subject, side, false);
        let camera = rec.frames[0].camera;
        let views: Vec<_> = gt
            .world_from_camera
            .iter()
            .map(|(_, p)| (camera, *p))
            .collect();
        let seen =
            f2e_surface::metrics::visible_triangles(&ear.mesh, &views, None, &Default::default());
        let mut mesh = ear.mesh.clone();
        let mut k = 0;
        mesh.triangles.retain(|_| {
            k += 1;
            seen[k - 1]
        });
        let lm = ear.scene.landmarks;
        let a = detect_anatomy(&mesh, None).unwrap();
        let offset = a.canal_entrance - lm.canal_entrance;
        let across = (offset - lm.canal_axis * offset.dot(&lm.canal_axis)).norm();
        let angle = a
            .canal_axis
            .dot(&lm.canal_axis)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        eprintln!(
            "{}: entrance off {:.2} mm ({:.2} mm across the canal), axis {:.1} deg, radius {:.2} mm, seen {:.1} mm",
            ear.label,
            offset.norm() * 1e3,
            across * 1e3,
            angle,
            a.canal_radius_m * 1e3,
            a.canal_seen_depth_m * 1e3
        );
        // Slab centroids put S03 L 1.24 mm across and 10.9 degrees off here.
        assert!(across < 0.8e-3 && angle < 10.0, "{}", ear.label);
        assert!(offset.norm() < 3.5e-3, "{}", ear.label);
    }
}
