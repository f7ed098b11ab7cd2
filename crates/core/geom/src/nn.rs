//! Nearest-neighbour search behind one trait.
//!
//! [`KdTree`] (kiddo) is the general-purpose index, [`DenseGrid`] the fast
//! one for queries bounded near its cell size on dense clouds (ICP
//! correspondences, normal neighbourhoods), [`VoxelHashMap`] kiss-icp's
//! hashed grid, [`LazyKdTree`] a k-d tree built on its first query, and
//! [`BruteForce`] the oracle every test compares against.

mod brute_force;
mod dense_grid;
mod kd_tree;
mod lazy_kd_tree;
mod voxel_hash_map;

pub use brute_force::BruteForce;
pub use dense_grid::DenseGrid;
pub use kd_tree::KdTree;
pub use lazy_kd_tree::LazyKdTree;
pub use voxel_hash_map::VoxelHashMap;

use crate::types::Vec3;

/// One search result: the index of a stored point and its squared distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbor {
    /// Index into the indexed point slice.
    pub index: usize,
    /// Squared Euclidean distance to the query, m².
    pub distance_sq: f64,
}

/// Exact nearest-neighbour queries over a fixed set of points. Results are
/// sorted by distance, ties by index, so every implementation agrees.
pub trait NearestNeighbors: Sync {
    /// Number of indexed points.
    fn len(&self) -> usize;

    /// Whether no points are indexed.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The `k` nearest points (fewer if there are fewer), into `out` (cleared first).
    fn knn(&self, query: &Vec3, k: usize, out: &mut Vec<Neighbor>);

    /// All points within `radius_m` (inclusive), into `out` (cleared first).
    fn radius(&self, query: &Vec3, radius_m: f64, out: &mut Vec<Neighbor>);

    /// [`Self::radius`] in an order of the index's choosing (the same for the
    /// same query): for callers that do not need the sort.
    fn radius_unsorted(&self, query: &Vec3, radius_m: f64, out: &mut Vec<Neighbor>) {
        self.radius(query, radius_m, out);
    }

    /// At most `k` nearest points within `radius_m` (Open3D's hybrid search).
    fn knn_within(&self, query: &Vec3, k: usize, radius_m: f64, out: &mut Vec<Neighbor>) {
        self.knn(query, k, out);
        let r2 = radius_m * radius_m;
        out.retain(|n| n.distance_sq <= r2);
    }

    /// [`Self::knn_within`]'s neighbours in an order of the index's choosing
    /// (the same for the same query): for sums over a neighbourhood.
    fn knn_within_unsorted(&self, query: &Vec3, k: usize, radius_m: f64, out: &mut Vec<Neighbor>) {
        self.knn_within(query, k, radius_m, out);
    }

    /// The nearest point, if any.
    fn nearest(&self, query: &Vec3) -> Option<Neighbor> {
        let mut out = Vec::with_capacity(1);
        self.knn(query, 1, &mut out);
        out.first().copied()
    }

    /// The nearest point within `max_dist_m`, if any.
    fn nearest_within(&self, query: &Vec3, max_dist_m: f64) -> Option<Neighbor> {
        self.nearest(query)
            .filter(|n| n.distance_sq <= max_dist_m * max_dist_m)
    }
}

/// Distance, then index: the order of every index's sorted results.
pub fn cmp_neighbors(a: &Neighbor, b: &Neighbor) -> std::cmp::Ordering {
    a.distance_sq
        .total_cmp(&b.distance_sq)
        .then(a.index.cmp(&b.index))
}

/// Sorts by [`cmp_neighbors`]: the order every implementation returns. (A
/// total order on distinct indices, so the unstable sort, the faster one on
/// the ~30 neighbours of a normal fit, gives the one result.)
pub(crate) fn sort_neighbors(out: &mut [Neighbor]) {
    out.sort_unstable_by(cmp_neighbors);
}

#[cfg(test)]
mod tests;
