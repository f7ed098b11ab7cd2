//! A dense uniform grid over a fixed point set, for queries bounded by a
//! distance close to its cell edge: ICP's correspondence search (the nearest
//! point within the gate, every iteration) and the normal fit's
//! neighbourhoods (Open3D's hybrid search, every point of every frame).
//!
//! Cells are at least as wide along y and z as the bound the grid is built
//! for, so a bounded query visits at most 3 x 3 rows of cells, usually 2 x 2,
//! and skips rows whose box is farther than the bound (or, for the nearest
//! one, than the best point so far). Points are stored by cell
//! (compressed-row layout: one offset per cell, and only for the span of
//! each row between its first and last occupied cell: a surface crosses few
//! cells of its box, so this is about a tenth of the cells and a grid builds
//! in a fraction of the time), so a row of cells along x is one contiguous
//! run whatever its length: cells half as wide along x trim the run to the
//! ball's extent at no cost in rows. No
//! allocation per query and no tree descent: on TrueDepth ear clouds (1 mm
//! voxels, a 2 mm gate or a 3 mm normal radius) it is several times faster
//! than the k-d tree. Exact: every query returns what [`super::BruteForce`]
//! returns, ties to the lower index. Unbounded k-NN queries work too (the
//! searched ball grows until it holds k points) but are not what it is for.

use super::{NearestNeighbors, Neighbor, sort_neighbors};
use crate::point_cloud::is_finite_point;
use crate::types::Vec3;

/// Cells at most per indexed point (plus [`MIN_CELL_BUDGET`]); a grid that
/// would need more gets wider cells.
const CELLS_PER_POINT: usize = 16;

/// Cells always allowed, whatever the point count.
const MIN_CELL_BUDGET: usize = 1 << 16;

/// Growth of the cell edge while the grid is over its budget.
const CELL_GROWTH: f64 = 1.25;

/// A grid whose occupied cells hold more points than this on average is
/// not built: the k-d tree is faster when the gate spans many points.
const MAX_MEAN_OCCUPANCY: f64 = 24.0;

/// Cells are this many times narrower along x than along y and z: a row of
/// cells along x is one contiguous run of points whatever its cell count, so
/// narrow x cells cut the points a query visits at no cost in rows.
const X_SPLIT: f64 = 2.0;

/// Relative slack on the bounds of the visited range and the cell-skip
/// test (rounding of the cell coordinates).
const SLACK: f64 = 1e-9;

/// Absolute slack on the same, metres: a point and a query a rounding error
/// apart (a bound near zero, where a relative slack covers nothing) may
/// fall either side of a cell edge. Far above the rounding of cell
/// coordinates (about 1e-16 of the grid's extent), far below any distance
/// that matters.
const SLACK_M: f64 = 1e-9;

/// An indexed point: its coordinates and its index in the given slice.
#[derive(Clone, Copy, Debug)]
struct Entry {
    p: [f64; 3],
    index: u32,
}

/// Dense grid over the finite points of a cloud.
#[derive(Debug)]
pub struct DenseGrid {
    origin: [f64; 3],
    /// Cell edge per axis, metres: [`X_SPLIT`] times finer along x.
    cell_m: [f64; 3],
    inv_cell: [f64; 3],
    dims: [usize; 3],
    /// Row `r = y + ny z` (the cells along x at `(y, z)`) as `(base, x0)`:
    /// its cells from `x0` to the last occupied one have slots
    /// `starts[base..rows[r + 1].0 - 1]`, and one more slot ends the row
    /// (an empty row has none). One sentinel row closes the list. Only the
    /// occupied span of each row costs memory: about a tenth of the dense
    /// grid on TrueDepth ear clouds (a surface crosses few cells of a box).
    rows: Vec<(u32, u32)>,
    /// Slot `base + k` of a row: the first point of its cell `x0 + k` in
    /// `points`, so a run of cells is `points[starts[a]..starts[b + 1]]`.
    starts: Vec<u32>,
    /// Points in cell order, each with its original index (one array: a
    /// row's scan walks one pointer).
    points: Vec<Entry>,
    /// Number of points given, finite or not.
    len: usize,
}

