//! The main job end to end against the simulator's ground truth: a short
//! robot scan with the feature card, `fit2ear reconstruct`, then the same
//! depth frames meshed at the true poses (`fit2ear mesh`), and a broken
//! recording that must fail cleanly without leaving an output folder.
#![allow(clippy::unwrap_used)]

mod common;

use common::{Scratch, fit2ear, fit2ear_ok as ok};
use std::path::Path;

/// A 4x4 row-major matrix of `truth.json` as a transform.
fn truth_transform(v: &serde_json::Value) -> f2e_geom::Se3 {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    let m = f2e_geom::Mat4::from_fn(|r, c| rows[r][c]);
    f2e_geom::Se3::from_matrix(&m).unwrap()
}

/// `estimate`'s rotation error about each axis of its right-hand frame
/// (the camera), rad.
fn rotation_error(estimate: &f2e_geom::Se3, truth: &f2e_geom::Se3) -> f2e_geom::Vec3 {
    (truth.rotation.inverse() * estimate.rotation).log()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn surface_metric(eval: &serde_json::Value, key: &str) -> f64 {
    eval["surface"][key].as_f64().unwrap()
}

fn completeness_at_half_mm(eval: &serde_json::Value) -> f64 {
    let t = eval["surface"]["thresholds"].as_array().unwrap();
    t.iter()
        .find(|r| (r["threshold_m"].as_f64().unwrap() - 0.0005).abs() < 1e-9)
        .unwrap()["completeness"]
        .as_f64()
        .unwrap()
}

#[test]
fn robot_scan_with_card_reconstructs_close_to_the_truth() {
    let tmp = Scratch::new("robot");
    let rec = tmp.path().join("rec");
    let (rec_s, out) = (rec.to_str().unwrap(), tmp.path().join("out"));
    ok(&[
        "simulate", "--out", rec_s, "--card", "--frames", "40", "--seed", "7",
    ]);
    ok(&["reconstruct", rec_s, "--out", out.to_str().unwrap()]);
    for f in [
        "trajectory.tum",
        "calibration.json",
        "ear.ply",
        "ear.stl",
        "earplug.stl",
        "earplug.3mf",
        "config.toml",
        "summary.json",
        "report.html",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // The calibration's sigmas (the graph's marginals) cover its errors:
    // on the 96 recordings the errors' RMS was 0.7-0.9 sigma per axis for
    // the hand-eye and the camera-IMU rotation.
    let calibration = json(&out.join("calibration.json"));
    let truth = json(&rec.join("groundtruth/truth.json"));
    let se3 =
        |v: &serde_json::Value| -> f2e_geom::Se3 { serde_json::from_value(v.clone()).unwrap() };
    let sigma3 =
        |v: &serde_json::Value| -> f2e_geom::Vec3 { serde_json::from_value(v.clone()).unwrap() };
    let imu = rotation_error(
        &se3(&calibration["imu_from_camera"]),
        &truth_transform(&truth["imu_from_camera"]),
    );
    let imu_sigma = sigma3(&calibration["imu_from_camera_rotation_sigma_rad"]);
    let hand_eye = rotation_error(
        &se3(&calibration["flange_from_camera"]),
        &truth_transform(&truth["flange_from_camera"]),
    );
    let hand_eye_sigma = sigma3(&calibration["flange_from_camera_sigma"]["rotation_rad"]);
    eprintln!(
        "camera-IMU error {imu:?} sigma {imu_sigma:?}; hand-eye {hand_eye:?} sigma {hand_eye_sigma:?}"
    );
    for a in 0..3 {
        assert!(
            imu_sigma[a] > 0.0 && imu[a].abs() < 4.0 * imu_sigma[a],
            "camera-IMU axis {a}"
        );
        assert!(
            hand_eye_sigma[a] > 0.0 && hand_eye[a].abs() < 4.0 * hand_eye_sigma[a],
            "hand-eye axis {a}"
        );
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("Calibration (estimated)")
            && html.contains("hand-eye rotation")
            && html.contains(" ± "),
        "the report shows the calibration with its sigmas"
    );
    let summary = json(&out.join("summary.json"));
    let eval = &summary["eval"];
    // The fusion's time, stage by stage, within its total.
    let report = &summary["trajectory"];
    let stages = &report["fusion_stage_seconds"];
    let parts: Vec<f64> = [
        "consecutive_registration",
        "calibration",
        "group_registration",
        "imu_offset_profile",
        "pose_graph",
    ]
    .iter()
    .map(|k| stages[k].as_f64().unwrap_or(-1.0))
    .collect();
    let fusion_s = report["fusion_seconds"].as_f64().unwrap_or(0.0);
    assert!(
        parts.iter().all(|&p| p >= 0.0)
            && parts[0] > 0.0
            && parts[2] > 0.0
            && parts.iter().sum::<f64>() <= fusion_s + 1e-3,
        "{stages} against {fusion_s} s"
    );
    let ate = eval["trajectory"]["ate_m"]["rmse"].as_f64().unwrap();
    // Measured 0.26 mm ATE, 0.22 mm Chamfer, 92.9 % at 0.5 mm when these
    // bounds were set; 0.124 mm and 0.147 mm in session 23.
    assert!(ate < 0.5e-3, "ATE {ate} m");
    let chamfer = surface_metric(eval, "chamfer_m");
    assert!(chamfer < 0.3e-3, "Chamfer {chamfer} m");
    let complete = completeness_at_half_mm(eval);
    assert!(complete > 0.9, "completeness at 0.5 mm {complete}");
    let checks = &summary["earplug"]["checks"];
    for key in ["watertight", "edge_manifold", "consistently_oriented"] {
        assert_eq!(checks[key], serde_json::json!(true), "{key}: {checks}");
    }
    assert_eq!(
        checks["self_intersections"],
        serde_json::json!(0),
        "{checks}"
    );
    let volume = summary["earplug"]["volume_mm3"].as_f64().unwrap();
    assert!(
        (1000.0..6000.0).contains(&volume),
        "plug volume {volume} mm³"
    );
    // The plug sits in the canal: its anatomy against the simulator's landmarks.
    // On these 40 frames the canal track is 7-8 mm of a partly seen tube and
    // its axis is fragile: 13.6 degrees with session 21's trajectory, 26.1
    // with session 22's (ATE 0.116 -> 0.114 mm, the same canal entered 0.6
    // and 1.5 mm from the true entrance), 20.1 with session 23's (entrance
    // at the aperture plane 0.97 mm off, ATE 0.124 mm), so the axis is held
    // to the batch's "not far off" (30 degrees), the entrance to 3 mm.
    let anatomy = &eval["anatomy"];
    eprintln!("anatomy {anatomy}");
    let entrance = anatomy["entrance_error_m"].as_f64().unwrap();
    let axis = anatomy["axis_error_deg"].as_f64().unwrap();
    assert!(entrance < 3e-3 && axis < 30.0, "{anatomy}");

    // The surface stage alone, at the true poses: the target
    // (Chamfer at most 0.15 mm, completeness at 0.5 mm at least 0.9 of what
    // the sweep saw). Measured 0.140 mm and 93.0 %.
    let meshed = tmp.path().join("meshed");
    let truth = rec.join("groundtruth/trajectory.tum");
    ok(&[
        "mesh",
        rec_s,
        "--trajectory",
        truth.to_str().unwrap(),
        "--out",
        meshed.to_str().unwrap(),
    ]);
    std::fs::copy(&truth, meshed.join("trajectory.tum")).unwrap();
    let printed = ok(&["eval", rec_s, meshed.to_str().unwrap(), "--json"]);
    let eval: serde_json::Value = serde_json::from_slice(&printed.stdout).unwrap();
    let chamfer = surface_metric(&eval, "chamfer_m");
    assert!(chamfer < 0.15e-3, "true-pose Chamfer {chamfer} m");
    let complete = completeness_at_half_mm(&eval);
    assert!(
        complete > 0.9,
        "true-pose completeness at 0.5 mm {complete}"
    );
}

#[test]
fn a_broken_recording_fails_with_one_clear_line_and_writes_nothing() {
    let tmp = Scratch::new("broken");
    let rec = tmp.path().join("rec");
    let rec_s = rec.to_str().unwrap();
    ok(&["simulate", "--out", rec_s, "--frames", "4", "--seed", "3"]);
    // Truncate every depth map (one damaged frame alone would be skipped
    // with a warning).
    for n in 0..4 {
        let depth = rec.join(format!("depth_{n}.data"));
        let bytes = std::fs::read(&depth).unwrap();
        std::fs::write(&depth, &bytes[..bytes.len() / 3]).unwrap();
    }
    let out = tmp.path().join("out");
    let run = fit2ear(&["reconstruct", rec_s, "--out", out.to_str().unwrap()]);
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.to_lowercase().contains("error"))
        .collect();
    assert_eq!(lines.len(), 1, "expected one error line:\n{stderr}");
    assert!(lines[0].contains("depth_0"), "{stderr}");
    assert!(!out.exists(), "the output folder was created");
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != "rec")
        .collect();
    assert!(leftovers.is_empty(), "staging left behind: {leftovers:?}");
}

