//! `fit2ear earplug` and `fit2ear mould` end to end on a simulated ear (the
//! simulator's true surface around one ear, cropped): the files appear and
//! read back as printable solids, and bad input (missing file, a file that is
//! not a mesh, an open flat sheet) is one clear error, a non-zero exit and no
//! output left behind.
#![allow(clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::process::Command;

use f2e_earplug::check_mesh;
use f2e_geom::{TriangleMesh, Vec3};
use f2e_io::Side;
use f2e_sim::config::SimConfig;

/// The true surface within 30 mm of the ear centre of `sim02` (left), and the
/// ear centre and outward direction as a hint.
fn sim_ear() -> (TriangleMesh, Vec3, Vec3) {
    let cfg = SimConfig {
        subject: "sim02".into(),
        side: Side::Left,
        feature_card: false,
        ..SimConfig::default()
    };
    let scene = f2e_sim::subject::build_scene(&cfg);
    let lm = scene.landmarks;
    let mut mesh = scene.mesh.clone();
    mesh.normals = None;
    mesh.triangles.retain(|t| {
        t.iter()
            .all(|&i| (mesh.vertices[i as usize] - lm.ear_center).norm() < 0.03)
    });
    (mesh, lm.ear_center, lm.ear_outward)
}

fn fit2ear(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fit2ear"))
        .args(args)
        .output()
        .unwrap()
}

/// A fresh scratch folder (the CLI crate has no tempfile dev-dependency).
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "fit2ear-earplug-test-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn csv(v: &Vec3) -> String {
    format!("{},{},{}", v.x, v.y, v.z)
}

