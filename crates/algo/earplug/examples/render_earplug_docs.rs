//! The pictures under `docs/earplug/` and `docs/mould/`: an ear model with
//! its earplug, the plug alone, the two mould halves apart, the plug in place
//! in half A, the print layout, and the soluble insert on half A; rendered
//! with `f2e_surface::render_views`.
//!
//! ```sh
//! # on the reconstructed ear of `fit2ear demo --out /tmp/demo-ep` (sim01, right ear):
//! cargo run --release -p f2e_earplug --example render_earplug_docs -- \
//!     --ear /tmp/demo-ep/result/ear.ply --subject 1 --side R --out /tmp/ep-docs \
//!     --trajectories /tmp/demo-ep/result/trajectory.tum /tmp/demo-ep/sim01_R_R_F/groundtruth/trajectory.tum
//! # without --ear: the simulator's true surface of that ear
//! for f in /tmp/ep-docs/*.ppm; do python3 docs/mould/ppm2png.py "$f" "${f%.ppm}.png"; done
//! ```
//!
//! It writes binary PPM (the crate has no PNG encoder dependency; any
//! converter turns them into PNG).
#![allow(clippy::unwrap_used)]

#[path = "../tests/common/sim_ear.rs"]
mod sim_ear;

use std::path::{Path, PathBuf};

use f2e_earplug::{
    EarplugConfig, MouldConfig, MouldCore, build_earplug, build_mould_with_cores, detect_anatomy,
};
use f2e_geom::{Se3, So3, TriangleMesh, Vec3};
use f2e_io::Side;
use f2e_surface::{RgbBuffer, render_views};

const SKIN: [u8; 3] = [225, 185, 165];
const PLUG: [u8; 3] = [70, 130, 200];
const HALF_A: [u8; 3] = [235, 200, 90];
const HALF_B: [u8; 3] = [150, 200, 150];
const INSERT: [u8; 3] = [200, 80, 160];

fn write_ppm(path: &Path, img: &RgbBuffer) {
    let mut bytes = format!("P6\n{} {}\n255\n", img.width, img.height).into_bytes();
    bytes.extend_from_slice(&img.pixels);
    f2e_io::write_atomic(path, &bytes).unwrap();
    println!("wrote {}", path.display());
}

