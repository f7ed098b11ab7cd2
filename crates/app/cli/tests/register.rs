//! `fit2ear register`: argument validation and clear errors on bad input.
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
