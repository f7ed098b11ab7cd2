//! The two-part mould on simple plugs with known answers.
#![allow(clippy::unwrap_used)]

use f2e_earplug::primitives::capped_cylinder;
use f2e_earplug::{
    MouldConfig, MouldCore, SdfGrid, build_mould, build_mould_with_cores, check_mesh,
};
use f2e_geom::{TriangleMesh, Vec3};

fn solid(lo: Vec3, hi: Vec3, voxel: f64, f: impl Fn(&Vec3) -> f64 + Sync) -> TriangleMesh {
    let mut g = SdfGrid::sample(&lo, &hi, voxel, 2, f).unwrap();
    g.extract().unwrap()
}

/// A spool: a core cylinder along x with two flanges. Drawing along x traps
/// the groove; drawing across x releases everything.
fn spool() -> TriangleMesh {
    let (a, b) = (Vec3::new(-0.006, 0.0, 0.0), Vec3::new(0.006, 0.0, 0.0));
    let f = |p: &Vec3| {
        let core = capped_cylinder(p, &a, &b, 0.0025);
        let f1 = capped_cylinder(p, &a, &Vec3::new(-0.004, 0.0, 0.0), 0.005);
        let f2 = capped_cylinder(p, &Vec3::new(0.004, 0.0, 0.0), &b, 0.005);
        core.min(f1).min(f2)
    };
    solid(Vec3::repeat(-0.007), Vec3::repeat(0.007), 0.25e-3, f)
}

#[test]
fn spool_mould_releases_across_its_axis() {
    let plug = spool();
    assert!(check_mesh(&plug).is_solid());
    let config = MouldConfig {
        voxel_size_m: 0.2e-3,
        draw_candidates: 24,
        ..MouldConfig::default()
    };
    let m = build_mould(&plug, &config).unwrap();
    eprintln!(
        "draw {:?}, undercut {:.2} mm2 depth {:.2} mm, cavity err {:.4}, key gap {:.3} mm, vents {}",
        m.draw_direction.as_slice(),
        m.undercut_area_m2 * 1e6,
        m.max_undercut_depth_m * 1e3,
        m.cavity_volume_error,
        m.key_clearance_measured_m * 1e3,
        m.vent_positions.len()
    );
    assert!(m.checks_a.is_solid() && m.checks_b.is_solid());
    assert_eq!((m.checks_a.components, m.checks_b.components), (1, 1));
    assert!(
        m.draw_direction.x.abs() < 0.3,
        "draw {:?} should be across the spool axis",
        m.draw_direction
    );
    assert!(
        m.max_undercut_depth_m < 0.2e-3,
        "undercut {}",
        m.max_undercut_depth_m
    );
    assert!(
        m.cavity_volume_error < 0.01,
        "cavity error {}",
        m.cavity_volume_error
    );
    assert!(
        (m.key_clearance_measured_m - config.key_clearance_m).abs() < 0.5 * config.voxel_size_m,
        "key gap {}",
        m.key_clearance_measured_m
    );
    // The printable layout: both halves on z = 0, not overlapping.
    let (a_lo, a_hi) = m.half_a_print.bounds().unwrap();
    let (b_lo, _) = m.half_b_print.bounds().unwrap();
    assert!(
        a_lo.z.abs() < 1e-6 && b_lo.z.abs() < 1e-6,
        "{a_lo:?} {b_lo:?}"
    );
    assert!(b_lo.x > a_hi.x);
    assert!(check_mesh(&m.half_b_print).is_solid());
}

/// A block with an L-shaped bore out through -x and +z: the block, the bend,
/// the bore's two outer ends and its radius.
fn l_bored_block() -> (TriangleMesh, Vec3, [Vec3; 2], f64) {
    let bend = Vec3::zeros();
    let (out_x, out_z) = (Vec3::new(-0.007, 0.0, 0.0), Vec3::new(0.0, 0.0, 0.005));
    let r = 0.6e-3;
    let f = move |p: &Vec3| {
        let block = f2e_earplug::primitives::aabb(
            p,
            &Vec3::new(-0.005, -0.004, -0.003),
            &Vec3::new(0.004, 0.004, 0.003),
        );
        let bore = f2e_earplug::primitives::capsule(p, &bend, &out_x, r)
            .min(f2e_earplug::primitives::capsule(p, &bend, &out_z, r));
        block.max(-bore)
    };
    let plug = solid(Vec3::repeat(-0.006), Vec3::repeat(0.006), 0.2e-3, f);
    (plug, bend, [out_x, out_z], r)
}

/// A block with an L-shaped bore (out through -x and +z): for every draw
/// direction part of the bore is an undercut, unless two core pins form it.
#[test]
fn core_pins_remove_the_undercut_of_a_bent_bore() {
    let (plug, bend, [out_x, out_z], r) = l_bored_block();
    assert!(check_mesh(&plug).is_solid());
    let config = MouldConfig {
        voxel_size_m: 0.2e-3,
        draw_candidates: 16,
        ..MouldConfig::default()
    };
    let bare = build_mould(&plug, &config).unwrap();
    let cores = [out_x, out_z].map(|outer| MouldCore {
        inner: bend,
        outer,
        radius_m: r,
    });
    let cored = build_mould_with_cores(&plug, &cores, &config).unwrap();
    eprintln!(
        "undercut without pins {:.3} mm ({:.2} mm2), with {:.3} mm ({:.2} mm2); cavity err {:.4}",
        bare.max_undercut_depth_m * 1e3,
        bare.undercut_area_m2 * 1e6,
        cored.max_undercut_depth_m * 1e3,
        cored.undercut_area_m2 * 1e6,
        cored.cavity_volume_error
    );
    assert!(
        bare.max_undercut_depth_m > 0.3e-3,
        "the bore should trap material without pins"
    );
    assert!(cored.max_undercut_depth_m < 0.2e-3);
    assert!(cored.checks_a.is_solid() && cored.checks_b.is_solid());
    assert_eq!(
        (cored.checks_a.components, cored.checks_b.components),
        (1, 1)
    );
    // What is cast (cavity minus pins) is the bored block.
    assert!(
        cored.cavity_volume_error < 0.01,
        "cavity error {}",
        cored.cavity_volume_error
    );
    assert_eq!(cored.cores.len(), 2);
}

