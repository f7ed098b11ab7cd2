//! A k-d tree built on its first query, for an index that is often never
//! queried: the fallback of a faster one (ICP and RANSAC search a
//! [`super::DenseGrid`] when the cloud suits one) or one only a rare path
//! needs (FPFH, where the pose guesses fail).

use super::{KdTree, NearestNeighbors, Neighbor};
use crate::types::Vec3;
use std::sync::OnceLock;

/// [`KdTree`] over `points`, built (once, thread-safe) on the first query
/// into `tree`, which the owner of the points keeps beside them.
#[derive(Clone, Copy, Debug)]
pub struct LazyKdTree<'a> {
    points: &'a [Vec3],
    tree: &'a OnceLock<KdTree>,
}

impl<'a> LazyKdTree<'a> {
    /// Indexes `points`; `tree` must be empty or hold a tree over them.
    pub fn new(points: &'a [Vec3], tree: &'a OnceLock<KdTree>) -> Self {
        Self { points, tree }
    }

    /// The tree, built now if it was not.
    pub fn get(&self) -> &'a KdTree {
        self.tree.get_or_init(|| KdTree::new(self.points))
    }

    /// Whether the tree has been built.
    pub fn is_built(&self) -> bool {
        self.tree.get().is_some()
    }
}

impl NearestNeighbors for LazyKdTree<'_> {
    fn len(&self) -> usize {
        self.points.len()
    }
    fn knn(&self, query: &Vec3, k: usize, out: &mut Vec<Neighbor>) {
        self.get().knn(query, k, out);
    }
    fn radius(&self, query: &Vec3, radius_m: f64, out: &mut Vec<Neighbor>) {
        self.get().radius(query, radius_m, out);
    }
    fn knn_within(&self, query: &Vec3, k: usize, radius_m: f64, out: &mut Vec<Neighbor>) {
        self.get().knn_within(query, k, radius_m, out);
    }
    fn nearest(&self, query: &Vec3) -> Option<Neighbor> {
        self.get().nearest(query)
    }
    fn nearest_within(&self, query: &Vec3, max_dist_m: f64) -> Option<Neighbor> {
        self.get().nearest_within(query, max_dist_m)
    }
}
