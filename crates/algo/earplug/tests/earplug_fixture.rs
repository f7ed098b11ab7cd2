//! The earplug on a reconstructed ear model with an unseen patch of canal
//! wall (`tests/fixtures/canal_hole_ear.ply`, S02_R_R of the session-18
//! batch, cropped to 16 mm around the canal entrance by
//! `tests/fixtures/make_canal_hole_fixture.py`), built on the anatomy the
//! pipeline found there.
#![allow(clippy::unwrap_used)]

use f2e_earplug::{EarAnatomy, EarplugConfig, TriangleBvh, build_earplug, plug_surface};

fn fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// Past the entrance the canal part may be wider than the measured canal
/// only where skin of the model shapes it: where the wall was never seen
/// the plug keeps to the measured canal. With the canal's wide bound
/// (radius + 2 mm) alone it filled the hole out to 5.8 mm from the axis,
/// 4.7 mm from any skin of the model and 1.3 mm into the true wall.
#[test]
fn the_canal_part_keeps_to_the_canal_where_its_wall_went_unseen() {
    let ear = f2e_io::read_ply_mesh(&fixture("canal_hole_ear.ply")).unwrap();
    let anatomy: EarAnatomy =
        serde_json::from_str(&std::fs::read_to_string(fixture("canal_hole_anatomy.json")).unwrap())
            .unwrap();
    let config = EarplugConfig::default();
    let skin = plug_surface(&ear, &config);
    let plug = build_earplug(&skin, &anatomy, &config).unwrap();
    let model = TriangleBvh::new(&ear);
    let (e, a) = (anatomy.canal_entrance, anatomy.canal_axis);
    let wide = anatomy.canal_radius_m + config.fit_allowance_m + 0.3e-3;
    let worst = plug
        .mesh
        .vertices
        .iter()
        .filter(|v| {
            let rel = *v - e;
            let t = rel.dot(&a);
            t > 0.5e-3 && (rel - a * t).norm() > wide
        })
        .filter_map(|v| model.closest_point(v, f64::INFINITY))
        .map(|h| h.distance_sq.sqrt())
        .fold(0.0f64, f64::max);
    assert!(
        worst < 1.5e-3,
        "a part of the canal wider than the canal lies {:.2} mm from any skin",
        worst * 1e3
    );
}
