//! Accuracy, completeness and Chamfer distance between two surfaces, inside
//! a ball. Both surfaces are sampled area-uniformly and each sample's
//! distance to the other surface is the exact point-to-triangle distance.

use super::sampling::sample_surface;
use crate::triangle_bvh::TriangleBvh;
use f2e_geom::{TriangleMesh, Vec3};
use rayon::prelude::*;

/// Settings of [`surface_metrics_with`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurfaceMetricsConfig {
    /// Distance thresholds for the precision and completeness fractions, m.
    pub thresholds_m: Vec<f64>,
    /// Mean spacing of the sample points on each surface, m.
    pub sample_spacing_m: f64,
    /// At most this many samples per surface.
    pub max_samples: usize,
    /// Distances are capped here (a sample with no surface nearby counts as
    /// this far), m.
    pub max_distance_m: f64,
    /// Seed of the sampling.
    pub seed: u64,
}

impl Default for SurfaceMetricsConfig {
    fn default() -> Self {
        Self {
            thresholds_m: vec![0.00025, 0.0005, 0.001],
            sample_spacing_m: 0.0001,
            max_samples: 400_000,
            max_distance_m: 0.01,
            seed: 0,
        }
    }
}

/// The fraction of samples within one distance threshold.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ThresholdFractions {
    /// The threshold, m.
    pub threshold_m: f64,
    /// Fraction of reconstruction samples within it of the reference.
    pub precision: f64,
    /// Fraction of reference samples within it of the reconstruction.
    pub completeness: f64,
    /// Harmonic mean of the two.
    pub f_score: f64,
}

/// Surface metrics inside the evaluation ball.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SurfaceMetrics {
    /// Mean distance from reconstruction samples to the reference, m.
    pub accuracy_mean_m: f64,
    /// Mean distance from reference samples to the reconstruction, m.
    pub completeness_mean_m: f64,
    /// Mean of the two means, m.
    pub chamfer_m: f64,
    /// 95th percentile of the reconstruction-to-reference distances, m.
    pub accuracy_p95_m: f64,
    /// 95th percentile of the reference-to-reconstruction distances, m.
    pub completeness_p95_m: f64,
    /// 95th percentile over both directions together, m.
    pub p95_m: f64,
    /// Fractions per threshold.
    pub thresholds: Vec<ThresholdFractions>,
    /// Reconstruction samples inside the ball.
    pub reconstruction_samples: usize,
    /// Reference samples inside the ball (and visible, if masked).
    pub reference_samples: usize,
}

/// [`surface_metrics_with`] with the default sampling, the given thresholds
/// and the whole reference inside the ball.
pub fn surface_metrics(
    mesh: &TriangleMesh,
    reference: &TriangleMesh,
    center: &Vec3,
    radius_m: f64,
    thresholds_m: &[f64],
) -> SurfaceMetrics {
    let config = SurfaceMetricsConfig {
        thresholds_m: thresholds_m.to_vec(),
        ..SurfaceMetricsConfig::default()
    };
    surface_metrics_with(mesh, reference, None, center, radius_m, &config)
}

/// Metrics of `mesh` against `reference` inside the ball (`center`,
/// `radius_m`). Completeness uses only the reference triangles where
/// `reference_mask` is true (e.g. [`super::visible_triangles`]); accuracy
/// always measures against the whole reference.
pub fn surface_metrics_with(
    mesh: &TriangleMesh,
    reference: &TriangleMesh,
    reference_mask: Option<&[bool]>,
    center: &Vec3,
    radius_m: f64,
    config: &SurfaceMetricsConfig,
) -> SurfaceMetrics {
    let inside = |p: &Vec3| (p - center).norm() <= radius_m;
    let samples = |m: &TriangleMesh, mask: Option<&[bool]>, seed: u64| -> Vec<Vec3> {
        let in_ball = ball_mask(m, center, radius_m + config.sample_spacing_m, mask);
        sample_surface(
            m,
            Some(&in_ball),
            config.sample_spacing_m,
            config.max_samples,
            seed,
        )
        .into_iter()
        .map(|(p, _)| p)
        .filter(inside)
        .collect()
    };
    let mesh_samples = samples(mesh, None, config.seed);
    let reference_samples = samples(reference, reference_mask, config.seed.wrapping_add(1));
    let accuracy = distances_to(&mesh_samples, reference, config.max_distance_m);
    let completeness = distances_to(&reference_samples, mesh, config.max_distance_m);
    let mean = |d: &[f64]| {
        if d.is_empty() {
            f64::NAN
        } else {
            d.iter().sum::<f64>() / d.len() as f64
        }
    };
    let fraction = |d: &[f64], t: f64| {
        if d.is_empty() {
            0.0
        } else {
            d.iter().filter(|&&x| x <= t).count() as f64 / d.len() as f64
        }
    };
    let thresholds = config
        .thresholds_m
        .iter()
        .map(|&t| {
            let (p, c) = (fraction(&accuracy, t), fraction(&completeness, t));
            ThresholdFractions {
                threshold_m: t,
                precision: p,
                completeness: c,
                f_score: if p + c > 0.0 {
                    2.0 * p * c / (p + c)
                } else {
                    0.0
                },
            }
        })
        .collect();
    let both: Vec<f64> = accuracy.iter().chain(&completeness).copied().collect();
    let (accuracy_mean_m, completeness_mean_m) = (mean(&accuracy), mean(&completeness));
    SurfaceMetrics {
        accuracy_mean_m,
        completeness_mean_m,
        chamfer_m: 0.5 * (accuracy_mean_m + completeness_mean_m),
        accuracy_p95_m: percentile(&accuracy, 0.95),
        completeness_p95_m: percentile(&completeness, 0.95),
        p95_m: percentile(&both, 0.95),
        thresholds,
        reconstruction_samples: mesh_samples.len(),
        reference_samples: reference_samples.len(),
    }
}

