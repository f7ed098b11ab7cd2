//! Every index against brute force on nasty distributions (small_gicp style,
//! table-driven so no case is a copy of another).

use super::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn cases() -> Vec<(&'static str, Vec<Vec3>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut uniform = |n: usize, scale: f64| -> Vec<Vec3> {
        (0..n)
            .map(|_| {
                Vec3::new(
                    rng.random_range(-scale..scale),
                    rng.random_range(-scale..scale),
                    rng.random_range(-scale..scale),
                )
            })
            .collect()
    };
    let grid: Vec<Vec3> = (0..1000)
        .map(|i| Vec3::new((i % 10) as f64, ((i / 10) % 10) as f64, (i / 100) as f64))
        .collect();
    let mut dup = grid.clone();
    dup.extend(grid.iter().copied());
    let mut clusters = uniform(300, 0.01);
    clusters.extend(
        uniform(300, 0.01)
            .into_iter()
            .map(|p| p + Vec3::new(5.0, 5.0, 5.0)),
    );
    vec![
        ("empty", vec![]),
        ("one", vec![Vec3::new(0.1, 0.2, 0.3)]),
        ("five", uniform(5, 1.0)),
        ("ten", uniform(10, 1.0)),
        ("uniform", uniform(2000, 0.1)),
        ("huge_range", uniform(500, 1e6)),
        ("grid_with_duplicates", dup),
        ("all_same", vec![Vec3::new(1.0, 1.0, 1.0); 100]),
        ("two_clusters", clusters),
    ]
}

fn queries(points: &[Vec3]) -> Vec<Vec3> {
    let mut q: Vec<Vec3> = points.iter().step_by(37).copied().collect();
    q.extend([
        Vec3::zeros(),
        Vec3::new(2.5, 2.5, 2.5),
        Vec3::new(0.05, -0.02, 0.01),
        Vec3::new(4.5, 4.5, 4.5),
    ]);
    q
}

/// Distances must agree exactly; indices may differ only among equal distances.
fn same(a: &[Neighbor], b: &[Neighbor]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x.distance_sq - y.distance_sq).abs() <= 1e-9 * (1.0 + y.distance_sq))
}

#[test]
fn every_index_matches_brute_force() {
    for (name, pts) in cases() {
        let oracle = BruteForce::new(&pts);
        let kd = KdTree::new(&pts);
        let vox = VoxelHashMap::new(&pts, 0.05);
        let cell = std::sync::OnceLock::new();
        let lazy = LazyKdTree::new(&pts, &cell);
        assert!(!lazy.is_built());
        let mut indices: Vec<(&str, &dyn NearestNeighbors)> =
            vec![("kd", &kd), ("voxel", &vox), ("lazy kd", &lazy)];
        // The grid refuses empty sets and ones too dense for its cell.
        let grids: Vec<DenseGrid> = [0.01, 0.3]
            .into_iter()
            .filter_map(|cell| DenseGrid::new(&pts, cell))
            .collect();
        indices.extend(grids.iter().map(|g| ("grid", g as &dyn NearestNeighbors)));
        // Too dense for any cell the budget allows: one cell would hold them all.
        let refused = ["empty", "all_same", "two_clusters"].contains(&name);
        assert_eq!(grids.is_empty(), refused, "{name}: {} grids", grids.len());
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for q in queries(&pts) {
            for &(iname, index) in &indices {
                for k in [1, 3, 8, 40] {
                    oracle.knn(&q, k, &mut a);
                    index.knn(&q, k, &mut b);
                    assert!(
                        same(&a, &b),
                        "{iname} knn k={k} on {name} at {q:?}: {a:?} vs {b:?}"
                    );
                }
                for r in [0.0, 0.01, 0.3, 1.5] {
                    oracle.radius(&q, r, &mut a);
                    index.radius(&q, r, &mut b);
                    assert!(same(&a, &b), "{iname} radius {r} on {name}");
                    index.radius_unsorted(&q, r, &mut b);
                    b.sort_by(cmp_neighbors);
                    assert!(same(&a, &b), "{iname} radius_unsorted {r} on {name}");
                    // The voxel map uses the trait's default (k-NN, then a filter).
                    for k in [1, 5, 30].into_iter().filter(|_| iname != "voxel") {
                        oracle.knn_within(&q, k, r, &mut a);
                        index.knn_within(&q, k, r, &mut b);
                        assert!(same(&a, &b), "{iname} knn_within k={k} r={r} on {name}");
                        index.knn_within_unsorted(&q, k, r, &mut b);
                        b.sort_by(cmp_neighbors);
                        assert!(
                            same(&a, &b),
                            "{iname} knn_within_unsorted k={k} r={r} on {name}"
                        );
                    }
                }
                assert_eq!(
                    oracle.nearest(&q).map(|n| n.distance_sq),
                    index.nearest(&q).map(|n| n.distance_sq)
                );
                // The bounded query, including a bound exactly at the
                // nearest distance (inclusive).
                let exact = oracle.nearest(&q).map_or(0.0, |n| n.distance_sq.sqrt());
                let bounds = [0.0, 0.01, 0.3, 1.5, exact, f64::INFINITY];
                for r in bounds.into_iter().filter(|_| iname != "voxel") {
                    let (a, b) = (oracle.nearest_within(&q, r), index.nearest_within(&q, r));
                    assert_eq!(
                        a.map(|n| n.distance_sq),
                        b.map(|n| n.distance_sq),
                        "{iname} nearest_within {r} on {name} at {q:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn nan_queries_and_points_are_harmless() {
    let pts = vec![Vec3::new(f64::NAN, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0)];
    let kd = KdTree::new(&pts);
    let vox = VoxelHashMap::new(&pts, 0.1);
    assert_eq!(kd.nearest(&Vec3::zeros()).map(|n| n.index), Some(1));
    assert_eq!(vox.nearest(&Vec3::zeros()).map(|n| n.index), Some(1));
    let mut out = Vec::new();
    vox.knn(&Vec3::new(f64::NAN, 0.0, 0.0), 3, &mut out);
    assert!(out.is_empty());
}
