//! The canal aperture: where along its axis the canal opens into the
//! concha.
//!
//! The canal search ([`crate::anatomy`]) stops its track at the first 1 mm
//! slab that is much wider than the slabs before it. Slabs are cut across
//! the centroid track, which leans towards the wall the scan saw, and a
//! slab's width jumps wherever a fold or a missing wall enters it, so that
//! place scatters along the canal: on 96 reconstructed simulated ears the
//! detected entrance lay from 1.4 mm outside to 3.0 mm inside the true
//! aperture (10th to 90th percentile), 15 of them more than 3 mm off.
//!
//! Here the canal's own cylinder (the circle-refined axis and radius) is
//! used instead: in each of [`APERTURE_SECTORS`] azimuth sectors around
//! the axis, the deepest skin just outside the tube
//! ([`APERTURE_RING_RATIO`] times its radius, over [`APERTURE_RING_WIDTH_M`])
//! marks where the wall leaves the tube: on the canal's flare, or on the
//! concha floor where the wall meets it at a corner. A plane fitted to those
//! marks (the aperture plane of earmould design, `domain-facts.md` §5),
//! leaving out marks more than [`APERTURE_TRIM_M`] outward of it (a tragus
//! or the concha wall overhanging that sector), crosses the axis at the
//! aperture. Marks deeper than the plane are kept: in a canal seen on one
//! side, the sectors the scan saw are the ones that fix the depth.

use f2e_geom::Vec3;
use nalgebra::{Matrix3, Vector3};

use crate::anatomy::{EarAnatomy, azimuth_sector, orthonormal_pair};

/// The ring of skin searched for the wall's departure from the tube starts
/// at this factor times the canal radius. On session 22's 96 reconstructed
/// simulated ears (`anatomy_batch --detect` of `f2e_pipeline`), the
/// entrance's median error along the true axis was +0.53, -0.42 and -1.92
/// mm for 1.1, 1.15 and 1.3 (negative: outward), its 10th-90th percentile
/// spread 2.9, 2.2 and 2.1 mm; with 1.15, 88 of 96 within 3 mm and 20
/// degrees (session 21's models 95, the 144 true-surface placements of
/// `anatomy_robustness` 138).
pub const APERTURE_RING_RATIO: f64 = 1.15;
/// ... and is this wide, m (at 1.1 times the radius, 1.5 and 2.5 mm gave
/// the same entrances: the deepest skin of a sector lies at the ring's
/// inner edge, on the wall; at 1.3 times, 72 and 74 of 96 in the canal).
pub const APERTURE_RING_WIDTH_M: f64 = 2e-3;
/// Azimuth sectors around the axis, each giving one mark.
pub const APERTURE_SECTORS: usize = 16;
/// Skin farther than this from the old entrance along the axis is left out,
/// and the entrance moves at most this far, m.
pub const APERTURE_SPAN_M: f64 = 6e-3;
/// Marks farther outward of the fitted plane than this are left out and the
/// plane refitted, m.
pub const APERTURE_TRIM_M: f64 = 1e-3;
/// Refits after trimming.
const APERTURE_ROUNDS: usize = 4;

