//! Exhaustive search: the oracle for the other indices.

use super::{NearestNeighbors, Neighbor, sort_neighbors};
use crate::types::Vec3;

/// Linear scan over all points. O(n) per query; use in tests and for tiny sets.
#[derive(Clone, Debug, Default)]
pub struct BruteForce {
    points: Vec<Vec3>,
}

impl BruteForce {
    /// Indexes a copy of `points`.
    pub fn new(points: &[Vec3]) -> Self {
        Self {
            points: points.to_vec(),
        }
    }

    fn all(&self, query: &Vec3) -> Vec<Neighbor> {
        let mut all: Vec<Neighbor> = self
            .points
            .iter()
            .enumerate()
            .map(|(index, p)| Neighbor {
                index,
                distance_sq: (p - query).norm_squared(),
            })
            .collect();
        sort_neighbors(&mut all);
        all
    }
}

impl NearestNeighbors for BruteForce {
    fn len(&self) -> usize {
        self.points.len()
    }

    fn knn(&self, query: &Vec3, k: usize, out: &mut Vec<Neighbor>) {
        out.clear();
        out.extend(self.all(query).into_iter().take(k));
    }

    fn radius(&self, query: &Vec3, radius_m: f64, out: &mut Vec<Neighbor>) {
        out.clear();
        let r2 = radius_m * radius_m;
        out.extend(
            self.all(query)
                .into_iter()
                .take_while(|n| n.distance_sq <= r2),
        );
    }
}
