//! The Gauss-Newton loop every ICP variant runs (kiss-icp / small_gicp style):
//! associate, build the normal equations, solve, update on the left, repeat.

use super::config::{IcpConfig, IcpResult};
use crate::error::RegisterError;
use crate::information::{CHUNK, constraint_ratio, information_from_pairs, inlier_pairs};
use f2e_geom::{Mat3, Mat6, NearestNeighbors, PointCloud, Se3, Vec3, Vec6};
use rayon::prelude::*;

/// Normal equations `H δ = −g` accumulated over correspondences.
#[derive(Clone, Copy, Debug)]
pub(crate) struct System {
    pub h: Mat6,
    pub g: Vec6,
    pub inliers: usize,
    /// Sum of the inliers' squared point-to-point distances, m².
    pub sum_sq_m2: f64,
}

impl System {
    fn zero() -> Self {
        Self {
            h: Mat6::zeros(),
            g: Vec6::zeros(),
            inliers: 0,
            sum_sq_m2: 0.0,
        }
    }

    /// Open3D's `(fitness, inlier_rmse)` of the correspondences.
    fn fit(&self, num_source: usize) -> (f64, f64) {
        (
            self.inliers as f64 / num_source.max(1) as f64,
            (self.sum_sq_m2 / self.inliers.max(1) as f64).sqrt(),
        )
    }

    fn add(mut self, o: &System) -> Self {
        self.h += o.h;
        self.g += o.g;
        self.inliers += o.inliers;
        self.sum_sq_m2 += o.sum_sq_m2;
        self
    }

    /// Adds one weighted residual with its Jacobian row.
    pub fn add_row(&mut self, j: &Vec6, r: f64, w: f64) {
        self.h += (w * j) * j.transpose();
        self.g += (w * r) * j;
    }
}

/// One ICP variant: the residuals of source point `i`, aligned to `p_aligned`
/// under rotation `rotation`, against target point `j`.
pub(crate) trait Objective: Sync {
    fn linearize(
        &self,
        i: usize,
        p_aligned: &Vec3,
        j: usize,
        rotation: &Mat3,
        config: &IcpConfig,
        system: &mut System,
    );
}

/// Checks the clouds and the guess shared by every variant.
pub(crate) fn check_inputs(
    source: &PointCloud,
    target: &PointCloud,
    guess: &Se3,
    config: &IcpConfig,
) -> Result<(), RegisterError> {
    config.validate()?;
    for (c, what) in [(source, "source"), (target, "target")] {
        if c.is_empty() {
            return Err(RegisterError::Empty(what));
        }
        c.validate()?;
    }
    if target.normals.is_none() {
        return Err(RegisterError::MissingNormals("target"));
    }
    if !guess.is_finite() {
        return Err(RegisterError::NonFinite("initial guess target_from_source"));
    }
    Ok(())
}

/// Runs the loop from `guess` and evaluates the final transform.
pub(crate) fn run(
    source: &PointCloud,
    target: &PointCloud,
    target_index: &impl NearestNeighbors,
    guess: &Se3,
    objective: &impl Objective,
    config: &IcpConfig,
) -> IcpResult {
    let mut target_from_source = *guess;
    let mut converged = false;
    let mut iterations = 0;
    let mut previous_step: Option<Vec6> = None;
    let mut previous_fit: Option<(f64, f64)> = None;
    // The inlier pairs of the last search, when the loop stops without
    // moving after it (the evaluation would repeat that very search).
    let mut final_pairs = None;
    let normals = target.normals.as_deref().unwrap_or(&[]);
    for _ in 0..config.max_iterations {
        iterations += 1;
        let (system, pairs) = build_system(
            source,
            normals,
            target_index,
            &target_from_source,
            objective,
            config,
        );
        if system.inliers < config.min_inliers.max(6) {
            break;
        }
        // Open3D's test, made after each correspondence search: fitness and
        // RMSE no longer change (off with zero thresholds).
        let fit = system.fit(source.len());
        if let Some(prev) = previous_fit
            && (fit.0 - prev.0).abs() < config.relative_fitness
            && (fit.1 - prev.1).abs() < config.relative_rmse_m
        {
            converged = true;
            final_pairs = Some((pairs, system.sum_sq_m2));
            break;
        }
        previous_fit = Some(fit);
        let Some(step) = solve(&system) else { break };
        target_from_source = Se3::exp(&step) * target_from_source;
        if is_small(&step, config) {
            converged = true;
            break;
        }
        // Nearest-neighbour switching can make the iteration hop between two
        // poses (step, −step, ...): settle in the middle and stop.
        if let Some(prev) = previous_step
            && is_small(&(step + prev), config)
        {
            target_from_source = Se3::exp(&(-0.5 * step)) * target_from_source;
            converged = true;
            break;
        }
        previous_step = Some(step);
    }
    let (pairs, sum_sq) = final_pairs.unwrap_or_else(|| {
        inlier_pairs(
            source,
            target,
            target_index,
            &target_from_source,
            config.max_correspondence_distance_m,
        )
    });
    evaluate(
        source.len(),
        &pairs,
        sum_sq,
        target_from_source,
        converged,
        iterations,
        config,
    )
}

