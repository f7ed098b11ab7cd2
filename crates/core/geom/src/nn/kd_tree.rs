//! A 3-D k-d tree, backed by kiddo's immutable tree.

use super::{NearestNeighbors, Neighbor, sort_neighbors};
use crate::types::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZero;

/// Exact k-NN and radius search over a fixed point set (kiddo 6).
pub struct KdTree {
    tree: Option<ImmutableKdTree<f64, 3>>,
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

    /// kiddo's exact nearest-one query: no allocation, no sort (ICP and the
    /// information matrix call this once per point per iteration).
    fn nearest(&self, query: &Vec3) -> Option<Neighbor> {
        let tree = self.tree.as_ref()?;
        let r = tree
            .query(&[query.x, query.y, query.z])
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        Some(Neighbor {
            index: r.item as usize,
            distance_sq: r.distance,
        })
    }

    fn radius(&self, query: &Vec3, radius_m: f64, out: &mut Vec<Neighbor>) {
        out.clear();
        let Some(tree) = &self.tree else { return };
        let q = [query.x, query.y, query.z];
        let found = tree
            .query(&q)
            .within::<SquaredEuclidean<f64>>(radius_m * radius_m)
            .execute();
        out.extend(found.into_iter().map(|r| Neighbor {
            index: r.item as usize,
            distance_sq: r.distance,
        }));
        sort_neighbors(out);
    }
}
