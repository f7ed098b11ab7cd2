//! The nearest-one query behind [`super::KdTree::nearest`]: an implicit,
//! balanced k-d tree over a reordered copy of the points, built for the one
//! query ICP and the registration evaluation run once per point per
//! iteration.
//!
//! Every node splits its index range at the middle, along the widest axis of
//! its points, so the tree needs no child pointers: node `i` has children
//! `2i + 1` and `2i + 2`, and a node's range follows from its parent's.
//! Leaves hold at most [`LEAF_SIZE`] points, stored contiguously. Exact: a
//! far child is visited unless its slab is provably farther than the best
//! point so far; ties go to the lower original index, as in the brute-force
//! oracle.

use crate::nn::Neighbor;
use crate::types::Vec3;

/// Points per leaf at most.
const LEAF_SIZE: usize = 8;

/// Relative slack on the far-cell bound (rounding of the incremental sum).
const TIE_SLACK: f64 = 1.0 + 1e-12;

/// Implicit k-d tree over the finite points.
pub(super) struct NearestOneTree {
    /// Points in tree order.
    points: Vec<[f64; 3]>,
    /// Original index of each point in tree order.
    indices: Vec<u32>,
    /// Split axis and value per inner node (heap order); unused for leaves.
    splits: Vec<(u8, f64)>,
}

impl NearestOneTree {
    /// Builds the tree over the finite points of `points` (the others are
    /// never returned).
    pub(super) fn new(points: &[Vec3]) -> Self {
        let mut items: Vec<([f64; 3], u32)> = points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.iter().all(|x| x.is_finite()))
            .map(|(i, p)| ([p.x, p.y, p.z], i as u32))
            .collect();
        let mut splits = vec![(0u8, 0.0); inner_nodes(items.len())];
        build(&mut items, 0, &mut splits);
        Self {
            points: items.iter().map(|(p, _)| *p).collect(),
            indices: items.iter().map(|(_, i)| *i).collect(),
            splits,
        }
    }

    /// The nearest finite point to `query` (finite), if any.
    pub(super) fn nearest(&self, query: &[f64; 3]) -> Option<Neighbor> {
        self.nearest_within_sq(query, f64::INFINITY)
    }

    /// The nearest finite point to `query` (finite) at squared distance at
    /// most `max_sq`, if any. The bound prunes from the first node on: ICP
    /// asks with its correspondence distance, and a source point with no
    /// target point that close costs a few nodes instead of a full descent
    /// and backtrack.
    pub(super) fn nearest_within_sq(&self, query: &[f64; 3], max_sq: f64) -> Option<Neighbor> {
        if self.points.is_empty() || max_sq.is_nan() || max_sq < 0.0 {
            return None;
        }
        // Index u32::MAX loses every tie, so a point at exactly `max_sq` wins.
        let mut best = (max_sq, u32::MAX);
        let mut offsets = [0.0; 3];
        self.search(0, 0, self.points.len(), query, 0.0, &mut offsets, &mut best);
        (best.1 != u32::MAX).then_some(Neighbor {
            index: best.1 as usize,
            distance_sq: best.0,
        })
    }

    /// Whether any finite point is indexed.
    pub(super) fn has_points(&self) -> bool {
        !self.points.is_empty()
    }

    /// Visits `node` (points `lo..hi`), whose cell is at squared distance
    /// `cell_sq` from `q` (`offsets`: the per-axis gaps that make it up;
    /// Arya & Mount's incremental distance).
    #[allow(clippy::too_many_arguments)]
    fn search(
        &self,
        node: usize,
        lo: usize,
        hi: usize,
        q: &[f64; 3],
        cell_sq: f64,
        offsets: &mut [f64; 3],
        best: &mut (f64, u32),
    ) {
        if hi - lo <= LEAF_SIZE {
            for (p, &i) in self.points[lo..hi].iter().zip(&self.indices[lo..hi]) {
                let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                let d = dx * dx + dy * dy + dz * dz;
                if d < best.0 || (d == best.0 && i < best.1) {
                    *best = (d, i);
                }
            }
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let (axis, split) = self.splits[node];
        let axis = axis as usize;
        let diff = q[axis] - split;
        // Left holds coordinates <= split, right >= split.
        let (near, far) = if diff < 0.0 {
            ((2 * node + 1, lo, mid), (2 * node + 2, mid, hi))
        } else {
            ((2 * node + 2, mid, hi), (2 * node + 1, lo, mid))
        };
        self.search(near.0, near.1, near.2, q, cell_sq, offsets, best);
        let old = offsets[axis];
        let far_sq = cell_sq - old * old + diff * diff;
        // The bound is summed in another order than the distances, so it may
        // be a few ulps high: the slack keeps exact ties reachable.
        if far_sq <= best.0 * TIE_SLACK {
            offsets[axis] = diff;
            self.search(far.0, far.1, far.2, q, far_sq, offsets, best);
            offsets[axis] = old;
        }
    }
}

/// Size of the heap-ordered node array for `n` points.
fn inner_nodes(n: usize) -> usize {
    fn count(n: usize, node: usize) -> usize {
        if n <= LEAF_SIZE {
            return node + 1;
        }
        let mid = n / 2;
        count(mid, 2 * node + 1).max(count(n - mid, 2 * node + 2))
    }
    count(n, 0)
}

/// Splits `items` at its middle along its widest axis, recursively.
fn build(items: &mut [([f64; 3], u32)], node: usize, splits: &mut [(u8, f64)]) {
    if items.len() <= LEAF_SIZE {
        return;
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (p, _) in items.iter() {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0);
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
    splits[node] = (axis as u8, items[mid].0[axis]);
    let (left, right) = items.split_at_mut(mid);
    build(left, 2 * node + 1, splits);
    build(right, 2 * node + 2, splits);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force with the same tie rule (lowest index among equal distances).
    fn oracle(points: &[Vec3], q: &[f64; 3]) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for (i, p) in points.iter().enumerate() {
            if !p.iter().all(|x| x.is_finite()) {
                continue;
            }
            let (dx, dy, dz) = (p.x - q[0], p.y - q[1], p.z - q[2]);
            let d = dx * dx + dy * dy + dz * dz;
            if best.is_none_or(|(_, b)| d < b) {
                best = Some((i, d));
            }
        }
        best
    }

    #[test]
    fn matches_brute_force_with_ties_to_the_lower_index() {
        // A grid with every point twice (exact ties), a NaN, and a
        // pseudo-random cloud.
        let mut doubled = crate::testing::doubled_lattice(7, 6, 5);
        doubled.insert(3, Vec3::new(f64::NAN, 0.0, 0.0));
        let mut next = crate::testing::lcg(12345);
        let random: Vec<Vec3> = (0..2000)
            .map(|_| Vec3::new(next(), next() * 0.1, next() * 1e-3))
            .collect();
        for (name, points) in [
            ("doubled grid", doubled),
            ("random", random),
            ("empty", vec![]),
        ] {
            let tree = NearestOneTree::new(&points);
            for t in 0..500 {
                let q = [
                    (t % 17) as f64 * 0.41 - 0.5,
                    (t % 13) as f64 * 0.37 - 0.3,
                    (t % 7) as f64 * 0.29 - 0.2,
                ];
                let ours = tree.nearest(&q).map(|n| (n.index, n.distance_sq));
                assert_eq!(ours, oracle(&points, &q), "{name}, query {q:?}");
            }
        }
    }
}
