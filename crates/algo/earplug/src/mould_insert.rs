//! The soluble insert of a mould: the mould material that an undercut traps.
//!
//! A column along the draw that crosses the plug more than once traps the
//! mould material between the plug's first and last crossing: whichever half
//! it belongs to, the plug blocks it (the canal running in under the lip of
//! its mouth does that on most ears, and no set of straight-pull side cores
//! frees it; see the session-15 study in the README). The insert is that
//! material, taken out of both halves: `{ z_first_exit < z < z_last_entry }
//! ∖ plug` per column. Printed in a water-soluble material (PVA or BVOH) on a
//! two-material printer, it stays in the cast when the halves come off along
//! the draw (the plug holds it from both ends) and is dissolved out of it.
//! The halves themselves are then height fields along the draw: they release
//! with no undercut, which [`halves_undercut`] measures on their meshes.

use f2e_geom::{TriangleMesh, Vec3};
use rayon::prelude::*;

use crate::bvh::TriangleBvh;
use crate::mould::{Columns, column_intervals, columns, undercut_stats};
use crate::sdf_grid::{SdfGrid, face_neighbours};

/// A stretch of a column, `(from, to)` in z, m.
type Interval = (f64, f64);

/// Per column of a sampling grid (mould frame, draw = +z), the span of
/// trapped material: from the top of the plug's first interval to the
/// bottom of its last, where the column crosses the plug more than once.
pub(crate) struct InsertColumns {
    origin: [f64; 2],
    spacing_m: f64,
    dims: [usize; 2],
    spans: Vec<Option<(f64, f64)>>,
}

impl InsertColumns {
    /// The spans of the columns through the samples of a grid with
    /// `origin`, `dims` and `spacing_m`, along `z0..z1`, of the plug `bvh`.
    pub(crate) fn new(
        bvh: &TriangleBvh,
        origin: &Vec3,
        dims: [usize; 3],
        spacing_m: f64,
        z0: f64,
        z1: f64,
    ) -> Self {
        // A hair off the samples so that rays do not run along mesh edges.
        let jitter = 1e-3 * spacing_m;
        let [nx, ny, _] = dims;
        // Per column: the plug's extent (first entry, last exit) and the
        // span it traps itself.
        let own: Vec<Option<(Interval, Option<Interval>)>> = (0..nx * ny)
            .into_par_iter()
            .map(|k| {
                let (i, j) = (k % nx, k / nx);
                let x = origin.x + i as f64 * spacing_m + jitter;
                let y = origin.y + j as f64 * spacing_m + jitter;
                let iv = column_intervals(bvh, x, y, z0, z1);
                let (first, last) = (iv.first()?, iv.last()?);
                let span = (iv.len() > 1).then_some((first.1, last.0));
                Some(((first.0, last.1), span))
            })
            .collect();
        // The plug's trapping edge runs between sample columns: a column
        // beside a trapping one may trap material over part of its width
        // that a ray at its centre misses (a sliver of half left under the
        // lip). So each column of the plug takes its neighbours' spans too,
        // widened to reach its own plug extent, so that plug and insert stay
        // one interval in it and the halves height fields. Columns outside
        // the plug trap nothing and take nothing (their parting height need
        // not lie in a neighbour's span).
        let spans = (0..nx * ny)
            .into_par_iter()
            .map(|k| {
                let ((entry, exit), _) = own[k]?;
                let (i, j) = (k % nx, k / nx);
                let mut merged: Option<(f64, f64)> = None;
                for b in j.saturating_sub(1)..(j + 2).min(ny) {
                    for a in i.saturating_sub(1)..(i + 2).min(nx) {
                        if let Some((_, Some((lo, hi)))) = own[a + nx * b] {
                            merged =
                                Some(merged.map_or((lo, hi), |(m0, m1)| (m0.min(lo), m1.max(hi))));
                        }
                    }
                }
                let (lo, hi) = merged?;
                Some((lo.min(exit), hi.max(entry)))
            })
            .collect();
        Self {
            origin: [origin.x, origin.y],
            spacing_m,
            dims: [dims[0], dims[1]],
            spans,
        }
    }

    /// Whether no column traps material.
    pub(crate) fn is_empty(&self) -> bool {
        self.spans.iter().all(Option::is_none)
    }

    /// Columns that trap material.
    pub(crate) fn count(&self) -> usize {
        self.spans.iter().filter(|s| s.is_some()).count()
    }

    /// Negative inside the trapped span of the column nearest `p` (down to
    /// half a sample spacing, so that the side walls lie halfway between a
    /// trapping column and its neighbour), positive above and below it, and
    /// infinite in the columns that trap nothing: a half's field `v` becomes
    /// `max(v, −signed)`, which leaves it as it is in those columns.
    pub(crate) fn signed(&self, p: &Vec3) -> f64 {
        let half = 0.5 * self.spacing_m;
        let index = |v: f64, o: f64, n: usize| {
            let f = ((v - o) / self.spacing_m).round();
            (f >= 0.0 && f < n as f64).then_some(f as usize)
        };
        let span = index(p.x, self.origin[0], self.dims[0])
            .zip(index(p.y, self.origin[1], self.dims[1]))
            .and_then(|(i, j)| self.spans[i + self.dims[0] * j]);
        match span {
            Some((a, b)) => (a - p.z).max(p.z - b).max(-half),
            None => f64::INFINITY,
        }
    }
}