impl DenseGrid {
    /// Indexes the finite `points` for queries bounded by about
    /// `max_dist_m` (> 0; the cell edge, widened if the grid would have more
    /// than 16 cells per point). `None` when there is no finite point, or
    /// when the bound spans so many points that the k-d tree is the better
    /// index.
    pub fn new(points: &[Vec3], max_dist_m: f64) -> Option<Self> {
        // Cell ids and slots are u32.
        let too_many = points.len() >= u32::MAX as usize / (2 * CELLS_PER_POINT);
        if !(max_dist_m > 0.0 && max_dist_m.is_finite()) || too_many {
            return None;
        }
        let finite = |p: &&Vec3| is_finite_point(p);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut count = 0usize;
        for p in points.iter().filter(finite) {
            for k in 0..3 {
                // Plain comparisons: the coordinates are finite.
                lo[k] = if p[k] < lo[k] { p[k] } else { lo[k] };
                hi[k] = if p[k] > hi[k] { p[k] } else { hi[k] };
            }
            count += 1;
        }
        if count == 0 {
            return None;
        }
        let budget = CELLS_PER_POINT * count + MIN_CELL_BUDGET;
        let mut edge_m = max_dist_m;
        let (cell_m, dims) = loop {
            let cell_m = [edge_m / X_SPLIT, edge_m, edge_m];
            let dims = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / cell_m[k]) as usize + 1);
            if dims
                .iter()
                .try_fold(1usize, |a, &d| a.checked_mul(d))
                .is_some_and(|n| n <= budget)
            {
                break (cell_m, dims);
            }
            edge_m *= CELL_GROWTH;
        };
        let inv_cell = cell_m.map(|c| 1.0 / c);
        // (row, x) of each point's cell; u32::MAX for a non-finite point.
        let cell_of = |p: &Vec3| {
            let c = |k: usize| (((p[k] - lo[k]) * inv_cell[k]) as i64).clamp(0, dims[k] as i64 - 1);
            ((c(1) + dims[1] as i64 * c(2)) as u32, c(0) as u32)
        };
        let cells: Vec<(u32, u32)> = points
            .iter()
            .map(|p| {
                if finite(&p) {
                    cell_of(p)
                } else {
                    (u32::MAX, 0)
                }
            })
            .collect();
        // Each row's occupied span, then its slots.
        let num_rows = dims[1] * dims[2];
        let mut span = vec![(u32::MAX, 0u32); num_rows];
        for &(r, x) in cells.iter().filter(|c| c.0 != u32::MAX) {
            let s = &mut span[r as usize];
            *s = (s.0.min(x), s.1.max(x));
        }
        let mut rows = Vec::with_capacity(num_rows + 1);
        let mut total = 0u32;
        for &(x0, x1) in &span {
            rows.push((total, x0));
            if x0 <= x1 {
                total += x1 - x0 + 2;
            }
        }
        rows.push((total, 0));
        // Counting sort by cell; within a cell the original order is kept.
        let slot_of = |(r, x): (u32, u32)| {
            let (base, x0) = rows[r as usize];
            (base + x - x0) as usize
        };
        let mut starts = vec![0u32; total as usize];
        let mut occupied = 0usize;
        for &c in cells.iter().filter(|c| c.0 != u32::MAX) {
            let n = &mut starts[slot_of(c)];
            occupied += usize::from(*n == 0);
            *n += 1;
        }
        if count as f64 > MAX_MEAN_OCCUPANCY * occupied as f64 {
            return None;
        }
        // Running sums: each cell's end (a row's closing slot holds no
        // points: the row's end); filled from the back, each point moves its
        // cell's end down to its own slot, so ends become starts.
        let mut sum = 0u32;
        for n in &mut starts {
            sum += *n;
            *n = sum;
        }
        let mut sorted = vec![
            Entry {
                p: [0.0; 3],
                index: 0
            };
            count
        ];
        for (i, (p, &c)) in points.iter().zip(&cells).enumerate().rev() {
            if c.0 != u32::MAX {
                let slot = &mut starts[slot_of(c)];
                *slot -= 1;
                sorted[*slot as usize] = Entry {
                    p: [p.x, p.y, p.z],
                    index: i as u32,
                };
            }
        }
        Some(Self {
            origin: lo,
            cell_m,
            inv_cell,
            dims,
            rows,
            starts,
            points: sorted,
            len: points.len(),
        })
    }

    /// The nearest indexed point at squared distance at most `max_sq` from
    /// `query`, ties to the lower index; `None` if there is none or the query
    /// is not finite. Any bound works; one up to the build's visits at most
    /// 27 cells, a tight one (the last match's distance) far fewer.
    #[inline]
    pub fn nearest_within_sq(&self, query: &Vec3, max_sq: f64) -> Option<Neighbor> {
        // Index u32::MAX loses every tie, so a point at exactly `max_sq` wins.
        let mut best = (max_sq, u32::MAX);
        self.for_each_candidate(query, max_sq, |i, d| {
            if d < best.0 || (d == best.0 && i < best.1) {
                best = (d, i);
            }
            best.0
        });
        (best.1 != u32::MAX).then_some(Neighbor {
            index: best.1 as usize,
            distance_sq: best.0,
        })
    }

    /// [`Self::nearest_within_sq`], and a lower bound on the squared distance
    /// from `query` to every *other* indexed point: the second nearest's, or
    /// `max_sq` if there is none within it (every point is farther than
    /// `max_sq` when there is no nearest). A point tied with the nearest
    /// makes the bound equal to the nearest's distance. It costs more than
    /// the nearest alone (rows are pruned by the second's distance, not the
    /// first's); what it buys is a test, after the query moves by `δ`, that
    /// the nearest cannot have changed: `d(new, nearest) + δ < √bound`.
    #[inline]
    pub fn nearest_two_within_sq(&self, query: &Vec3, max_sq: f64) -> (Option<Neighbor>, f64) {
        let mut best = (max_sq, u32::MAX);
        let mut second = max_sq;
        self.for_each_candidate(query, max_sq, |i, d| {
            if d < best.0 || (d == best.0 && i < best.1) {
                if best.1 != u32::MAX {
                    second = second.min(best.0);
                }
                best = (d, i);
            } else if d < second {
                second = d;
            }
            second
        });
        let nearest = (best.1 != u32::MAX).then_some(Neighbor {
            index: best.1 as usize,
            distance_sq: best.0,
        });
        (nearest, second)
    }

    /// Every indexed point within squared distance `max_sq` (inclusive) of
    /// `query`, unsorted, appended to `out`.
    fn ball_sq(&self, query: &Vec3, max_sq: f64, out: &mut Vec<Neighbor>) {
        self.for_each_candidate(query, max_sq, |i, d| {
            if d <= max_sq {
                out.push(Neighbor {
                    index: i as usize,
                    distance_sq: d,
                });
            }
            max_sq
        });
    }

    /// Calls `visit(index, d²)` for every point of the rows of cells that may
    /// hold a point within the bound of `query` (first `max_sq`, then what
    /// `visit` last returned, so a shrinking bound prunes the rows still to
    /// come). Points of a visited row beyond the bound are passed too: the
    /// caller filters. Nothing is visited for a non-finite query or bound.
    #[inline(always)]
    fn for_each_candidate(
        &self,
        query: &Vec3,
        max_sq: f64,
        mut visit: impl FnMut(u32, f64) -> f64,
    ) {
        if max_sq.is_nan() || max_sq < 0.0 || !query.iter().all(|x| x.is_finite()) {
            return;
        }
        // In grid units (cell edge 1) from here on.
        let reach_m = max_sq.sqrt() * (1.0 + SLACK) + SLACK_M;
        let u = [0, 1, 2].map(|k| (query[k] - self.origin[k]) * self.inv_cell[k]);
        // Cell range per axis, clamped to the grid; empty if the ball misses it.
        let mut range = [(0i64, 0i64); 3];
        for k in 0..3 {
            let top = (self.dims[k] - 1) as f64;
            let reach = reach_m * self.inv_cell[k];
            let (a, b) = (u[k] - reach, u[k] + reach);
            if b < 0.0 || a >= top + 1.0 {
                return;
            }
            // Plain comparisons (not f64::max/min, which order NaNs): the
            // bounds are not NaN here.
            let (a, b) = (if a > 0.0 { a } else { 0.0 }, if b < top { b } else { top });
            range[k] = (a as i64, b as i64);
        }
        let [_, cy_sq, cz_sq] = self.cell_m.map(|c| c * c);
        let gap_sq = |u: f64, c: i64| {
            // max(c − u, u − (c + 1), 0), branch-free.
            let c = c as f64;
            let (below, above) = (c - u, u - (c + 1.0));
            let d = if below > above { below } else { above };
            let d = if d > 0.0 { d } else { 0.0 };
            d * d
        };
        // A row is skipped when its gap exceeds √bound + SLACK_M; squared,
        // bound + 2 √bound SLACK_M + SLACK_M², of which the middle term is
        // at most 2 reach SLACK_M (the bound only shrinks): one constant.
        let skip_slack_m2 = 2.0 * reach_m * SLACK_M + SLACK_M * SLACK_M;
        let mut bound = max_sq;
        let ny = self.dims[1] as i64;
        for z in range[2].0..=range[2].1 {
            let gz = gap_sq(u[2], z) * cz_sq;
            for y in range[1].0..=range[1].1 {
                // Every point of this row is at least this far from the query.
                if gz + gap_sq(u[1], y) * cy_sq > bound * (1.0 + SLACK) + skip_slack_m2 {
                    continue;
                }
                // The row's cells from x0 to x1 are one contiguous run (its
                // occupied span's part of them).
                let row = (y + ny * z) as usize;
                let (base, x0) = self.rows[row];
                let end = self.rows[row + 1].0;
                let (a, b) = (range[0].0 as u32, range[0].1 as u32 + 1);
                // Slots a..b of the row's own (an empty row's x0 is u32::MAX).
                let cells = (end - base).saturating_sub(1);
                let (a, b) = (a.saturating_sub(x0), b.saturating_sub(x0).min(cells));
                if a >= b {
                    continue;
                }
                let s = self.starts[(base + a) as usize] as usize;
                let e = self.starts[(base + b) as usize] as usize;
                for &Entry { p, index } in &self.points[s..e] {
                    let (dx, dy, dz) = (p[0] - query.x, p[1] - query.y, p[2] - query.z);
                    bound = visit(index, dx * dx + dy * dy + dz * dz);
                }
            }
        }
    }

    /// The largest distance from `query` to the grid's box: a ball this
    /// wide holds every indexed point.
    fn reach_all(&self, query: &Vec3) -> f64 {
        (0..3)
            .map(|k| {
                let hi = self.origin[k] + self.dims[k] as f64 * self.cell_m[k];
                let d = (query[k] - self.origin[k]).abs().max((hi - query[k]).abs());
                d * d
            })
            .sum::<f64>()
            .sqrt()
    }
}

