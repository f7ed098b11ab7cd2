//! How far off the rough placement of the ear may be before the anatomy
//! detector loses the canal: on every distinct simulated ear, with no hint,
//! with the rough hint of the tests, and with hints whose outward is tilted
//! by `--tilt-deg` (default 25) in four directions and whose centre is
//! `--offset-mm` (default 8) off. Prints the entrance error and the axis
//! angle against the simulator's landmarks, per ear and hint, then how many
//! were found within 3 mm and 20 degrees.
//!
//! ```sh
//! cargo run --release -p f2e_earplug --example anatomy_robustness
//! cargo run --release -p f2e_earplug --example anatomy_robustness -- --tilt-deg 35 --subjects 8 --sides L
//! ```
#![allow(clippy::unwrap_used)]

#[path = "../tests/common/sim_ear.rs"]
mod sim_ear;

use f2e_earplug::{EarHint, detect_anatomy};
use f2e_io::Side;

fn main() {
    let mut subjects: Vec<usize> = (1..=12).collect();
    let mut sides = vec![Side::Left, Side::Right];
    let (mut tilt_deg, mut offset_mm) = (25.0f64, 8.0f64);
    let mut csv = false;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--subjects" => subjects = sim_ear::parse_subjects(&it.next().unwrap()),
            "--sides" => sides = sim_ear::parse_sides(&it.next().unwrap()),
            "--tilt-deg" => tilt_deg = it.next().unwrap().parse().unwrap(),
            "--offset-mm" => offset_mm = it.next().unwrap().parse().unwrap(),
            "--csv" => csv = true,
            other => panic!("unknown argument {other}"),
        }
    }
    let (mut ok, mut total) = (0usize, 0usize);
    let mut failures = Vec::new();
    println!("ear      hint            entrance_mm  axis_deg");
    for &s in &subjects {
        for &side in &sides {
            let ear = sim_ear::sim_ear(s, side, false);
            let lm = ear.scene.landmarks;
            let t = tilt_deg.to_radians().tan();
            let off = offset_mm * 1e-3;
            let mut hints: Vec<(String, Option<EarHint>)> =
                vec![("none".into(), None), ("rough".into(), Some(ear.hint))];
            for (name, dir) in [
                ("up", lm.ear_up),
                ("down", -lm.ear_up),
                ("forward", lm.ear_forward),
                ("back", -lm.ear_forward),
            ] {
                hints.push((
                    format!("tilt {name}"),
                    Some(EarHint {
                        ear_center: lm.ear_center - dir * off,
                        outward: (lm.ear_outward + dir * t).normalize(),
                    }),
                ));
            }
            for (name, hint) in hints {
                total += 1;
                if csv {
                    print_candidates(&ear, &name, hint.as_ref());
                    continue;
                }
                match detect_anatomy(&ear.mesh, hint.as_ref()) {
                    Ok(a) => {
                        let e = (a.canal_entrance - lm.canal_entrance).norm() * 1e3;
                        let ang = a
                            .canal_axis
                            .dot(&lm.canal_axis)
                            .clamp(-1.0, 1.0)
                            .acos()
                            .to_degrees();
                        let good = e < 3.0 && ang < 20.0;
                        ok += good as usize;
                        if !good {
                            failures.push(format!("{} {name}", ear.label));
                        }
                        println!("{:8} {:15} {:11.2} {:9.1}", ear.label, name, e, ang);
                    }
                    Err(err) => {
                        failures.push(format!("{} {name}", ear.label));
                        println!("{:8} {:15} error: {err}", ear.label, name);
                    }
                }
            }
        }
    }
    println!(
        "found within 3 mm and 20 deg: {ok}/{total} (tilt {tilt_deg} deg, offset {offset_mm} mm)"
    );
    if !failures.is_empty() {
        println!("missed: {}", failures.join(", "));
    }
}

/// One CSV row per canal candidate: the features the detector scores on and
/// the candidate's errors against the landmarks.
fn print_candidates(ear: &sim_ear::SimEar, hint_name: &str, hint: Option<&EarHint>) {
    let lm = ear.scene.landmarks;
    let Ok(search) = f2e_earplug::canal_candidates(&ear.mesh, hint) else {
        return;
    };
    let (c, n) = (search.center, search.outward);
    for (k, t) in search.candidates.iter().enumerate() {
        let rel = t.entrance - c;
        let offset = t.entrance - lm.canal_entrance;
        println!(
            "csv,{} {},{k},{},{},{},{},{},{},{},{},{},{},{}",
            ear.label,
            hint_name,
            t.seed_rank,
            t.score,
            t.seen_depth_m * 1e3,
            t.radius_m * 1e3,
            t.ring_coverage,
            (-t.axis.dot(&n)).clamp(-1.0, 1.0).acos().to_degrees(),
            (rel - n * rel.dot(&n)).norm() * 1e3,
            (ear.mesh.vertices[t.deepest_vertex] - c).dot(&n) * 1e3,
            offset.norm() * 1e3,
            offset.dot(&lm.canal_axis) * 1e3,
            t.axis
                .dot(&lm.canal_axis)
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees(),
        );
    }
}
