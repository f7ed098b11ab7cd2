//! The marching-cubes case table, generated once from first principles.
//!
//! Instead of copying the classic 256-case table we derive it: on each of the
//! cube's six faces the sign pattern of its four corners decides which
//! segments of the iso-line cross the face; ambiguous faces (diagonal signs)
//! always separate the *inside* corners. Because that rule looks only at the
//! face's own corners, the two cubes sharing a face draw the same segments, so
//! the surface has no cracks. Each segment is directed so that, seen from
//! outside the cube, the outside (positive) region lies on its left; the
//! segments then chain into closed loops whose fan triangulation is CCW seen
//! from the positive side (outward normals).
//!
//! Corner `c` of a cube sits at `(c & 1, (c >> 1) & 1, (c >> 2) & 1)`. Edge
//! `e = 4 * axis + k` joins the corner `EDGE_CORNERS[e].0` (the lower one) to
//! the corner one step along `axis`.

use std::sync::OnceLock;

/// For each of the 12 edges: (lower corner, upper corner, axis).
pub(crate) const EDGE_CORNERS: [(u8, u8, u8); 12] = build_edges();

const fn build_edges() -> [(u8, u8, u8); 12] {
    let mut out = [(0u8, 0u8, 0u8); 12];
    let mut axis = 0;
    while axis < 3 {
        let mut k = 0;
        let mut c = 0u8;
        while c < 8 {
            if c & (1 << axis) == 0 {
                out[4 * axis + k] = (c, c | (1 << axis), axis as u8);
                k += 1;
            }
            c += 1;
        }
        axis += 1;
    }
    out
}

/// Triangles (as edge ids, CCW from outside) of every sign case; bit `c` of
/// the case index is set when corner `c` is inside (below the iso value).
pub(crate) fn case_table() -> &'static [Vec<[u8; 3]>; 256] {
    static TABLE: OnceLock<[Vec<[u8; 3]>; 256]> = OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|case| triangulate_case(case as u8)))
}

fn corner_position(c: u8) -> [f64; 3] {
    [(c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64]
}

fn edge_between(a: u8, b: u8) -> usize {
    EDGE_CORNERS
        .iter()
        .position(|&(lo, hi, _)| (lo == a && hi == b) || (lo == b && hi == a))
        .unwrap_or(0)
}

fn edge_midpoint(e: usize) -> [f64; 3] {
    let (a, b, _) = EDGE_CORNERS[e];
    let (pa, pb) = (corner_position(a), corner_position(b));
    [
        0.5 * (pa[0] + pb[0]),
        0.5 * (pa[1] + pb[1]),
        0.5 * (pa[2] + pb[2]),
    ]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The directed iso-line segments (start edge, end edge) of one face.
fn face_segments(case: u8, axis: usize, side: u8, out: &mut Vec<(usize, usize)>) {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let base = side << axis;
    let corners = [
        base,
        base | (1 << u),
        base | (1 << u) | (1 << v),
        base | (1 << v),
    ];
    let inside = corners.map(|c| case & (1 << c) != 0);
    let edges: [usize; 4] = std::array::from_fn(|i| edge_between(corners[i], corners[(i + 1) % 4]));
    let crossing: Vec<usize> = (0..4)
        .filter(|&i| inside[i] != inside[(i + 1) % 4])
        .collect();
    // (edge a, edge b, reference corner index) per undirected segment.
    let mut segs: Vec<(usize, usize, usize)> = Vec::new();
    match crossing.len() {
        2 => {
            let (i, j) = (crossing[0], crossing[1]);
            // Adjacent face edges cut off their shared corner.
            let reference = if (i + 1) % 4 == j {
                j
            } else if (j + 1) % 4 == i {
                i
            } else {
                0
            };
            segs.push((edges[i], edges[j], reference));
        }
        4 => {
            // Ambiguous face: separate the inside corners.
            for k in (0..4).filter(|&k| inside[k]) {
                segs.push((edges[(k + 3) % 4], edges[k], k));
            }
        }
        _ => {}
    }
    let mut normal = [0.0; 3];
    normal[axis] = if side == 1 { 1.0 } else { -1.0 };
    for (ea, eb, reference) in segs {
        let (pa, pb) = (edge_midpoint(ea), edge_midpoint(eb));
        let left = cross(normal, sub(pb, pa));
        let side_of_ref = dot(left, sub(corner_position(corners[reference]), pa));
        // Keep the direction if the outside is on the left.
        let ref_outside = !inside[reference];
        if (side_of_ref > 0.0) == ref_outside {
            out.push((ea, eb));
        } else {
            out.push((eb, ea));
        }
    }
}

fn triangulate_case(case: u8) -> Vec<[u8; 3]> {
    let mut segments = Vec::new();
    for axis in 0..3 {
        for side in 0..2 {
            face_segments(case, axis, side, &mut segments);
        }
    }
    let mut next = [usize::MAX; 12];
    for &(a, b) in &segments {
        next[a] = b;
    }
    let mut used = [false; 12];
    let mut triangles = Vec::new();
    for &(start, _) in &segments {
        if used[start] {
            continue;
        }
        let mut cycle = vec![start];
        used[start] = true;
        let mut e = next[start];
        while e != start && e != usize::MAX && !used[e] {
            used[e] = true;
            cycle.push(e);
            e = next[e];
        }
        for k in 1..cycle.len().saturating_sub(1) {
            triangles.push([cycle[0] as u8, cycle[k] as u8, cycle[k + 1] as u8]);
        }
    }
    triangles
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trivial_cases_are_empty_and_single_corner_is_one_triangle() {
        let t = case_table();
        assert!(t[0].is_empty());
        assert!(t[255].is_empty());
        for c in 0..8 {
            assert_eq!(t[1 << c].len(), 1, "corner {c}");
            assert_eq!(t[255 ^ (1 << c)].len(), 1, "corner {c} complement");
        }
    }

    #[test]
    fn every_crossing_edge_is_used_and_loops_close() {
        // Each edge with a sign change must be a vertex of the triangulation,
        // and edges without a sign change must not be.
        for case in 0..=255u8 {
            let mut used = [false; 12];
            for tri in &case_table()[case as usize] {
                for &e in tri {
                    used[e as usize] = true;
                }
            }
            for (e, &(a, b, _)) in EDGE_CORNERS.iter().enumerate() {
                let crosses = ((case >> a) & 1) != ((case >> b) & 1);
                assert_eq!(used[e], crosses, "case {case} edge {e}");
            }
        }
    }

    #[test]
    fn single_corner_triangle_faces_away_from_the_inside_corner() {
        // Corner 0 inside: the normal must point towards (1, 1, 1).
        let tri = case_table()[1][0];
        let p = tri.map(|e| edge_midpoint(e as usize));
        let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        assert!(dot(n, [1.0, 1.0, 1.0]) > 0.0);
    }
}
