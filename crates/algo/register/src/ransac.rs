//! Global registration: FPFH feature matching, then RANSAC over the matches
//! with Open3D-style correspondence checkers and early termination by
//! confidence (Open3D's `registration_ransac_based_on_feature_matching`).
//!
//! Determinism: hypotheses are drawn in fixed-size batches, hypothesis `k`
//! from its own ChaCha stream seeded by `(seed, k)`; a batch is evaluated in
//! parallel and merged in index order, and the early-termination bound is
//! updated between batches. The result depends on the seed only, not on the
//! number of threads.

use crate::error::RegisterError;
use crate::fpfh::Fpfh;
use crate::information::{inlier_pairs, sum_of_pairs};
use crate::kabsch::kabsch;
use crate::matching::{Correspondence, match_features};
use f2e_geom::{DenseGrid, KdTree, Mat6, NearestNeighbors, PointCloud, Se3, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Hypotheses per batch between early-termination updates.
const BATCH: usize = 512;

/// Cheap tests a sampled hypothesis must pass before it is scored (Open3D's
/// `CorrespondenceChecker*`). `None` disables a checker.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CorrespondenceCheckers {
    /// Edge-length similarity: every pair of sampled source points and the
    /// matching target pair must have lengths within this ratio (0..1).
    /// Default 0.9 (Open3D tutorial).
    pub edge_length_ratio: Option<f64>,
    /// Every sampled pair must be within this distance after alignment,
    /// metres. Default 1.5 mm (1.5 voxels).
    pub distance_m: Option<f64>,
    /// Every sampled pair's normals must agree within this angle after
    /// alignment, radians. Default off.
    pub normal_angle_rad: Option<f64>,
}

impl Default for CorrespondenceCheckers {
    fn default() -> Self {
        Self {
            edge_length_ratio: Some(0.9),
            distance_m: Some(0.0015),
            normal_angle_rad: None,
        }
    }
}

/// RANSAC settings, named after Open3D's parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RansacConfig {
    /// Inlier distance of a correspondence, metres. Default 1.5 mm.
    pub max_correspondence_distance_m: f64,
    /// Correspondences per hypothesis (>= 3). Default 3.
    pub ransac_n: usize,
    /// At most this many hypotheses. Default 100 000.
    pub max_iterations: usize,
    /// Stop once a better hypothesis is this unlikely to be missed. Default 0.999.
    pub confidence: f64,
    /// Keep only mutual nearest-descriptor matches. Default true.
    pub mutual_filter: bool,
    /// Checkers applied to each sample.
    pub checkers: CorrespondenceCheckers,
    /// Refit the best hypothesis to all its inlier matches (a few Kabsch
    /// rounds). Default true.
    pub refine_with_inliers: bool,
    /// Seed of the sampling. Default 0.
    pub seed: u64,
    /// A result whose constraint ratio (see
    /// [`crate::information::constraint_ratio`]) is below this is marked
    /// degenerate. Default 1e-3.
    pub min_constraint_ratio: f64,
}

impl Default for RansacConfig {
    fn default() -> Self {
        Self {
            max_correspondence_distance_m: 0.0015,
            ransac_n: 3,
            max_iterations: 100_000,
            confidence: 0.999,
            mutual_filter: true,
            checkers: CorrespondenceCheckers::default(),
            refine_with_inliers: true,
            seed: 0,
            min_constraint_ratio: 1e-3,
        }
    }
}

impl RansacConfig {
    /// Checks ranges (positive distance, `ransac_n >= 3`, confidence in (0, 1)).
    pub fn validate(&self) -> Result<(), RegisterError> {
        let bad = |m: String| Err(RegisterError::InvalidConfig(m));
        if !(self.max_correspondence_distance_m > 0.0) {
            return bad(format!(
                "RANSAC max_correspondence_distance_m {} must be > 0",
                self.max_correspondence_distance_m
            ));
        }
        if self.ransac_n < 3 || self.max_iterations == 0 {
            return bad(format!(
                "ransac_n {} must be >= 3 and max_iterations {} >= 1",
                self.ransac_n, self.max_iterations
            ));
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return bad(format!(
                "RANSAC confidence {} must be in (0, 1)",
                self.confidence
            ));
        }
        if let Some(r) = self.checkers.edge_length_ratio
            && !(r > 0.0 && r < 1.0)
        {
            return bad(format!("edge_length_ratio {r} must be in (0, 1)"));
        }
        Ok(())
    }
}