impl NearestNeighbors for DenseGrid {
    fn len(&self) -> usize {
        self.len
    }

    /// The bounded search with a ball that doubles from one cell until it
    /// holds `k` points (or every point): exact, since every point outside
    /// the ball is farther than the ball's radius.
    fn knn(&self, query: &Vec3, k: usize, out: &mut Vec<Neighbor>) {
        out.clear();
        if k == 0 || !query.iter().all(|x| x.is_finite()) {
            return;
        }
        let all = self.reach_all(query);
        let mut r = self.cell_m[1];
        loop {
            self.knn_within(query, k, r, out);
            if out.len() >= k.min(self.points.len()) || r > all {
                return;
            }
            r *= 2.0;
        }
    }

    fn radius(&self, query: &Vec3, radius_m: f64, out: &mut Vec<Neighbor>) {
        out.clear();
        self.ball_sq(query, radius_m * radius_m, out);
        sort_neighbors(out);
    }

    fn radius_unsorted(&self, query: &Vec3, radius_m: f64, out: &mut Vec<Neighbor>) {
        out.clear();
        self.ball_sq(query, radius_m * radius_m, out);
    }

    /// One ball search, then the `k` nearest selected and sorted.
    fn knn_within(&self, query: &Vec3, k: usize, radius_m: f64, out: &mut Vec<Neighbor>) {
        self.knn_within_unsorted(query, k, radius_m, out);
        sort_neighbors(out);
    }

