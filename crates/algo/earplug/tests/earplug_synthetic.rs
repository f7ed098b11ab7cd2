//! End-to-end on a synthetic ear: anatomy, plug checks, fit to the skin.
#![allow(clippy::unwrap_used)]

mod common;

use f2e_earplug::{EarHint, EarplugConfig, build_earplug, check_mesh, detect_anatomy};
use f2e_geom::Vec3;

#[test]
fn anatomy_and_plug_on_synthetic_ear() {
    let ear = common::synthetic_ear(0.3e-3);
    assert!(!ear.mesh.triangles.is_empty());
    let hint = EarHint {
        ear_center: Vec3::new(0.003, -0.002, 0.006),
        outward: Vec3::new(0.1, 0.05, 1.0).normalize(),
    };
    for h in [None, Some(&hint)] {
        let a = detect_anatomy(&ear.mesh, h).unwrap();
        let lateral = |p: Vec3| {
            let d = p - ear.canal_entrance;
            (d - ear.canal_axis * d.dot(&ear.canal_axis)).norm()
        };
        eprintln!("{a:?}");
        assert!(
            lateral(a.canal_entrance) < 2.0e-3,
            "entrance off axis by {}",
            lateral(a.canal_entrance)
        );
        assert!(
            a.canal_axis.dot(&ear.canal_axis) > 15f64.to_radians().cos(),
            "axis {:?}",
            a.canal_axis
        );
        assert!(
            (a.canal_radius_m - ear.canal_radius_m).abs() < 0.5e-3,
            "radius {}",
            a.canal_radius_m
        );
        assert!(a.concha_radius_m > 5e-3 && a.concha_radius_m < 14e-3);
    }
    let anatomy = detect_anatomy(&ear.mesh, None).unwrap();
    let config = EarplugConfig {
        voxel_size_m: 0.25e-3,
        ..EarplugConfig::default()
    };
    let plug = build_earplug(&ear.mesh, &anatomy, &config).unwrap();
    eprintln!(
        "plug: {} tris, volume {:.1} mm3, size {:?} mm, canal {:.2} mm, wall {:.2} mm (rim edge {:.2}), fit rms {:.3} max {:.3} mm",
        plug.mesh.triangles.len(),
        plug.volume_m3 * 1e9,
        plug.bounding_size_m * 1e3,
        plug.canal_length_m * 1e3,
        plug.min_wall_thickness_m * 1e3,
        plug.faceplate_edge_min_thickness_m * 1e3,
        plug.skin_fit_rms_m * 1e3,
        plug.skin_fit_max_m * 1e3
    );
    let report = check_mesh(&plug.mesh);
    assert!(report.is_solid(), "{}", report.failures());
    assert_eq!(report.components, 1);
    // Independent fit check: brute-force distance of skin-contact vertices to the skin mesh.
    let contact: Vec<Vec3> = plug
        .mesh
        .vertices
        .iter()
        .zip(&plug.skin_contact)
        .filter(|(_, c)| **c)
        .map(|(v, _)| *v)
        .collect();
    assert!(
        contact.len() > 200,
        "only {} contact vertices",
        contact.len()
    );
    for v in contact.iter().step_by((contact.len() / 150).max(1)) {
        let d = common::brute_distance(v, &ear.mesh);
        // Inside the tissue by the allowance (the skin side: tissue field negative).
        assert!(
            (ear.tissue)(v) < 0.0,
            "contact vertex {v:?} is not inside the tissue"
        );
        assert!(
            (d - config.fit_allowance_m).abs() < 0.1e-3,
            "contact vertex {v:?}: {d} from skin"
        );
    }
    // Never deeper into the tissue than the allowance (+ tolerance).
    for v in plug.mesh.vertices.iter().step_by(40) {
        if (ear.tissue)(v) < 0.0 {
            let d = common::brute_distance(v, &ear.mesh);
            assert!(
                d < config.fit_allowance_m + 0.1e-3,
                "vertex {v:?} {d} deep in tissue"
            );
        }
    }
    assert!(
        plug.canal_length_m > 5e-3 && plug.canal_length_m < 8.5e-3,
        "canal {}",
        plug.canal_length_m
    );
    // Weak: thin spots of ~0.15 mm remain (where is not yet analysed); this only guards regressions.
    assert!(plug.min_wall_thickness_m > 0.05e-3);
}

