//! Cross-check of ATE/RPE against `evo_ape tum GT EST -a` and `evo_rpe tum GT EST`
//! from PyPI (evo 1.38). Needs the Python venv (`bench/venv.sh`); skipped
//! without it unless `F2E_REQUIRE_EXTERNAL=1`.

#![allow(clippy::unwrap_used)]

use f2e_eval::evaluate_trajectory;
use f2e_geom::{Se3, So3, Vec3, Vec6};
use std::path::{Path, PathBuf};
use std::process::Command;

fn evo_bin(name: &str) -> Option<PathBuf> {
    let python = std::env::var_os("F2E_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../bench/.venv/bin/python")
        });
    let bin = python.parent()?.join(name);
    if bin.exists() {
        return Some(bin);
    }
    assert!(
        std::env::var("F2E_REQUIRE_EXTERNAL").as_deref() != Ok("1"),
        "{name} not found next to {python:?} and F2E_REQUIRE_EXTERNAL=1"
    );
    eprintln!("skipped: {name} not found (run bench/venv.sh)");
    None
}

fn write_tum(path: &Path, poses: &[(f64, Se3)]) {
    let mut s = String::new();
    for (t, p) in poses {
        let q = p.rotation.to_xyzw();
        let v = p.translation;
        s += &format!(
            "{t:.6} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9}\n",
            v.x, v.y, v.z, q[0], q[1], q[2], q[3]
        );
    }
    std::fs::write(path, s).unwrap();
}

fn evo_rmse(bin: &Path, args: &[&str]) -> f64 {
    let out = Command::new(bin)
        .args(args)
        .env("MPLBACKEND", "Agg")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{bin:?} failed: {text} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    text.lines()
        .find_map(|l| {
            let mut it = l.split_whitespace();
            (it.next() == Some("rmse"))
                .then(|| it.next().and_then(|v| v.parse().ok()))
                .flatten()
        })
        .unwrap_or_else(|| panic!("no rmse in evo output: {text}"))
}

#[test]
fn ate_and_rpe_match_evo() {
    let (Some(ape), Some(rpe)) = (evo_bin("evo_ape"), evo_bin("evo_rpe")) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("f2e_evo_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // An arc around an ear with a drifting, noisy estimate in another frame.
    let gt: Vec<(f64, Se3)> = (0..80)
        .map(|i| {
            let a = i as f64 * 0.025;
            (
                100.0 + i as f64 * 0.1,
                Se3::new(
                    So3::rot_y(-a) * So3::rot_x(0.1 * a),
                    Vec3::new(0.24 * a.sin(), 0.02 * a, -0.24 * a.cos()),
                ),
            )
        })
        .collect();
    let moved = Se3::exp(&Vec6::new(0.3, -0.1, 0.2, 0.2, -0.3, 0.4));
    let est: Vec<(f64, Se3)> = gt
        .iter()
        .enumerate()
        .map(|(i, (t, p))| {
            let k = i as f64;
            let wiggle = Se3::exp(&Vec6::new(
                1e-3 * (0.7 * k).sin(),
                8e-4 * (1.3 * k).cos(),
                5e-4 * k / 80.0,
                2e-3 * (0.5 * k).sin(),
                0.0,
                1e-3 * (0.9 * k).cos(),
            ));
            (*t + 0.002, moved * *p * wiggle)
        })
        .collect();
    let (gt_path, est_path) = (dir.join("gt.tum"), dir.join("est.tum"));
    write_tum(&gt_path, &gt);
    write_tum(&est_path, &est);
    // Ours, on the same rounded values evo reads.
    let ours = evaluate_trajectory(&est, &gt).unwrap();
    let (g, e) = (gt_path.to_str().unwrap(), est_path.to_str().unwrap());
    let evo_ate = evo_rmse(&ape, &["tum", g, e, "-a"]);
    let evo_rpe = evo_rmse(&rpe, &["tum", g, e]);
    assert!(
        (ours.ate_m.rmse - evo_ate).abs() < 1e-6,
        "ATE ours {} evo {evo_ate}",
        ours.ate_m.rmse
    );
    assert!(
        (ours.rpe_translation_m.rmse - evo_rpe).abs() < 1e-6,
        "RPE ours {} evo {evo_rpe}",
        ours.rpe_translation_m.rmse
    );
    assert!(
        ours.ate_m.rmse > 1e-4,
        "the test must exercise a non-trivial error"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
