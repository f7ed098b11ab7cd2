//! `fit2ear register`: argument validation, clear errors on bad input, and
//! the clouds and registration following `--config`.
#![allow(clippy::unwrap_used)]

use std::process::Command;

fn fit2ear() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fit2ear"))
}

#[test]
fn missing_recording_is_a_clear_error() {
    let out = fit2ear()
        .args([
            "register",
            "/nonexistent/rec_L_R",
            "--source",
            "0",
            "--target",
            "1",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/rec_L_R"), "stderr: {err}");
}

#[test]
fn bad_method_and_voxel_are_rejected() {
    let out = fit2ear()
        .args([
            "register", "x", "--source", "0", "--target", "1", "--method", "magic",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let out = fit2ear()
        .args([
            "register",
            "x",
            "--source",
            "0",
            "--target",
            "1",
            "--voxel-mm",
            "0",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--voxel-mm"));
}

#[path = "common/mod.rs"]
mod common;

/// Points and error of `register` on frames 1 -> 0 of `rec` with `extra` flags.
fn register_json(rec: &str, extra: &[&str]) -> (u64, f64, f64) {
    let mut args = vec!["register", rec, "--source", "1", "--target", "0", "--json"];
    args.extend_from_slice(extra);
    let out = common::fit2ear_ok(&args);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    (
        v["num_points_source"].as_u64().unwrap(),
        v["rotation_error_deg"].as_f64().unwrap(),
        v["translation_error_mm"].as_f64().unwrap(),
    )
}

/// The clouds and registration follow `--config` (the pipeline's
/// `[trajectory.cloud]` and `[trajectory.register]`), and `--voxel-mm`
/// overrides its voxel; each registers adjacent frames within 2 mm and a
/// degree (0.1-0.9 mm and 0.02-0.25 degrees measured: the correlated depth
/// noise of 320 x 240 frames).
#[test]
fn register_follows_the_config_file() {
    let dir = common::Scratch::new("register_config");
    let rec = dir.path().join("rec");
    let rec_s = rec.to_str().unwrap();
    common::fit2ear_ok(&[
        "simulate", "--out", rec_s, "--frames", "30", "--width", "320", "--height", "240",
        "--seed", "5",
    ]);
    // Uniform voxels (no coarser periphery), so that point counts compare.
    let plain = dir.path().join("plain.toml");
    std::fs::write(&plain, "[trajectory.cloud]\nperiphery_radius_m = 0.0\n").unwrap();
    let cfg = dir.path().join("coarse.toml");
    std::fs::write(
        &cfg,
        "[trajectory.cloud]\nvoxel_size_m = 0.002\nperiphery_radius_m = 0.0\n",
    )
    .unwrap();
    let cfg_s = cfg.to_str().unwrap();
    let default = register_json(rec_s, &[]);
    let uniform = register_json(rec_s, &["--config", plain.to_str().unwrap()]);
    let coarse = register_json(rec_s, &["--config", cfg_s]);
    let overridden = register_json(rec_s, &["--config", cfg_s, "--voxel-mm", "1.5"]);
    eprintln!(
        "default {default:?}, uniform 1.5 mm {uniform:?}, 2 mm config {coarse:?}, overridden {overridden:?}"
    );
    // 2 mm voxels instead of 1.5: about (1.5 / 2)² = 0.56 of the points.
    assert!(
        coarse.0 * 3 < uniform.0 * 2,
        "{} vs {}",
        coarse.0,
        uniform.0
    );
    assert_eq!(overridden.0, uniform.0);
    // The default's coarser periphery holds fewer points than uniform voxels.
    assert!(default.0 < uniform.0, "{} vs {}", default.0, uniform.0);
    for (_, rot_deg, trans_mm) in [default, uniform, coarse, overridden] {
        assert!(
            rot_deg < 1.0 && trans_mm < 2.0,
            "{rot_deg} deg {trans_mm} mm"
        );
    }
    // A config that does not parse is one clear error.
    std::fs::write(&cfg, "[trajectory.cloud]\nvoxel_size_m = \"big\"\n").unwrap();
    let out = common::fit2ear(&[
        "register", rec_s, "--source", "1", "--target", "0", "--config", cfg_s,
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("coarse.toml") && !err.contains("panicked"),
        "{err}"
    );
}
