//! The hair layer (`[noise.hair]`, UNVERIFIED): off, a recording is what it
//! always was; on, part of the head above and behind the ear drops out and
//! what remains lies in front of the skin by the hair's thickness.

mod common;
use common::{MeshDistance, small};
use f2e_geom::Se3;
use f2e_sim::{SimConfig, simulate_in_memory};

#[test]
fn hair_hides_part_of_the_head_and_lies_off_the_skin() {
    let bare_cfg = small(SimConfig::robot_default(21), 2);
    let mut hair_cfg = bare_cfg.clone();
    hair_cfg.noise.hair.enabled = true;
    let (bare, gt) = simulate_in_memory(&bare_cfg).expect("simulate without hair");
    let (haired, _) = simulate_in_memory(&hair_cfg).expect("simulate with hair");
    let poses: Vec<Se3> = gt.world_from_camera.iter().map(|(_, p)| *p).collect();
    let dist = MeshDistance::new(&gt.surface);
    let ear = gt.landmarks.ear_center;
    let (mut bare_valid, mut hair_valid) = (0usize, 0usize);
    let (mut off_skin, mut near_ear_moved) = (Vec::new(), 0usize);
    // The first frame: the hair's own draws follow the frame's others, so
    // later frames' noise differs everywhere.
    for ((b, h), pose) in bare.frames.iter().zip(&haired.frames).zip(&poses).take(1) {
        for (i, (&zb, &zh)) in b.depth.depth_m.iter().zip(&h.depth.depth_m).enumerate() {
            bare_valid += zb.is_finite() as usize;
            hair_valid += zh.is_finite() as usize;
            if !(zb.is_finite() && zh.is_finite()) || (zb - zh).abs() < 1e-6 {
                continue;
            }
            let (col, row) = (i as u32 % b.depth.width, i as u32 / b.depth.width);
            let skin = pose.transform_point(&b.camera.back_project_pixel(col, row, zb as f64));
            // The pinna and the skin around the canal have no hair.
            if (skin - ear).norm() < 0.03 {
                near_ear_moved += 1;
            }
            if i % 7 == 0 {
                let p = pose.transform_point(&h.camera.back_project_pixel(col, row, zh as f64));
                off_skin.push(dist.distance(&p));
            }
        }
    }
    assert!(
        (hair_valid as f64) < 0.95 * bare_valid as f64,
        "{hair_valid} of {bare_valid} pixels valid with hair"
    );
    assert_eq!(near_ear_moved, 0, "hair within 30 mm of the ear centre");
    assert!(off_skin.len() > 100, "{} hair pixels", off_skin.len());
    off_skin.sort_by(f64::total_cmp);
    let median = off_skin[off_skin.len() / 2];
    // Standoff 3-9 mm along the normal, 2 mm of scatter.
    assert!(
        (2e-3..12e-3).contains(&median),
        "hair median {median} m off the skin"
    );
}