/// What global registration found.
#[derive(Clone, Debug, PartialEq)]
pub struct GlobalResult {
    /// The best hypothesis (refined), identity if none passed the checkers.
    pub target_from_source: Se3,
    /// Whether any hypothesis passed the checkers and scored inliers, and the
    /// result is not degenerate.
    pub success: bool,
    /// The inlier set's geometry leaves a direction unconstrained (a plane).
    pub degenerate: bool,
    /// Source points with a target point within the inlier distance, over
    /// all source points (Open3D's final `fitness`).
    pub fitness: f64,
    /// RMS distance of those inliers, metres.
    pub rmse_m: f64,
    /// Number of those inliers.
    pub num_inliers: usize,
    /// Feature matches RANSAC sampled from.
    pub num_correspondences: usize,
    /// Matches consistent with the best hypothesis.
    pub num_correspondence_inliers: usize,
    /// Hypotheses drawn.
    pub iterations: usize,
    /// Point-to-plane information at the result (see [`crate::information`]).
    pub information: Mat6,
}

/// FPFH matching then RANSAC: `target_from_source` from scratch. Both clouds
/// need normals (for the information matrix and the normal checker) and one
/// descriptor per point.
pub fn ransac_fpfh(
    source: &PointCloud,
    source_fpfh: &Fpfh,
    target: &PointCloud,
    target_fpfh: &Fpfh,
    config: &RansacConfig,
) -> Result<GlobalResult, RegisterError> {
    // The index only serves the final evaluation's nearest-within-distance
    // queries: a grid with cells of that distance when the cloud suits one.
    match DenseGrid::new(&target.points, config.max_correspondence_distance_m) {
        Some(grid) => {
            ransac_fpfh_with_index(source, source_fpfh, target, target_fpfh, &grid, config)
        }
        None => {
            let tree = KdTree::new(&target.points);
            ransac_fpfh_with_index(source, source_fpfh, target, target_fpfh, &tree, config)
        }
    }
}

/// [`ransac_fpfh`] with a prebuilt index over `target.points`.
pub fn ransac_fpfh_with_index(
    source: &PointCloud,
    source_fpfh: &Fpfh,
    target: &PointCloud,
    target_fpfh: &Fpfh,
    target_index: &impl NearestNeighbors,
    config: &RansacConfig,
) -> Result<GlobalResult, RegisterError> {
    config.validate()?;
    check_cloud(source, source_fpfh, "source")?;
    check_cloud(target, target_fpfh, "target")?;
    let mut corres = match_features(source_fpfh, target_fpfh, config.mutual_filter);
    if config.mutual_filter && corres.len() < 3 * config.ransac_n {
        // Open3D falls back to the one-way matches when too few are mutual.
        tracing::debug!(
            mutual = corres.len(),
            "too few mutual matches, using one-way matches"
        );
        corres = match_features(source_fpfh, target_fpfh, false);
    }
    ransac_correspondences(source, target, target_index, &corres, config)
}

fn check_cloud(c: &PointCloud, f: &Fpfh, what: &'static str) -> Result<(), RegisterError> {
    if c.len() < 3 {
        return Err(RegisterError::TooFewPoints {
            what,
            got: c.len(),
            needed: 3,
        });
    }
    if c.normals.is_none() {
        return Err(RegisterError::MissingNormals(what));
    }
    c.validate()?;
    if f.len() != c.len() {
        return Err(RegisterError::SizeMismatch {
            what: "FPFH descriptors",
            got: f.len().to_string(),
            expected: format!("{} (one per {what} point)", c.len()),
        });
    }
    Ok(())
}

/// One scored hypothesis.
#[derive(Clone, Copy)]
struct Hypothesis {
    target_from_source: Se3,
    inliers: usize,
    sum_sq_m2: f64,
}

impl Hypothesis {
    /// Open3D's `IsBetterRANSACThan`: more inliers, then lower RMSE.
    fn better_than(&self, other: &Option<Hypothesis>) -> bool {
        match other {
            None => self.inliers > 0,
            Some(o) => {
                self.inliers > o.inliers
                    || (self.inliers == o.inliers
                        && self.inliers > 0
                        && self.sum_sq_m2 < o.sum_sq_m2)
            }
        }
    }
}