#[test]
fn a_scan_without_an_earplug_keeps_the_trajectory_and_ear_model() {
    // The ear model cropped to a 4 mm disc: no concha, so no plug can be
    // built; the run fails but writes everything before the plug.
    let tmp = Scratch::new("noplug");
    let rec = tmp.path().join("rec");
    let rec_s = rec.to_str().unwrap();
    ok(&["simulate", "--out", rec_s, "--frames", "12", "--seed", "3"]);
    let config = tmp.path().join("tiny_crop.toml");
    std::fs::write(&config, "[ear]\ncrop_radius_m = 0.004\n").unwrap();
    let out = tmp.path().join("out");
    let run = fit2ear(&[
        "reconstruct",
        rec_s,
        "--out",
        out.to_str().unwrap(),
        "--config",
        config.to_str().unwrap(),
    ]);
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("no earplug"), "{stderr}");
    for f in [
        "trajectory.tum",
        "calibration.json",
        "ear.ply",
        "ear.stl",
        "config.toml",
        "summary.json",
        "report.html",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert!(!out.join("earplug.stl").exists());
    let summary = json(&out.join("summary.json"));
    let why = summary["earplug_error"].as_str().unwrap();
    assert!(why.contains("anatomy"), "{why}");
    assert!(summary["eval"]["trajectory"].is_object(), "{summary}");
}