/// Both parts of a step are below the convergence thresholds.
fn is_small(step: &Vec6, config: &IcpConfig) -> bool {
    step.fixed_rows::<3>(0).norm() < config.translation_eps_m
        && step.fixed_rows::<3>(3).norm() < config.rotation_eps_rad
}

/// Associates every source point with its nearest target point within the
/// correspondence distance and accumulates the variant's normal equations
/// (fixed chunks, summed in order: reproducible). Also returns the inlier
/// pairs `(aligned source point, target normal)`, exactly as
/// [`inlier_pairs`] finds them at this transform.
fn build_system(
    source: &PointCloud,
    target_normals: &[Vec3],
    target_index: &impl NearestNeighbors,
    target_from_source: &Se3,
    objective: &impl Objective,
    config: &IcpConfig,
) -> (System, Vec<(Vec3, Vec3)>) {
    let max_sq = config.max_correspondence_distance_m.powi(2);
    let rotation = target_from_source.rotation.matrix();
    let t = target_from_source.translation;
    let chunks: Vec<(System, Vec<(Vec3, Vec3)>)> = source
        .points
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut system = System::zero();
            let mut pairs = Vec::with_capacity(chunk.len());
            for (k, p) in chunk.iter().enumerate() {
                let pa = rotation * p + t;
                if let Some(nb) =
                    target_index.nearest_within(&pa, config.max_correspondence_distance_m)
                    && nb.distance_sq <= max_sq
                {
                    system.inliers += 1;
                    system.sum_sq_m2 += nb.distance_sq;
                    if let Some(n) = target_normals.get(nb.index) {
                        pairs.push((pa, *n));
                    }
                    objective.linearize(
                        c * CHUNK + k,
                        &pa,
                        nb.index,
                        &rotation,
                        config,
                        &mut system,
                    );
                }
            }
            (system, pairs)
        })
        .collect();
    let mut system = System::zero();
    let mut pairs = Vec::with_capacity(chunks.iter().map(|c| c.1.len()).sum());
    for (s, p) in chunks {
        system = system.add(&s);
        pairs.extend(p);
    }
    (system, pairs)
}

/// `δ = −H⁻¹ g` with a tiny Levenberg damping so that unconstrained
/// directions (degenerate geometry) get a zero step instead of a blow-up.
fn solve(system: &System) -> Option<Vec6> {
    let scale = (0..6).map(|i| system.h[(i, i)]).fold(0.0f64, f64::max);
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let damped = system.h + Mat6::identity() * (1e-9 * scale);
    let step = damped.cholesky()?.solve(&(-system.g));
    step.iter().all(|x| x.is_finite()).then_some(step)
}

/// Fitness, RMSE, information and conditioning at the final transform, from
/// its inlier `pairs` and their squared distances' sum.
fn evaluate(
    num_source: usize,
    pairs: &[(Vec3, Vec3)],
    sum_sq: f64,
    target_from_source: Se3,
    converged: bool,
    iterations: usize,
    config: &IcpConfig,
) -> IcpResult {
    let n = pairs.len();
    let ratio = constraint_ratio(pairs);
    let degenerate = ratio < config.min_constraint_ratio;
    IcpResult {
        target_from_source,
        converged: converged && !degenerate && n >= config.min_inliers,
        degenerate,
        iterations,
        num_inliers: n,
        fitness: n as f64 / num_source.max(1) as f64,
        rmse_m: if n > 0 {
            (sum_sq / n as f64).sqrt()
        } else {
            0.0
        },
        information: information_from_pairs(pairs),
        constraint_ratio: ratio,
    }
}