fn shifted(mesh: &TriangleMesh, by: Vec3) -> TriangleMesh {
    mesh.transformed(&Se3 {
        rotation: So3::identity(),
        translation: by,
    })
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut trajectories: Option<(PathBuf, PathBuf)> = None;
    let (mut ear_path, mut subject, mut side, mut out) = (
        None::<PathBuf>,
        1usize,
        Side::Right,
        PathBuf::from("/tmp/ep-docs"),
    );
    while let Some(a) = args.next() {
        match a.as_str() {
            "--ear" => ear_path = args.next().map(Into::into),
            "--subject" => subject = args.next().unwrap().parse().unwrap(),
            "--side" => {
                side = if args.next().unwrap() == "L" {
                    Side::Left
                } else {
                    Side::Right
                }
            }
            "--out" => out = args.next().unwrap().into(),
            "--trajectories" => {
                let est = args.next().unwrap().into();
                trajectories = Some((est, args.next().unwrap().into()));
            }
            other => panic!("unknown argument {other}"),
        }
    }
    std::fs::create_dir_all(&out).unwrap();
    let truth = sim_ear::sim_ear(subject, side, false);
    let ear = match &ear_path {
        Some(p) => {
            let mesh = f2e_io::read_ply_mesh(p).unwrap();
            match &trajectories {
                Some((est, gt)) => mesh.transformed(&sim_ear::gt_from_est(est, gt)),
                None => mesh,
            }
        }
        None => truth.mesh.clone(),
    };
    // As the pipeline builds it: the ear's main pieces, the anatomy from
    // their own shape.
    let config = EarplugConfig::default();
    let skin = f2e_earplug::plug_surface(&ear, &config);
    let anatomy = detect_anatomy(&skin, None).unwrap();
    let plug = build_earplug(&skin, &anatomy, &config).unwrap();
    let n = anatomy.outward;
    let up = truth.scene.landmarks.ear_up;
    let fwd = n.cross(&up);
    // Ear and plug: from outside, obliquely from the front, and from above.
    let ear_views = [
        n,
        (n + fwd * 0.8 + up * 0.3).normalize(),
        (up + n * 0.4).normalize(),
    ];
    let near: TriangleMesh = {
        let mut m = ear.clone();
        let c = anatomy.concha_center;
        m.triangles.retain(|t| {
            t.iter()
                .all(|&i| (m.vertices[i as usize] - c).norm() < 0.03)
        });
        m.normals = None;
        m
    };
    write_ppm(
        &out.join("ear_with_earplug.ppm"),
        &render_views(&[(&near, SKIN), (&plug.mesh, PLUG)], 420, 420, &ear_views),
    );
    write_ppm(
        &out.join("earplug.ppm"),
        &render_views(&[(&plug.mesh, PLUG)], 420, 420, &ear_views),
    );
    let cores: Vec<MouldCore> = plug
        .vent
        .map(|v| MouldCore::for_vent(&v).to_vec())
        .unwrap_or_default();
    let m = build_mould_with_cores(&plug.mesh, &cores, &MouldConfig::default()).unwrap();
    let d = m.draw_direction;
    let (e1, e2) = f2e_geom_pair(&d);
    // The halves drawn apart along the draw direction, seen from the side
    // (two sides) and obliquely.
    let (lo, hi) = m.half_b.bounds().unwrap();
    let apart = (hi - lo).norm() * 0.45;
    let b_apart = shifted(&m.half_b, d * apart);
    let a_apart = shifted(&m.half_a, -d * apart);
    let side_views = [e1, e2, (e1 + e2 + d * 0.7).normalize()];
    write_ppm(
        &out.join("mould_halves.ppm"),
        &render_views(
            &[(&a_apart, HALF_A), (&b_apart, HALF_B)],
            420,
            420,
            &side_views,
        ),
    );
    // The plug in place in half A, seen from where half B was.
    let into_a = [d, (d + e1 * 0.6).normalize(), (d - e2 * 0.6).normalize()];
    write_ppm(
        &out.join("plug_in_mould_half_a.ppm"),
        &render_views(
            &[(&m.half_a, HALF_A), (&plug.mesh, PLUG)],
            420,
            420,
            &into_a,
        ),
    );
    // Half B's inside (its cavity side faces -d).
    let into_b = [-d, (-d + e1 * 0.6).normalize(), (-d - e2 * 0.6).normalize()];
    write_ppm(
        &out.join("mould_half_b_inside.ppm"),
        &render_views(&[(&m.half_b, HALF_B)], 420, 420, &into_b),
    );
    // The 3MF print layout, from above and obliquely.
    let top = [Vec3::z(), Vec3::new(0.3, -1.0, 0.8).normalize()];
    write_ppm(
        &out.join("mould_print_layout.ppm"),
        &render_views(
            &[(&m.half_a_print, HALF_A), (&m.half_b_print, HALF_B)],
            560,
            420,
            &top,
        ),
    );
    // The mould with the soluble insert: the insert standing in half A's
    // cavity (the plug left out), seen from where half B was.
    let m3 = build_mould_with_cores(
        &plug.mesh,
        &cores,
        &MouldConfig {
            soluble_insert: true,
            ..MouldConfig::default()
        },
    )
    .unwrap();
    if let Some(insert) = &m3.insert {
        write_ppm(
            &out.join("mould_insert_on_half_a.ppm"),
            &render_views(
                &[(&m3.half_a, HALF_A), (&insert.mesh, INSERT)],
                420,
                420,
                &into_a,
            ),
        );
        println!(
            "soluble insert: {:.1} mm³ in {} pieces; the halves' undercut {:.2} mm² (deepest {:.3} mm) against {:.2} mm² ({:.3} mm) in two parts",
            insert.volume_m3 * 1e9,
            insert.pieces,
            m3.halves_undercut_area_m2 * 1e6,
            m3.halves_max_undercut_depth_m * 1e3,
            m.halves_undercut_area_m2 * 1e6,
            m.halves_max_undercut_depth_m * 1e3,
        );
    }
    println!(
        "plug {:.0} mm³; mould: draw {:?}, undercut {:.2} mm² (deepest {:.3} mm), cavity error {:.3} %, key gap {:.3} mm, {} core pins",
        plug.volume_m3 * 1e9,
        d.as_slice(),
        m.undercut_area_m2 * 1e6,
        m.max_undercut_depth_m * 1e3,
        m.cavity_volume_error * 100.0,
        m.key_clearance_measured_m * 1e3,
        m.cores.len()
    );
}

/// Two unit vectors completing `n` to an orthonormal frame.
fn f2e_geom_pair(n: &Vec3) -> (Vec3, Vec3) {
    let helper = if n.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let e1 = n.cross(&helper).normalize();
    (e1, n.cross(&e1))
}