/// The insert's pieces by the half each is printed with (fused to it on a
/// two-material printer, which also holds it in place for the cast), on the
/// grid of the halves.
pub(crate) struct InsertPieces {
    /// Pieces that touch half A.
    pub(crate) with_a: SdfGrid,
    /// Pieces that touch half B only.
    pub(crate) with_b: SdfGrid,
    /// Volume of the pieces smaller than the least printable piece, m³.
    pub(crate) crumbs_m3: f64,
    /// Volume of the pieces that touch neither half (closed in by the
    /// plug: nothing would hold them in place), m³.
    pub(crate) enclosed_m3: f64,
}

/// Splits the insert samples of `insert` (inside negative, on the grid of
/// the bare halves `a` and `b`) into the pieces printed with A, those
/// printed with B, and those left to the silicone: smaller than `min_m3`,
/// or touching neither half.
pub(crate) fn split_pieces(
    insert: &SdfGrid,
    a: &SdfGrid,
    b: &SdfGrid,
    min_m3: f64,
) -> InsertPieces {
    let voxel_m3 = insert.voxel_size_m.powi(3);
    let [nx, ny, nz] = insert.dims;
    let (label, sizes) = insert.inside_components();
    // Per piece: touches A, touches B (a face neighbour inside that half).
    let mut touches = vec![(false, false); sizes.len()];
    for (i, &l) in label.iter().enumerate() {
        if l == u32::MAX {
            continue;
        }
        for j in face_neighbours(i, nx, ny, nz).into_iter().flatten() {
            let t = &mut touches[l as usize];
            t.0 |= a.values[j] < 0.0;
            t.1 |= b.values[j] < 0.0;
        }
    }
    let outside = (0.5 * insert.voxel_size_m) as f32;
    let (mut with_a, mut with_b) = (insert.clone(), insert.clone());
    let (mut crumbs, mut enclosed) = (0usize, 0usize);
    for (i, &l) in label.iter().enumerate() {
        if l == u32::MAX {
            continue;
        }
        let small = (sizes[l as usize] as f64) * voxel_m3 < min_m3;
        let (on_a, on_b) = touches[l as usize];
        if small {
            crumbs += 1;
        } else if !on_a && !on_b {
            enclosed += 1;
        }
        if small || !on_a {
            with_a.values[i] = outside;
        }
        if small || on_a || !on_b {
            with_b.values[i] = outside;
        }
    }
    InsertPieces {
        with_a,
        with_b,
        crumbs_m3: crumbs as f64 * voxel_m3,
        enclosed_m3: enclosed as f64 * voxel_m3,
    }
}

/// The undercut left in the two halves (meshes in the mould frame, draw =
/// +z, bare: no keys, sprue or vents): columns every `spacing_m` over
/// `lo..hi` in which either half has more than one interval (material that
/// something above or below blocks), as area (m²) and deepest undercut
/// (lateral distance to a column that releases, m), the plug's measure
/// applied to the halves.
pub(crate) fn halves_undercut(
    a: &TriangleMesh,
    b: &TriangleMesh,
    lo: &Vec3,
    hi: &Vec3,
    spacing_m: f64,
) -> (f64, f64) {
    let of = |m: &TriangleMesh| columns(&TriangleBvh::geometry_only(m), lo, hi, spacing_m);
    let (ca, cb) = rayon::join(|| of(a), || of(b));
    let both = Columns {
        undercut: ca
            .undercut
            .iter()
            .zip(&cb.undercut)
            .map(|(x, y)| *x || *y)
            .collect(),
        ..ca
    };
    undercut_stats(&both)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::primitives::aabb;
    use crate::sdf_grid::SdfGrid;

    /// Two slabs, a small one above a big one: the columns through both
    /// trap the gap between them, and only those.
    #[test]
    fn spans_are_the_gap_between_two_slabs() {
        let (lo1, hi1) = (Vec3::new(-3e-3, -3e-3, 0.0), Vec3::new(3e-3, 3e-3, 1e-3));
        let (lo2, hi2) = (Vec3::new(-1e-3, -1e-3, 2e-3), Vec3::new(1e-3, 1e-3, 3e-3));
        let voxel = 0.25e-3;
        let mut grid = SdfGrid::sample(
            &Vec3::new(-4e-3, -4e-3, -1e-3),
            &Vec3::new(4e-3, 4e-3, 4e-3),
            voxel,
            2,
            |p| aabb(p, &lo1, &hi1).min(aabb(p, &lo2, &hi2)),
        )
        .expect("grid");
        let mesh = grid.extract().expect("mesh");
        let bvh = TriangleBvh::new(&mesh);
        let cols = InsertColumns::new(&bvh, &grid.origin, grid.dims, voxel, -1e-3, 4e-3);
        assert!(!cols.is_empty());
        // Inside the gap above the small slab's footprint: negative; beside
        // it (over the big slab only), in the slabs' own z, or outside: positive.
        assert!(cols.signed(&Vec3::new(0.0, 0.0, 1.5e-3)) < 0.0);
        assert_eq!(cols.signed(&Vec3::new(2e-3, 0.0, 1.5e-3)), f64::INFINITY);
        assert!(cols.signed(&Vec3::new(2e-3, 0.0, 1.5e-3)) > 0.0);
        assert!(cols.signed(&Vec3::new(0.0, 0.0, 3.5e-3)) > 0.0);
        assert!(cols.signed(&Vec3::new(0.0, 0.0, -0.5e-3)) > 0.0);
        assert!(cols.signed(&Vec3::new(9e-3, 0.0, 1.5e-3)) > 0.0);
        // The trapping columns are the small slab's footprint, 2 x 2 mm,
        // and the ring of columns around it.
        let area = cols.count() as f64 * voxel * voxel;
        assert!((area - 2.5e-3f64.powi(2)).abs() < 1.0e-6, "area {area}");
    }
}
