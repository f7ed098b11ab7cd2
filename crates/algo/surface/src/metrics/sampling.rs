//! Area-uniform random points on a mesh.

use f2e_geom::{TriangleMesh, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// About `area / spacing²` points spread uniformly over the triangles where
/// `keep` is true (all if `None`), at most `max_points`; seeded, so repeatable.
/// Each point comes with the triangle it lies on.
pub fn sample_surface(
    mesh: &TriangleMesh,
    keep: Option<&[bool]>,
    spacing_m: f64,
    max_points: usize,
    seed: u64,
) -> Vec<(Vec3, usize)> {
    let kept = |t: usize| keep.is_none_or(|k| k.get(t).copied().unwrap_or(false));
    let areas: Vec<f64> = (0..mesh.triangles.len())
        .map(|t| {
            if !kept(t) {
                return 0.0;
            }
            let [a, b, c] = mesh.triangle_vertices(t);
            0.5 * (b - a).cross(&(c - a)).norm()
        })
        .collect();
    let total: f64 = areas.iter().sum();
    if total <= 0.0 || spacing_m <= 0.0 || max_points == 0 {
        return Vec::new();
    }
    let n = ((total / (spacing_m * spacing_m)).ceil() as usize).clamp(1, max_points);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Stratified over the cumulative area: point i falls in slot i of n.
    let mut out = Vec::with_capacity(n);
    let step = total / n as f64;
    let mut t = 0usize;
    let mut acc = areas.first().copied().unwrap_or(0.0);
    for i in 0..n {
        let target = (i as f64 + rng.random::<f64>()) * step;
        while acc < target && t + 1 < areas.len() {
            t += 1;
            acc += areas[t];
        }
        if areas[t] <= 0.0 {
            continue;
        }
        let [a, b, c] = mesh.triangle_vertices(t);
        let (mut u, mut v): (f64, f64) = (rng.random(), rng.random());
        if u + v > 1.0 {
            u = 1.0 - u;
            v = 1.0 - v;
        }
        out.push((a + (b - a) * u + (c - a) * v, t));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_follow_area_and_mask() {
        // Two triangles: a big one (area 2) and a small one (area 0.5).
        let mesh = TriangleMesh::new(
            vec![
                Vec3::zeros(),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
                Vec3::new(10.0, 0.0, 0.0),
                Vec3::new(11.0, 0.0, 0.0),
                Vec3::new(10.0, 1.0, 0.0),
            ],
            vec![[0, 1, 2], [3, 4, 5]],
        );
        let s = sample_surface(&mesh, None, 0.01, 1_000_000, 1);
        let small = s.iter().filter(|(_, t)| *t == 1).count() as f64;
        let frac = small / s.len() as f64;
        assert!((frac - 0.2).abs() < 0.01, "{frac}");
        assert!(s.iter().all(|(p, t)| if *t == 0 {
            p.x + p.y <= 2.0 + 1e-9
        } else {
            p.x >= 10.0
        }));
        let masked = sample_surface(&mesh, Some(&[false, true]), 0.01, 1_000_000, 1);
        assert!(masked.iter().all(|(_, t)| *t == 1));
        assert_eq!(sample_surface(&mesh, None, 0.01, 1_000_000, 1), s);
    }
}