/// RANSAC over given correspondences `(source index, target index)`.
pub fn ransac_correspondences(
    source: &PointCloud,
    target: &PointCloud,
    target_index: &impl NearestNeighbors,
    corres: &[Correspondence],
    config: &RansacConfig,
) -> Result<GlobalResult, RegisterError> {
    config.validate()?;
    let mut best: Option<Hypothesis> = None;
    let mut iterations = 0usize;
    let mut bound = config.max_iterations;
    if corres.len() >= config.ransac_n {
        while iterations < bound.min(config.max_iterations) {
            let n = BATCH.min(config.max_iterations - iterations);
            let batch: Vec<Option<Hypothesis>> = (iterations..iterations + n)
                .into_par_iter()
                .map(|k| hypothesis(k, source, target, corres, config))
                .collect();
            iterations += n;
            for h in batch.into_iter().flatten() {
                if h.better_than(&best) {
                    best = Some(h);
                }
            }
            if let Some(b) = &best {
                bound = termination_bound(b.inliers, corres.len(), config);
            }
        }
    }
    let Some(best) = best else {
        return Ok(failure(iterations, corres.len()));
    };
    let target_from_source = if config.refine_with_inliers {
        refine(&best.target_from_source, source, target, corres, config)
    } else {
        best.target_from_source
    };
    let (inliers, _) = score(&target_from_source, source, target, corres, config);
    Ok(evaluate(
        source,
        target,
        target_index,
        target_from_source,
        iterations,
        corres.len(),
        inliers,
        config,
    ))
}

/// Open3D's `log(1 − confidence) / log(1 − wⁿ)` with `w` the match inlier ratio.
fn termination_bound(inliers: usize, n_corres: usize, config: &RansacConfig) -> usize {
    let w = inliers as f64 / n_corres as f64;
    let denom = (1.0 - w.powi(config.ransac_n as i32)).ln();
    if denom >= 0.0 || !denom.is_finite() {
        return if w >= 1.0 { 0 } else { config.max_iterations };
    }
    let k = ((1.0 - config.confidence).ln() / denom).ceil();
    if k.is_finite() && k < config.max_iterations as f64 {
        k.max(0.0) as usize
    } else {
        config.max_iterations
    }
}

/// Hypothesis `k`: sample, check, fit, check, score.
fn hypothesis(
    k: usize,
    source: &PointCloud,
    target: &PointCloud,
    corres: &[Correspondence],
    config: &RansacConfig,
) -> Option<Hypothesis> {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    rng.set_stream(k as u64);
    let sample: Vec<(Vec3, Vec3, usize, usize)> = (0..config.ransac_n)
        .map(|_| {
            let (i, j) = corres[rng.random_range(0..corres.len())];
            let (i, j) = (i as usize, j as usize);
            (source.points[i], target.points[j], i, j)
        })
        .collect();
    if let Some(ratio) = config.checkers.edge_length_ratio
        && !edge_lengths_agree(&sample, ratio)
    {
        return None;
    }
    let t = kabsch(sample.iter().map(|s| (s.0, s.1)))?;
    if let Some(d) = config.checkers.distance_m
        && sample
            .iter()
            .any(|s| (t.transform_point(&s.0) - s.1).norm() > d)
    {
        return None;
    }
    if let (Some(angle), Some(ns), Some(nt)) = (
        config.checkers.normal_angle_rad,
        source.normals.as_deref(),
        target.normals.as_deref(),
    ) && sample
        .iter()
        .any(|s| t.transform_vector(&ns[s.2]).dot(&nt[s.3]) < angle.cos())
    {
        return None;
    }
    let (inliers, sum_sq_m2) = score(&t, source, target, corres, config);
    Some(Hypothesis {
        target_from_source: t,
        inliers,
        sum_sq_m2,
    })
}

