//! iOS's depth filtering as the simulator draws it (`[noise.filter]`): the
//! holes of raw depth are grown shut with depth that lies off the true
//! surface, and the reader says so, from `meta.json` or, without it, from
//! the missing holes.

mod common;
use common::{MeshDistance, small};
use f2e_geom::{Se3, count_enclosed_holes};
use f2e_sim::{SimConfig, simulate, simulate_in_memory};

fn small_holes(frame: &f2e_io::Frame) -> usize {
    let d = &frame.depth;
    let (w, h) = (d.width as usize, d.height as usize);
    count_enclosed_holes(&d.depth_m, w, h, (w * h) / 500)
}

#[test]
fn filtered_depth_has_no_small_holes_and_its_fill_is_off_the_surface() {
    let raw_cfg = small(SimConfig::robot_default(21), 6);
    let mut filtered_cfg = raw_cfg.clone();
    filtered_cfg.noise.filter.enabled = true;
    let (raw, gt) = simulate_in_memory(&raw_cfg).expect("simulate raw");
    let (filtered, _) = simulate_in_memory(&filtered_cfg).expect("simulate filtered");
    assert_eq!(raw.meta.depth_filtered, Some(false));
    assert_eq!(filtered.meta.depth_filtered, Some(true));
    let poses: Vec<Se3> = gt.world_from_camera.iter().map(|(_, p)| *p).collect();
    let dist = MeshDistance::new(&gt.surface);
    let (mut raw_d, mut filled_d) = (Vec::new(), Vec::new());
    for ((r, f), pose) in raw.frames.iter().zip(&filtered.frames).zip(&poses) {
        // Measured: 81-128 in raw maps, 0-1 in filtered ones.
        assert!(small_holes(r) > 20, "raw depth has small holes");
        assert!(small_holes(f) <= 2, "filtered depth has next to none");
        let valid = |v: &[f32]| v.iter().filter(|z| z.is_finite()).count();
        assert!(valid(&f.depth.depth_m) > valid(&r.depth.depth_m));
        for (i, (&zr, &zf)) in r.depth.depth_m.iter().zip(&f.depth.depth_m).enumerate() {
            let (col, row) = (i as u32 % r.depth.width, i as u32 / r.depth.width);
            let on = |z: f32| {
                let p = pose.transform_point(&r.camera.back_project_pixel(col, row, z as f64));
                dist.distance(&p)
            };
            if zr.is_finite() && i % 11 == 0 {
                raw_d.push(on(zr));
            } else if !zr.is_finite() && zf.is_finite() {
                filled_d.push(on(zf));
            }
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (raw_m, filled_m) = (median(&mut raw_d), median(&mut filled_d));
    // Raw depth lies on the skin within its noise (the card is no skin: a
    // few far pixels); the filled pixels a millimetre or more off it.
    assert!(filled_d.len() > 200, "{} filled pixels", filled_d.len());
    assert!(raw_m < 0.4e-3, "raw median {raw_m} m");
    assert!(
        filled_m > 3.0 * raw_m,
        "filled median {filled_m} m vs raw {raw_m} m"
    );
}

#[test]
fn the_reader_says_when_depth_is_or_looks_filtered() {
    let base = std::env::temp_dir().join(format!("f2e_sim_filtered_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let read_warnings = |dir: &std::path::Path| {
        let options = f2e_io::ReadOptions {
            load_images: false,
            ..Default::default()
        };
        f2e_io::read_recording(dir, &options)
            .expect("read")
            .warnings
    };
    let forget_the_flag = |dir: &std::path::Path| {
        let path = dir.join("meta.json");
        let mut meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).expect("meta")).expect("json");
        meta["depth"]
            .as_object_mut()
            .expect("depth")
            .remove("filtered");
        std::fs::write(&path, meta.to_string()).expect("write meta");
    };
    for filtered in [false, true] {
        let mut cfg = small(SimConfig::hand_default(22), 6);
        cfg.noise.filter.enabled = filtered;
        let dir = base.join(if filtered { "filtered" } else { "raw" });
        simulate(&cfg, &dir).expect("simulate");
        let said = |w: &[String], what: &str| w.iter().any(|x| x.contains(what));
        let declared = read_warnings(&dir);
        assert_eq!(
            said(&declared, "filtered on the phone (meta.json"),
            filtered
        );
        forget_the_flag(&dir);
        let inferred = read_warnings(&dir);
        assert_eq!(said(&inferred, "looks filtered"), filtered, "{inferred:?}");
    }
    let _ = std::fs::remove_dir_all(&base);
}