/// Triangles with a corner within `radius` of `center` (and in `mask`).
fn ball_mask(mesh: &TriangleMesh, center: &Vec3, radius: f64, mask: Option<&[bool]>) -> Vec<bool> {
    (0..mesh.triangles.len())
        .map(|t| {
            mask.is_none_or(|m| m.get(t).copied().unwrap_or(false)) && {
                let [a, b, c] = mesh.triangle_vertices(t);
                // Conservative: the triangle's bounding sphere touches the ball.
                let g = (a + b + c) / 3.0;
                let r = (a - g).norm().max((b - g).norm()).max((c - g).norm());
                (g - center).norm() <= radius + r
            }
        })
        .collect()
}

fn distances_to(points: &[Vec3], surface: &TriangleMesh, max_distance_m: f64) -> Vec<f64> {
    let bvh = TriangleBvh::new(surface);
    points
        .par_iter()
        .map(|p| {
            bvh.closest_point(p, max_distance_m)
                .map_or(max_distance_m, |c| c.distance_sq.sqrt())
        })
        .collect()
}

fn percentile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    let k = ((v.len() - 1) as f64 * q).round() as usize;
    let (_, x, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    *x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::marching_cubes_dense;

    fn sphere(radius: f64, center: Vec3, voxel: f64) -> TriangleMesh {
        let n = ((2.0 * radius) / voxel).ceil() as usize + 5;
        let origin = center - Vec3::repeat(voxel * (n as f64 - 1.0) / 2.0);
        let mut values = Vec::with_capacity(n * n * n);
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    let p = origin + voxel * Vec3::new(x as f64, y as f64, z as f64);
                    values.push(((p - center).norm() - radius) as f32);
                }
            }
        }
        marching_cubes_dense(&values, [n; 3], origin, voxel, 0.0).unwrap()
    }

    #[test]
    fn concentric_spheres_give_the_radius_difference() {
        // Fine tessellations, so the distance is the radius gap to ~1 µm.
        let (r, gap) = (0.01, 0.0004);
        let a = sphere(r, Vec3::zeros(), 0.0002);
        let b = sphere(r + gap, Vec3::zeros(), 0.0002);
        let config = SurfaceMetricsConfig {
            sample_spacing_m: 0.0002,
            ..SurfaceMetricsConfig::default()
        };
        let m = surface_metrics_with(&b, &a, None, &Vec3::zeros(), 0.05, &config);
        assert!((m.accuracy_mean_m - gap).abs() < 1e-5, "{m:?}");
        assert!((m.completeness_mean_m - gap).abs() < 1e-5, "{m:?}");
        assert!((m.chamfer_m - gap).abs() < 1e-5);
        assert!((m.p95_m - gap).abs() < 2e-5);
        // 0.25 mm < gap < 0.5 mm.
        assert_eq!(m.thresholds[0].precision, 0.0);
        assert_eq!(m.thresholds[1].precision, 1.0);
        assert_eq!(m.thresholds[1].completeness, 1.0);
    }

    #[test]
    fn missing_half_lowers_completeness_not_accuracy() {
        let a = sphere(0.01, Vec3::zeros(), 0.0005);
        // Keep only the upper half of the reconstruction.
        let keep: Vec<bool> = (0..a.triangles.len())
            .map(|t| a.triangle_vertices(t).iter().all(|p| p.z > 0.0))
            .collect();
        let half = crate::topology::select_triangles(&a, &keep);
        let m = surface_metrics(&half, &a, &Vec3::zeros(), 0.05, &[0.0005]);
        assert!(m.accuracy_mean_m < 1e-9, "{m:?}");
        let c = m.thresholds[0].completeness;
        assert!((c - 0.5).abs() < 0.05, "completeness {c}");
        // The same with the lower half masked out of the reference.
        let upper: Vec<bool> = (0..a.triangles.len())
            .map(|t| a.triangle_vertices(t).iter().any(|p| p.z > 0.001))
            .collect();
        let cfg = SurfaceMetricsConfig {
            thresholds_m: vec![0.0005],
            ..SurfaceMetricsConfig::default()
        };
        let m = surface_metrics_with(&half, &a, Some(&upper), &Vec3::zeros(), 0.05, &cfg);
        assert!(m.thresholds[0].completeness > 0.99, "{m:?}");
        // A ball around a point of the missing half sees only the reference.
        let m = surface_metrics(&half, &a, &Vec3::new(0.0, 0.0, -0.01), 0.003, &[0.0005]);
        assert_eq!(m.reconstruction_samples, 0);
        assert!(m.thresholds[0].completeness < 0.01);
    }
}