/// Open3D's `CorrespondenceCheckerBasedOnEdgeLength`.
fn edge_lengths_agree(sample: &[(Vec3, Vec3, usize, usize)], ratio: f64) -> bool {
    for a in 0..sample.len() {
        for b in a + 1..sample.len() {
            let ls = (sample[a].0 - sample[b].0).norm();
            let lt = (sample[a].1 - sample[b].1).norm();
            if !(ls >= lt * ratio && lt >= ls * ratio) {
                return false;
            }
        }
    }
    true
}

/// Matches within the inlier distance under `t`, and their squared distances' sum.
fn score(
    t: &Se3,
    source: &PointCloud,
    target: &PointCloud,
    corres: &[Correspondence],
    config: &RansacConfig,
) -> (usize, f64) {
    let max_sq = config.max_correspondence_distance_m.powi(2);
    let (r, tr) = (t.rotation.matrix(), t.translation);
    let mut inliers = 0;
    let mut sum = 0.0;
    for &(i, j) in corres {
        let d = (r * source.points[i as usize] + tr - target.points[j as usize]).norm_squared();
        if d <= max_sq {
            inliers += 1;
            sum += d;
        }
    }
    (inliers, sum)
}

/// A few rounds of Kabsch over the inlier matches of the current estimate.
fn refine(
    start: &Se3,
    source: &PointCloud,
    target: &PointCloud,
    corres: &[Correspondence],
    config: &RansacConfig,
) -> Se3 {
    let max_sq = config.max_correspondence_distance_m.powi(2);
    let mut t = *start;
    for _ in 0..3 {
        let inl: Vec<(Vec3, Vec3)> = corres
            .iter()
            .map(|&(i, j)| (source.points[i as usize], target.points[j as usize]))
            .filter(|(p, q)| (t.transform_point(p) - q).norm_squared() <= max_sq)
            .collect();
        match kabsch(inl.iter().copied()) {
            Some(next) if score(&next, source, target, corres, config).0 >= inl.len() => t = next,
            _ => break,
        }
    }
    t
}

fn failure(iterations: usize, num_correspondences: usize) -> GlobalResult {
    GlobalResult {
        target_from_source: Se3::identity(),
        success: false,
        degenerate: false,
        fitness: 0.0,
        rmse_m: 0.0,
        num_inliers: 0,
        num_correspondences,
        num_correspondence_inliers: 0,
        iterations,
        information: Mat6::zeros(),
    }
}

/// Final evaluation on all source points (Open3D's closing `EvaluateRegistration`).
#[allow(clippy::too_many_arguments)]
fn evaluate(
    source: &PointCloud,
    target: &PointCloud,
    target_index: &impl NearestNeighbors,
    target_from_source: Se3,
    iterations: usize,
    num_correspondences: usize,
    num_correspondence_inliers: usize,
    config: &RansacConfig,
) -> GlobalResult {
    let d = config.max_correspondence_distance_m;
    let (pairs, sum_sq) = inlier_pairs(source, target, target_index, &target_from_source, d);
    let n = pairs.len();
    let information = sum_of_pairs(&pairs);
    let degenerate = information.constraint_ratio() < config.min_constraint_ratio;
    GlobalResult {
        target_from_source,
        success: n > 0 && !degenerate,
        degenerate,
        fitness: n as f64 / source.len() as f64,
        rmse_m: if n > 0 {
            (sum_sq / n as f64).sqrt()
        } else {
            0.0
        },
        num_inliers: n,
        num_correspondences,
        num_correspondence_inliers,
        iterations,
        information: information.information(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn termination_bound_follows_open3d() {
        let c = RansacConfig::default();
        // w = 0.5: log(0.001) / log(1 - 0.125) = 51.7 -> 52.
        assert_eq!(termination_bound(50, 100, &c), 52);
        assert_eq!(termination_bound(100, 100, &c), 0);
        assert_eq!(termination_bound(0, 100, &c), c.max_iterations);
    }

    #[test]
    fn edge_checker_rejects_inconsistent_triangles() {
        let p = [Vec3::zeros(), Vec3::x(), Vec3::y()];
        let same: Vec<_> = p.iter().map(|x| (*x, *x + Vec3::z(), 0, 0)).collect();
        assert!(edge_lengths_agree(&same, 0.9));
        let mut bad = same.clone();
        bad[1].1 = Vec3::x() * 2.0;
        assert!(!edge_lengths_agree(&bad, 0.9));
    }
}