#[test]
fn earplug_then_mould_on_a_simulated_ear() {
    let dir = scratch("flow");
    let (ear, center, outward) = sim_ear();
    let ear_path = dir.join("ear.ply");
    f2e_io::write_ply_mesh(&ear_path, &ear, true).unwrap();
    let out = dir.join("plug");
    let r = fit2ear(&[
        "earplug",
        s(&ear_path),
        "--out",
        s(&out),
        "--fit-mm",
        "0.2",
        "--canal-mm",
        "6",
        "--vent-mm",
        "1.0",
        "--voxel-mm",
        "0.3",
        "--hint-center",
        &csv(&center),
        "--hint-outward",
        &csv(&outward),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let plug = f2e_io::read_stl(&out.join("earplug.stl")).unwrap();
    let checks = check_mesh(&plug);
    assert!(checks.is_solid(), "{}", checks.failures());
    assert_eq!(checks.components, 1);
    assert!(out.join("earplug.3mf").exists());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("earplug_report.json")).unwrap())
            .unwrap();
    // A concha-and-canal plug of an adult ear: 0.5-5 cm³, into the canal as asked.
    let volume = report["volume_mm3"].as_f64().unwrap();
    assert!((500.0..5000.0).contains(&volume), "volume {volume} mm³");
    assert!((checks.volume_m3 * 1e9 - volume).abs() < 0.01 * volume);
    // At least the asked 6 mm; the concha bowl's cylinder reaches ~1.5 mm
    // further along the tilted canal axis (the measure is the deepest vertex).
    let canal = report["canal_length_mm"].as_f64().unwrap();
    assert!((5.5..8.0).contains(&canal), "canal {canal} mm");
    let mould = dir.join("mould");
    let r = fit2ear(&[
        "mould",
        s(&out.join("earplug.stl")),
        "--out",
        s(&mould),
        "--voxel-mm",
        "0.4",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for name in ["mould_a.stl", "mould_b.stl"] {
        let half = f2e_io::read_stl(&mould.join(name)).unwrap();
        let c = check_mesh(&half);
        assert!(c.is_solid(), "{name}: {}", c.failures());
        // One piece: no crumb of mould material cut off in a pocket of the plug.
        assert_eq!(c.components, 1, "{name}");
    }
    assert!(mould.join("mould.3mf").exists());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(mould.join("mould_report.json")).unwrap())
            .unwrap();
    let err = report["cavity_volume_error"].as_f64().unwrap();
    assert!(err < 0.02, "cavity vs plug volume {err}");
    // The vent recorded beside the STL is formed by two core pins.
    assert_eq!(report["core_pins_mm"].as_array().unwrap().len(), 2);
    assert!(report["insert"].is_null() && !mould.join("mould_insert.stl").exists());
    // With the soluble insert: a third solid where material is trapped, the
    // halves' undercut gone (to the half-column floor of the measure), the
    // parts still fill the block.
    let three = dir.join("mould3");
    let r = fit2ear(&[
        "mould",
        s(&out.join("earplug.stl")),
        "--out",
        s(&three),
        "--voxel-mm",
        "0.4",
        "--soluble-insert",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report3: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(three.join("mould_report.json")).unwrap())
            .unwrap();
    let field = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap();
    let (area2, area3) = (
        field(&report, "halves_undercut_area_mm2"),
        field(&report3, "halves_undercut_area_mm2"),
    );
    eprintln!(
        "two parts: {area2:.2} mm² (deepest {:.2} mm); with the insert {area3:.2} mm² ({:.2} mm)",
        field(&report, "halves_max_undercut_depth_mm"),
        field(&report3, "halves_max_undercut_depth_mm")
    );
    // (This small plug hardly has one: 0.18 mm² in two parts; the library's
    // tests take a plug that traps material for every draw.)
    assert!(area3 <= area2);
    assert!(field(&report3, "halves_max_undercut_depth_mm") <= 0.2);
    // The insert file is there exactly when the report has an insert.
    let insert_path = three.join("mould_insert.stl");
    assert_eq!(insert_path.exists(), !report3["insert"].is_null());
    if insert_path.exists() {
        assert!(check_mesh(&f2e_io::read_stl(&insert_path).unwrap()).is_solid());
    }
    let err3 = report3["cavity_volume_error"].as_f64().unwrap();
    assert!(err3 < 0.02, "cavity vs plug volume {err3}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `args`, expects failure with one error mentioning `needle`, and no `out` folder.
fn expect_clean_failure(args: &[&str], out: &Path, needle: &str) {
    let r = fit2ear(args);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success(), "{args:?} succeeded");
    assert!(stderr.contains(needle), "{args:?}: {stderr}");
    assert_eq!(
        stderr.lines().filter(|l| l.starts_with("error")).count(),
        1,
        "{args:?}: not one error: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!out.exists(), "{args:?} left {} behind", out.display());
}

#[test]
fn bad_input_is_one_clear_error_and_leaves_nothing() {
    let dir = scratch("bad");
    let out = dir.join("out");
    // Missing file.
    let missing = dir.join("nope.ply");
    expect_clean_failure(
        &["earplug", s(&missing), "--out", s(&out)],
        &out,
        "nope.ply",
    );
    expect_clean_failure(
        &["mould", s(&dir.join("nope.stl")), "--out", s(&out)],
        &out,
        "nope.stl",
    );
    // Not a mesh.
    let text = dir.join("notes.ply");
    std::fs::write(&text, "this is not a mesh\n").unwrap();
    expect_clean_failure(&["earplug", s(&text), "--out", s(&out)], &out, "notes.ply");
    let text_stl = dir.join("notes.stl");
    std::fs::write(&text_stl, "this is not a mesh either\n").unwrap();
    expect_clean_failure(
        &["mould", s(&text_stl), "--out", s(&out)],
        &out,
        "notes.stl",
    );
    // An open flat sheet: no canal or concha for the plug, not a solid for the mould.
    let sheet = f2e_geom::testing::grid_mesh(20, 1e-3);
    let sheet_ply = dir.join("sheet.ply");
    f2e_io::write_ply_mesh(&sheet_ply, &sheet, true).unwrap();
    expect_clean_failure(
        &["earplug", s(&sheet_ply), "--out", s(&out)],
        &out,
        "anatomy",
    );
    let sheet_stl = dir.join("sheet.stl");
    f2e_io::write_stl(&sheet_stl, &sheet).unwrap();
    expect_clean_failure(
        &["mould", s(&sheet_stl), "--out", s(&out)],
        &out,
        "not a solid",
    );
    // A bad flag value is an error before anything is read.
    expect_clean_failure(
        &["earplug", s(&sheet_ply), "--out", s(&out), "--voxel-mm=-1"],
        &out,
        "voxel_size_m",
    );
    let _ = std::fs::remove_dir_all(&dir);
}