    /// One ball search, then the `k` nearest selected, left unsorted.
    fn knn_within_unsorted(&self, query: &Vec3, k: usize, radius_m: f64, out: &mut Vec<Neighbor>) {
        out.clear();
        if k == 0 || radius_m.is_nan() || radius_m < 0.0 {
            return;
        }
        self.ball_sq(query, radius_m * radius_m, out);
        if out.len() > k {
            // Squared distances are never negative or NaN here, so their
            // bits order as the numbers do: integer keys, cmp_neighbors' order.
            out.select_nth_unstable_by_key(k - 1, |n| (n.distance_sq.to_bits(), n.index));
            out.truncate(k);
        }
    }

    fn nearest(&self, query: &Vec3) -> Option<Neighbor> {
        let mut out = Vec::with_capacity(1);
        self.knn(query, 1, &mut out);
        out.first().copied()
    }

    fn nearest_within(&self, query: &Vec3, max_dist_m: f64) -> Option<Neighbor> {
        if max_dist_m.is_nan() || max_dist_m < 0.0 {
            return None;
        }
        self.nearest_within_sq(query, max_dist_m * max_dist_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::BruteForce;
    use crate::testing::{doubled_lattice, lcg};

    /// Table-driven clouds: a surface-like random sheet, an integer grid with
    /// every point twice (exact ties, points exactly at the bound), two far
    /// clusters, a NaN among them, and 1 and 5 points.
    fn cases() -> Vec<(&'static str, Vec<Vec3>, f64)> {
        let mut next = lcg(7);
        let sheet: Vec<Vec3> = (0..3000)
            .map(|_| {
                let (u, v) = (next() * 0.06, next() * 0.06);
                Vec3::new(u, v, 0.3 + 0.01 * (40.0 * u).sin() + 0.002 * next())
            })
            .collect();
        let doubled = doubled_lattice(6, 5, 4);
        let mut clusters: Vec<Vec3> = (0..400)
            .map(|i| {
                let c = if i % 2 == 0 { 0.0 } else { 5.0 };
                Vec3::new(c + next(), c + next(), c + next())
            })
            .collect();
        clusters.insert(17, Vec3::new(f64::NAN, 0.0, 0.0));
        vec![
            ("sheet", sheet, 0.002),
            ("doubled grid", doubled, 1.0),
            ("clusters", clusters, 0.3),
            ("one", vec![Vec3::new(0.1, 0.2, 0.3)], 0.05),
            (
                "five",
                (0..5)
                    .map(|i| Vec3::new(i as f64 * 0.01, 0.0, 0.0))
                    .collect(),
                0.01,
            ),
        ]
    }

    #[test]
    fn matches_brute_force_with_ties_to_the_lower_index() {
        for (name, points, max_dist) in cases() {
            let grid =
                DenseGrid::new(&points, max_dist).unwrap_or_else(|| panic!("{name}: no grid"));
            let oracle = BruteForce::new(&points);
            let finite: Vec<&Vec3> = points.iter().filter(|p| p.x.is_finite()).collect();
            let mut next = lcg(11);
            for t in 0..3000 {
                // Around the stored points (some exactly on them or on the
                // bound), and anywhere in and around the box.
                let base = *finite[t % finite.len()];
                let q = match t % 4 {
                    0 => base,
                    1 => base + Vec3::new(max_dist, 0.0, 0.0),
                    2 => {
                        base + (Vec3::new(next(), next(), next()) * 2.0 - Vec3::repeat(1.0))
                            * max_dist
                    }
                    _ => {
                        base + (Vec3::new(next(), next(), next()) * 2.0 - Vec3::repeat(1.0))
                            * 5.0
                            * max_dist
                    }
                };
                for d in [max_dist, 0.5 * max_dist] {
                    let ours = grid.nearest_within_sq(&q, d * d);
                    let truth = oracle.nearest_within(&q, d);
                    assert_eq!(ours, truth, "{name}: query {q:?}, bound {d}");
                    // The same nearest, and the bound on the others: the
                    // second nearest's distance, or the bound if it is farther.
                    let (two, others_sq) = grid.nearest_two_within_sq(&q, d * d);
                    assert_eq!(two, truth, "{name}: query {q:?}, bound {d}");
                    let mut all = Vec::new();
                    oracle.knn(&q, 2, &mut all);
                    let skip = usize::from(two.is_some());
                    let second = all.get(skip).map_or(f64::INFINITY, |n| n.distance_sq);
                    assert_eq!(
                        others_sq,
                        second.min(d * d),
                        "{name}: query {q:?}, bound {d}"
                    );
                }
            }
        }
    }

    /// A bound equal to the distance of a point a rounding error away (the
    /// tightest bound a caller can hold: that point's own distance) finds
    /// it, also when the two lie either side of a cell edge.
    #[test]
    fn a_bound_at_a_rounding_error_finds_the_point() {
        for (name, points, max_dist) in cases() {
            let grid =
                DenseGrid::new(&points, max_dist).unwrap_or_else(|| panic!("{name}: no grid"));
            let oracle = BruteForce::new(&points);
            for p in points.iter().filter(|p| p.x.is_finite()).step_by(5) {
                for k in 0..3 {
                    for step in [-2.0, -1.0, 1.0, 2.0] {
                        let mut q = *p;
                        q[k] += step * f64::EPSILON * p[k].abs().max(f64::MIN_POSITIVE);
                        let d_sq = (q - p).norm_squared();
                        let truth = oracle.nearest_within(&q, d_sq.sqrt() * (1.0 + 1e-12));
                        let ours = grid.nearest_within_sq(&q, d_sq);
                        assert!(ours.is_some(), "{name}: {q:?} off {p:?} by {d_sq:e}");
                        assert_eq!(ours, truth.filter(|n| n.distance_sq <= d_sq), "{name}");
                        assert_eq!(grid.nearest_two_within_sq(&q, d_sq).0, ours, "{name}");
                    }
                }
            }
        }
    }

    #[test]
    fn empty_dense_and_non_finite_inputs() {
        assert!(DenseGrid::new(&[], 0.01).is_none());
        assert!(DenseGrid::new(&[Vec3::new(f64::NAN, 0.0, 0.0)], 0.01).is_none());
        assert!(DenseGrid::new(&[Vec3::new(0.0, f64::INFINITY, 0.0)], 0.01).is_none());
        assert!(DenseGrid::new(&[Vec3::new(0.0, 0.0, f64::NEG_INFINITY)], 0.01).is_none());
        // A non-finite point among finite ones is not indexed.
        let mixed = [
            Vec3::new(0.0, f64::INFINITY, 0.0),
            Vec3::new(0.001, 0.0, 0.0),
        ];
        let grid = DenseGrid::new(&mixed, 0.01).unwrap();
        let near = grid.nearest_within_sq(&Vec3::zeros(), 1.0).unwrap();
        assert_eq!(near.index, 1);
        assert!(DenseGrid::new(&[Vec3::zeros()], 0.0).is_none());
        // A gate spanning the whole cloud: the k-d tree is the better index.
        let blob: Vec<Vec3> = (0..200)
            .map(|i| Vec3::new(i as f64 * 1e-4, 0.0, 0.0))
            .collect();
        assert!(DenseGrid::new(&blob, 1.0).is_none());
        let grid = DenseGrid::new(&[Vec3::zeros()], 0.01).unwrap();
        assert!(
            grid.nearest_within_sq(&Vec3::new(f64::NAN, 0.0, 0.0), 1e-4)
                .is_none()
        );
        assert!(
            grid.nearest_within_sq(&Vec3::new(1e300, 0.0, 0.0), 1e-4)
                .is_none()
        );
        assert!(
            grid.nearest_within_sq(&Vec3::new(0.02, 0.0, 0.0), 1e-4)
                .is_none()
        );
    }
}