/// `anatomy` with its canal entrance moved along the canal axis to the
/// aperture plane found on `points` (skin near the ear, same frame), its
/// seen canal depth and concha depth changed by the same amount; unchanged
/// when fewer than half the sectors hold skin or the plane is degenerate.
pub fn at_aperture(points: &[Vec3], anatomy: &EarAnatomy) -> EarAnatomy {
    let e = anatomy.canal_entrance;
    let a = anatomy.canal_axis;
    let inner = APERTURE_RING_RATIO * anatomy.canal_radius_m;
    let outer = inner + APERTURE_RING_WIDTH_M;
    let (e1, e2) = orthonormal_pair(&a);
    // The deepest mark (x, y across the axis, s along it) of each sector.
    let mut marks: Vec<Option<[f64; 3]>> = vec![None; APERTURE_SECTORS];
    for p in points {
        let rel = p - e;
        let s = rel.dot(&a);
        if s.abs() > APERTURE_SPAN_M {
            continue;
        }
        let (x, y) = (rel.dot(&e1), rel.dot(&e2));
        let d = x.hypot(y);
        if !(inner..=outer).contains(&d) {
            continue;
        }
        let k = azimuth_sector(x, y, APERTURE_SECTORS);
        if marks[k].is_none_or(|m| s > m[2]) {
            marks[k] = Some([x, y, s]);
        }
    }
    let mut marks: Vec<[f64; 3]> = marks.into_iter().flatten().collect();
    if marks.len() < APERTURE_SECTORS / 2 {
        return *anatomy;
    }
    let mut depth = None;
    for _ in 0..APERTURE_ROUNDS {
        // s = c0 + c1 x + c2 y: c0 is where the plane crosses the axis.
        let (mut ata, mut atb) = (Matrix3::<f64>::zeros(), Vector3::<f64>::zeros());
        for m in &marks {
            let row = Vector3::new(1.0, m[0], m[1]);
            ata += row * row.transpose();
            atb += row * m[2];
        }
        let Some(c) = ata.try_inverse().map(|inv| inv * atb) else {
            break;
        };
        depth = Some(c[0]);
        let before = marks.len();
        marks.retain(|m| c[0] + c[1] * m[0] + c[2] * m[1] - m[2] < APERTURE_TRIM_M);
        if marks.len() == before || marks.len() < 4 {
            break;
        }
    }
    let Some(shift) = depth.filter(|d| d.is_finite()) else {
        return *anatomy;
    };
    let shift = shift.clamp(-APERTURE_SPAN_M, APERTURE_SPAN_M);
    EarAnatomy {
        canal_entrance: e + a * shift,
        canal_seen_depth_m: (anatomy.canal_seen_depth_m - shift).max(0.0),
        concha_depth_m: anatomy.concha_depth_m - shift * a.dot(&anatomy.outward),
        ..*anatomy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Skin of a 4 mm canal running along -z into a floor tilted 20 degrees
    /// about x, meeting it at a corner: the floor crosses the axis at z = 0.
    /// With `seen_half`, only the canal wall at y > 0 was scanned.
    fn canal_into_tilted_floor(seen_half: bool) -> Vec<Vec3> {
        let radius = 4e-3;
        let slope = 20f64.to_radians().tan();
        let floor_z = |y: f64| slope * y;
        let mut points = Vec::new();
        for i in -60..=60 {
            for j in -60..=60 {
                let (x, y) = (i as f64 * 0.25e-3, j as f64 * 0.25e-3);
                if x.hypot(y) > radius {
                    points.push(Vec3::new(x, y, floor_z(y)));
                }
            }
        }
        for k in 0..72 {
            let theta = k as f64 * std::f64::consts::TAU / 72.0;
            let (x, y) = (radius * theta.cos(), radius * theta.sin());
            if seen_half && y < 0.0 {
                continue;
            }
            for d in 0..60 {
                let z = floor_z(y) - d as f64 * 0.25e-3;
                points.push(Vec3::new(x, y, z));
            }
        }
        points
    }

    fn anatomy_at(depth_m: f64) -> EarAnatomy {
        EarAnatomy {
            canal_entrance: Vec3::new(0.0, 0.0, -depth_m),
            canal_axis: -Vec3::z(),
            canal_radius_m: 4e-3,
            canal_seen_depth_m: 8e-3,
            concha_center: Vec3::new(0.0, 8e-3, 10e-3),
            concha_radius_m: 8e-3,
            outward: Vec3::z(),
            concha_depth_m: 10e-3,
        }
    }

    #[test]
    fn the_entrance_moves_to_where_the_canal_meets_the_floor() {
        for seen_half in [false, true] {
            let points = canal_into_tilted_floor(seen_half);
            for start_mm in [-3.0, -1.0, 0.0, 2.0, 3.5] {
                let before = anatomy_at(start_mm * 1e-3);
                let after = at_aperture(&points, &before);
                let off = after.canal_entrance.norm();
                assert!(
                    off < 0.3e-3,
                    "start {start_mm} mm, half {seen_half}: {:?}",
                    after.canal_entrance
                );
                // What the canal search saw past its entrance is still seen.
                let moved = after.canal_entrance.z - before.canal_entrance.z;
                assert!((after.canal_seen_depth_m - (8e-3 + moved)).abs() < 1e-12);
                assert!((after.concha_depth_m - (10e-3 - moved)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn too_little_skin_around_the_canal_leaves_the_entrance() {
        let before = anatomy_at(1e-3);
        assert_eq!(at_aperture(&[], &before), before);
        // Skin only on one side: fewer than half the sectors.
        let strip: Vec<Vec3> = (0..200)
            .map(|i| Vec3::new(5e-3, -1e-3 + i as f64 * 1e-5, 0.0))
            .collect();
        assert_eq!(at_aperture(&strip, &before), before);
    }
}