/// The same L-bored block without core pins: the bore traps mould material
/// for every draw. The soluble insert takes that material out of both
/// halves, which then release with no undercut, and the three parts with
/// the plug still fill the block.
#[test]
fn a_soluble_insert_takes_the_trapped_material_out_of_both_halves() {
    let (plug, ..) = l_bored_block();
    let config = MouldConfig {
        voxel_size_m: 0.2e-3,
        draw_candidates: 16,
        ..MouldConfig::default()
    };
    let two = build_mould(&plug, &config).unwrap();
    let three = build_mould(
        &plug,
        &MouldConfig {
            soluble_insert: true,
            ..config.clone()
        },
    )
    .unwrap();
    eprintln!(
        "plug undercut {:.3} mm ({:.2} mm2); halves without insert {:.3} mm ({:.2} mm2), with {:.3} mm ({:.2} mm2); insert {:.2} mm3; cavity err {:.4} / {:.4}",
        two.max_undercut_depth_m * 1e3,
        two.undercut_area_m2 * 1e6,
        two.halves_max_undercut_depth_m * 1e3,
        two.halves_undercut_area_m2 * 1e6,
        three.halves_max_undercut_depth_m * 1e3,
        three.halves_undercut_area_m2 * 1e6,
        three.insert.as_ref().map_or(0.0, |i| i.volume_m3 * 1e9),
        two.cavity_volume_error,
        three.cavity_volume_error,
    );
    assert!(two.insert.is_none(), "no insert unless asked for");
    assert!(two.max_undercut_depth_m > 0.3e-3);
    // The halves' own measure sees the plug's undercut (on its own lattice
    // of columns, over the block: 3.3 against 2.4 mm² here).
    let ratio = two.halves_undercut_area_m2 / two.undercut_area_m2;
    assert!(
        two.halves_max_undercut_depth_m > 0.3e-3 && (0.7..1.6).contains(&ratio),
        "halves {} m2, plug {} m2",
        two.halves_undercut_area_m2,
        two.undercut_area_m2
    );
    let insert = three.insert.as_ref().expect("an insert");
    assert!(insert.checks.is_solid());
    assert!(three.checks_a.is_solid() && three.checks_b.is_solid());
    assert!(three.halves_max_undercut_depth_m < 0.2e-3);
    assert!(three.halves_undercut_area_m2 < 0.2 * two.halves_undercut_area_m2);
    // The trapped material is at most the bore's part not along the draw
    // (a capsule of 7 mm x 0.6 mm: 8 mm3), and more than nothing.
    assert!(
        insert.volume_m3 > 0.5e-9 && insert.volume_m3 < 10e-9,
        "insert {} mm3",
        insert.volume_m3 * 1e9
    );
    // Block = halves + insert + plug, as without the insert.
    assert!(three.cavity_volume_error < 0.01);
    assert!((three.cavity_volume_m3 - two.cavity_volume_m3).abs() < 0.01 * two.cavity_volume_m3);
    // Printed with the halves: within their footprints, on or above the bed.
    let (a_lo, a_hi) = three.half_a_print.bounds().unwrap();
    let (b_lo, b_hi) = three.half_b_print.bounds().unwrap();
    let (i_lo, i_hi) = insert.print.bounds().unwrap();
    assert!(i_lo.x >= a_lo.x && i_hi.x <= b_hi.x && i_lo.z >= -1e-9);
    assert!(i_lo.y >= a_lo.y.min(b_lo.y) && i_hi.y <= a_hi.y.max(b_hi.y));
    // Every piece is held by a half.
    assert_eq!(insert.enclosed_m3, 0.0);
}

/// A solid half a metre or a metre out (where a robot scan's world puts the
/// ear) still reads back as a solid after a round trip through STL's f32
/// millimetres: marching-cubes vertices a hair from a sample must stay apart
/// at that precision. A sheet thinner than a hair (as CSG of distances makes
/// at feather edges) has its two faces a couple of hairs apart.
#[test]
fn a_solid_far_from_the_origin_survives_an_stl_round_trip() {
    let voxel = 0.25e-3;
    let mut failures = Vec::new();
    for far in [0.45, 1.0] {
        for k in 0..16 {
            let centre = Vec3::new(far, 0.01 + k as f64 * 0.07 * voxel, 0.3);
            let lo = centre - Vec3::repeat(0.003);
            // The sheet's plane holds a plane of samples.
            let x0 = lo.x + 12.0 * voxel;
            let mut g = SdfGrid::sample(&lo, &(centre + Vec3::repeat(0.003)), voxel, 2, |p| {
                let ball = (p - centre).norm() - 2e-3;
                let sheet = (p.x - x0).abs() - 1e-12;
                ball.max(sheet)
            })
            .unwrap();
            let solid = g.extract().unwrap();
            let path = std::env::temp_dir().join(format!(
                "f2e_far_solid_{}_{far}_{k}.stl",
                std::process::id()
            ));
            f2e_io::write_stl(&path, &solid).unwrap();
            let back = f2e_io::read_stl(&path).unwrap();
            let _ = std::fs::remove_file(&path);
            let report = check_mesh(&back);
            if !report.is_solid() {
                failures.push(format!("{far} m, offset {k}: {}", report.failures()));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