/// An ear model in pieces (here every triangle on its own vertices, the
/// extreme of a surface soup) has the concha of the connected one: the bowl
/// is grown across gaps narrower than a fold, not only along the mesh. On
/// mesh adjacency alone the bowl was the deepest triangle's piece.
#[test]
fn the_concha_of_a_soup_is_the_connected_ones() {
    let ear = common::synthetic_ear(0.3e-3);
    let connected = detect_anatomy(&ear.mesh, None).unwrap();
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for t in &ear.mesh.triangles {
        let base = vertices.len() as u32;
        vertices.extend(t.iter().map(|&i| ear.mesh.vertices[i as usize]));
        triangles.push([base, base + 1, base + 2]);
    }
    let soup = f2e_geom::TriangleMesh::new(vertices, triangles);
    let pieces = detect_anatomy(&soup, None).unwrap();
    eprintln!("connected {connected:?}\nsoup {pieces:?}");
    assert!(
        (pieces.concha_radius_m - connected.concha_radius_m).abs() < 0.3e-3,
        "concha radius {} on the soup vs {} connected",
        pieces.concha_radius_m,
        connected.concha_radius_m
    );
    assert!((pieces.concha_center - connected.concha_center).norm() < 0.5e-3);
}

/// A canal seen to its end past a bend: a track from the deep end may stop
/// at the bend, where slabs across the inner canal cut the outer one
/// obliquely, and put the entrance 9 mm deep (the concha rim then lies
/// deeper above it than a concha is). The detector tracks on from the bend
/// to the aperture.
#[test]
fn a_canal_seen_past_its_bend_opens_at_the_aperture() {
    let ear = common::synthetic_ear_bent(0.3e-3);
    let a = detect_anatomy(&ear.mesh, None).unwrap();
    let d = a.canal_entrance - ear.canal_entrance;
    let along = d.dot(&ear.canal_axis);
    let angle = a
        .canal_axis
        .dot(&ear.canal_axis)
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    eprintln!(
        "{a:?}\nentrance {:.2} mm off ({along:+.4} along), axis {angle:.1} deg",
        d.norm() * 1e3
    );
    assert!(
        !a.concha_too_deep(),
        "concha {:.1} mm deep",
        a.concha_depth_m * 1e3
    );
    assert!(d.norm() < 3e-3, "entrance {:.2} mm off", d.norm() * 1e3);
    assert!(angle < 20.0, "axis {angle:.1} deg off");
}

/// A ring of canal wall the scan never saw (2 mm of it, 2-4 mm past the
/// entrance) is a hole in the ear model: the plug must not fill it out to
/// its wide canal bound (canal radius + 2 mm), 2 mm into the true wall.
/// (The sign of the skin distance behind the hole keeps it out here; the
/// canal's narrow bound where no skin is near is what keeps it out of the
/// larger hole of `earplug_fixture.rs`.)
#[test]
fn an_unseen_patch_of_canal_wall_is_not_filled() {
    let mut ear = common::synthetic_ear(0.3e-3);
    let whole = f2e_earplug::TriangleBvh::new(&ear.mesh);
    let (e, a) = (ear.canal_entrance, ear.canal_axis);
    let in_hole = |p: &Vec3| {
        let rel = p - e;
        let t = rel.dot(&a);
        (2e-3..4e-3).contains(&t) && (rel - a * t).norm() > 2e-3
    };
    let m = &ear.mesh;
    let kept: Vec<[u32; 3]> = m
        .triangles
        .iter()
        .copied()
        .filter(|t| {
            let c = t.iter().map(|&i| m.vertices[i as usize]).sum::<Vec3>() / 3.0;
            !in_hole(&c)
        })
        .collect();
    // The anatomy of the whole ear: the hole is the plug's problem here.
    let anatomy = detect_anatomy(&ear.mesh, None).unwrap();
    ear.mesh = f2e_geom::TriangleMesh::new(ear.mesh.vertices.clone(), kept);
    common::compact(&mut ear.mesh);
    let config = EarplugConfig {
        voxel_size_m: 0.25e-3,
        ..EarplugConfig::default()
    };
    let plug = build_earplug(&ear.mesh, &anatomy, &config).unwrap();
    // How far the plug passes into the true tissue beyond the allowance
    // around the hole.
    let worst = plug
        .mesh
        .vertices
        .iter()
        .filter(|v| {
            let rel = *v - e;
            let t = rel.dot(&a);
            (1e-3..6e-3).contains(&t)
        })
        .filter(|v| (ear.tissue)(v) < 0.0)
        .filter_map(|v| whole.closest_point(v, f64::INFINITY))
        .map(|h| h.distance_sq.sqrt() - config.fit_allowance_m)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        worst < 0.15e-3,
        "the plug passes {:.2} mm beyond the allowance into the unseen canal wall",
        worst * 1e3
    );
}
