//! A 3-D k-d tree, backed by kiddo's immutable tree for k-NN and radius
//! queries and by an implicit tree of our own for the nearest-one query.

mod nearest_one;

use super::{NearestNeighbors, Neighbor, sort_neighbors};
use crate::types::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nearest_one::NearestOneTree;
use std::num::NonZero;

/// Exact k-NN and radius search over a fixed point set (kiddo 6).
pub struct KdTree {
    tree: Option<ImmutableKdTree<f64, 3>>,
    nearest_one: NearestOneTree,
    len: usize,
}

impl std::fmt::Debug for KdTree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KdTree").field("len", &self.len).finish()
    }
}

impl KdTree {
    /// Builds the tree. Non-finite points are indexed as far away (they never
    /// win a query); an empty slice gives an empty tree.
    pub fn new(points: &[Vec3]) -> Self {
        let entries: Vec<[f64; 3]> = points
            .iter()
            .map(|p| {
                if p.iter().all(|x| x.is_finite()) {
                    [p.x, p.y, p.z]
                } else {
                    [f64::MAX / 4.0; 3]
                }
            })
            .collect();
        let tree = if entries.is_empty() {
            None
        } else {
            ImmutableKdTree::new_from_slice(&entries).ok()
        };
        Self {
            tree,
            nearest_one: NearestOneTree::new(points),
            len: points.len(),
        }
    }
}

impl NearestNeighbors for KdTree {
    fn len(&self) -> usize {
        self.len
    }

    fn knn(&self, query: &Vec3, k: usize, out: &mut Vec<Neighbor>) {
        out.clear();
        let (Some(tree), Some(k)) = (&self.tree, NonZero::new(k.min(self.len))) else {
            return;
        };
        let q = [query.x, query.y, query.z];
        let found = tree
            .query(&q)
            .nearest_n::<SquaredEuclidean<f64>>(k)
            .execute();
        out.extend(found.into_iter().map(|r| Neighbor {
            index: r.item as usize,
            distance_sq: r.distance,
        }));
        sort_neighbors(out);
    }

    /// Open3D's hybrid search in one bounded traversal (kiddo's `nearest_n`
    /// with a `within` bound), instead of an unbounded k-NN then a filter:
    /// the normal fit calls it once per point of every frame.
    fn knn_within(&self, query: &Vec3, k: usize, radius_m: f64, out: &mut Vec<Neighbor>) {
        out.clear();
        let (Some(tree), Some(k)) = (&self.tree, NonZero::new(k.min(self.len))) else {
            return;
        };
        if radius_m.is_nan() || radius_m < 0.0 {
            return;
        }
        let q = [query.x, query.y, query.z];
        let found = tree
            .query(&q)
            .nearest_n::<SquaredEuclidean<f64>>(k)
            .within(radius_m * radius_m)
            .execute();
        out.extend(found.into_iter().map(|r| Neighbor {
            index: r.item as usize,
            distance_sq: r.distance,
        }));
        sort_neighbors(out);
    }

    /// The nearest-one query ICP and the registration evaluation call once
    /// per point per iteration: our implicit tree (no allocation, no sort,
    /// ties to the lower index). Non-finite queries, and sets with no finite
    /// point, go to kiddo as before.
    fn nearest(&self, query: &Vec3) -> Option<Neighbor> {
        let q = [query.x, query.y, query.z];
        if q.iter().all(|x| x.is_finite())
            && let Some(n) = self.nearest_one.nearest(&q)
        {
            return Some(n);
        }
        let tree = self.tree.as_ref()?;
        let r = tree
            .query(&q)
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        Some(Neighbor {
            index: r.item as usize,
            distance_sq: r.distance,
        })
    }

    /// The bounded nearest-one query (see `nearest`): the bound prunes the
    /// search, the result is the unbounded query's when it is within range.
    fn nearest_within(&self, query: &Vec3, max_dist_m: f64) -> Option<Neighbor> {
        let q = [query.x, query.y, query.z];
        let max_sq = max_dist_m * max_dist_m;
        if q.iter().all(|x| x.is_finite()) && self.nearest_one.has_points() {
            return self.nearest_one.nearest_within_sq(&q, max_sq);
        }
        self.nearest(query).filter(|n| n.distance_sq <= max_sq)
    }

    fn radius(&self, query: &Vec3, radius_m: f64, out: &mut Vec<Neighbor>) {
        self.radius_unsorted(query, radius_m, out);
        sort_neighbors(out);
    }

    fn radius_unsorted(&self, query: &Vec3, radius_m: f64, out: &mut Vec<Neighbor>) {
        out.clear();
        let Some(tree) = &self.tree else { return };
        let q = [query.x, query.y, query.z];
        // Unsorted traversal straight into `out` (no intermediate Vec).
        tree.query(&q)
            .within::<SquaredEuclidean<f64>>(radius_m * radius_m)
            .unsorted()
            .visit(|r| {
                out.push(Neighbor {
                    index: r.item as usize,
                    distance_sq: r.distance,
                })
            });
    }
}
