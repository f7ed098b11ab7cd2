//! The Gauss-Newton loop every ICP variant runs (kiss-icp / small_gicp style):
//! associate, build the normal equations, solve, update on the left, repeat.

use super::config::{IcpConfig, IcpResult};
use crate::error::RegisterError;
use crate::information::{CHUNK, InformationSum, add_lower_outer, add_symmetric};
use f2e_geom::{DenseGrid, Mat3, Mat6, NearestNeighbors, Neighbor, PointCloud, Se3, Vec3, Vec6};
use rayon::prelude::*;

/// Normal equations `H δ = −g` accumulated over correspondences.
#[derive(Clone, Copy, Debug)]
pub(crate) struct System {
    /// `H`, or the part of it added directly (generalized ICP's 3-row
    /// blocks); [`Self::hessian`] is the whole.
    pub h: Mat6,
    /// The lower triangle of what [`Self::add_row`] adds to `H`, row by row
    /// (`H[a][b]`, `b ≤ a`): 21 products per row instead of 36.
    lower: [f64; 21],
    pub g: Vec6,
    pub inliers: usize,
    /// Sum of the inliers' squared point-to-point distances, m².
    pub sum_sq_m2: f64,
}

impl System {
    fn zero() -> Self {
        Self {
            h: Mat6::zeros(),
            lower: [0.0; 21],
            g: Vec6::zeros(),
            inliers: 0,
            sum_sq_m2: 0.0,
        }
    }

    /// The whole `H` (symmetric).
    fn hessian(&self) -> Mat6 {
        add_symmetric(self.h, &self.lower)
    }

    /// Open3D's `(fitness, inlier_rmse)` of the correspondences.
    fn fit(&self, num_source: usize) -> (f64, f64) {
        (
            self.inliers as f64 / num_source.max(1) as f64,
            (self.sum_sq_m2 / self.inliers.max(1) as f64).sqrt(),
        )
    }

    fn add(mut self, o: &Self) -> Self {
        self.h += o.h;
        for (l, o) in self.lower.iter_mut().zip(&o.lower) {
            *l += o;
        }
        self.g += o.g;
        self.inliers += o.inliers;
        self.sum_sq_m2 += o.sum_sq_m2;
        self
    }

    /// Adds a 3-row residual `e` with Jacobian `J = [I, −p^]` (a point
    /// `p` moved on the left) and weight matrix `m` (symmetric, weighted):
    /// `JᵀmJ` to `H` (lower triangle) and `Jᵀm e` to `g`, written out:
    /// with `B = −p^`, row `r` of `mB` is `p × m_r`, column `c` of `BᵀmB`
    /// is `p × (mB)_c` and `Bᵀ(m e) = p × (m e)`; 66 products where the
    /// 6x3 · 3x3 · 3x6 matrix product takes 162.
    pub fn add_point_block(&mut self, m: &Mat3, p: &Vec3, e: &Vec3) {
        let row = |r: usize| Vec3::new(m[(r, 0)], m[(r, 1)], m[(r, 2)]);
        // mb[r] = row r of mB.
        let mb = [p.cross(&row(0)), p.cross(&row(1)), p.cross(&row(2))];
        let col = |c: usize| Vec3::new(mb[0][c], mb[1][c], mb[2][c]);
        let (q0, q1, q2) = (p.cross(&col(0)), p.cross(&col(1)), p.cross(&col(2)));
        let l = &mut self.lower;
        // Rows 0-2: m (lower triangle).
        l[0] += m[(0, 0)];
        l[1] += m[(1, 0)];
        l[2] += m[(1, 1)];
        l[3] += m[(2, 0)];
        l[4] += m[(2, 1)];
        l[5] += m[(2, 2)];
        // Rows 3-5: H[3 + r][c] = (Bᵀm)[r][c] = (mB)[c][r], then BᵀmB.
        for (r, base) in [(0usize, 6usize), (1, 10), (2, 15)] {
            l[base] += mb[0][r];
            l[base + 1] += mb[1][r];
            l[base + 2] += mb[2][r];
        }
        l[9] += q0[0];
        l[13] += q0[1];
        l[14] += q1[1];
        l[18] += q0[2];
        l[19] += q1[2];
        l[20] += q2[2];
        let me = m * e;
        let pme = p.cross(&me);
        for k in 0..3 {
            self.g[k] += me[k];
            self.g[3 + k] += pme[k];
        }
    }

    /// Adds one weighted residual with its Jacobian row: `w jᵀj` to `H`
    /// (its lower triangle, each entry `(w j_a) j_b` as the full outer
    /// product would have it), `w r j` to `g`.
    #[inline(always)]
    pub fn add_row(&mut self, j: &Vec6, r: f64, w: f64) {
        add_lower_outer(&mut self.lower, &(w * j), j);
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

/// The correspondence search of one run: a [`DenseGrid`] over the
/// target points when it suits the cloud and the gate (built once per run,
/// linear time), else the caller's index. Both are exact with the same tie
/// rule, so the choice changes the speed, not the result.
enum Search<'a, N> {
    Grid(DenseGrid),
    Index(&'a N),
}

impl<'a, N: NearestNeighbors> Search<'a, N> {
    fn new(target: &PointCloud, target_index: &'a N, max_dist_m: f64) -> Self {
        DenseGrid::new(&target.points, max_dist_m).map_or(Self::Index(target_index), Self::Grid)
    }

    /// The nearest target point at squared distance at most `max_sq`.
    fn nearest_within_sq(&self, query: &Vec3, max_sq: f64) -> Option<Neighbor> {
        match self {
            Self::Grid(grid) => grid.nearest_within_sq(query, max_sq),
            Self::Index(index) => index
                .nearest_within(query, max_sq.sqrt() * (1.0 + BOUND_SLACK))
                .filter(|n| n.distance_sq <= max_sq),
        }
    }

    /// [`Self::nearest_within_sq`] and a lower bound on the squared
    /// distance to every other target point (the grid's
    /// [`DenseGrid::nearest_two_within_sq`]); the caller's index gives no
    /// bound (0), so its searches are never skipped.
    fn nearest_two_within_sq(&self, query: &Vec3, max_sq: f64) -> (Option<Neighbor>, f64) {
        match self {
            Self::Grid(grid) => grid.nearest_two_within_sq(query, max_sq),
            Self::Index(_) => (self.nearest_within_sq(query, max_sq), 0.0),
        }
    }
}

/// Relative slack on a last match's squared distance used as the search bound
/// (the bound only has to be at least the nearest distance).
const BOUND_SLACK: f64 = 1e-12;

/// No match (a `matches` slot's value).
const NO_MATCH: u32 = u32::MAX;

/// What a source point's last correspondence search established, so that a
/// later pass can tell, without searching, that its match has not changed:
/// its match (in `matches`) was the unique nearest target point and every
/// other target point was at least `others_m` from `at`, where the search
/// was made (with no match: every target point was). After the point moves
/// to `p`, the match is still the unique nearest if
/// `|p − q_match| + |p − at| < others_m` (triangle inequality), and still
/// none (no target point within the gate) if `others_m − |p − at| > gate`.
/// `others_m = 0` forces a search.
#[derive(Clone, Copy, Debug)]
struct Searched {
    at: Vec3,
    others_m: f64,
}

impl Searched {
    const UNKNOWN: Self = Self {
        at: Vec3::new(0.0, 0.0, 0.0),
        others_m: 0.0,
    };

    /// The match of the point now at `pa` within the gate `gate_m`, given
    /// its last match `last` (`NO_MATCH` if none) at squared distance
    /// `last_sq` from `pa`: kept without a search when this record proves it
    /// unchanged, else searched (a reach of [`REUSE_REACH`] beyond the last
    /// match's distance, or the gate) and recorded.
    fn associate<N: NearestNeighbors>(
        &mut self,
        search: &Search<'_, N>,
        pa: &Vec3,
        last: u32,
        last_sq: f64,
        gate_m: f64,
    ) -> Option<Neighbor> {
        let max_sq = gate_m * gate_m;
        let moved_m = (pa - self.at).norm();
        if last != NO_MATCH && last_sq.sqrt() + moved_m + REUSE_MARGIN_M < self.others_m {
            // Still the unique nearest, in the gate or not; past it, it
            // bounds every point from here.
            if last_sq <= max_sq {
                return Some(Neighbor {
                    index: last as usize,
                    distance_sq: last_sq,
                });
            }
            *self = Self {
                at: *pa,
                others_m: last_sq.sqrt(),
            };
            return None;
        }
        if last == NO_MATCH && self.others_m - moved_m - REUSE_MARGIN_M > gate_m {
            return None;
        }
        let hint_m = if last == NO_MATCH {
            gate_m
        } else {
            last_sq.sqrt().min(gate_m)
        };
        let (nb, others_sq) =
            search.nearest_two_within_sq(pa, (hint_m + gate_m * REUSE_REACH).powi(2));
        // Past the gate, the nearest bounds every point.
        let (nb, others_sq) = match nb {
            Some(nb) if nb.distance_sq > max_sq => (None, nb.distance_sq),
            other => (other, others_sq),
        };
        *self = Self {
            at: *pa,
            others_m: others_sq.sqrt(),
        };
        nb
    }
}

/// A first search's bound is the nearest of the previous point's match and
/// this many target points either side of it in index order.
const HINT_NEIGHBORS: usize = 2;

/// Absolute margin of the reuse tests, metres: far above the rounding of
/// distances between points a few metres from the origin (~1e-15 m), far
/// below any distance that matters.
const REUSE_MARGIN_M: f64 = 1e-9;

/// The searches that record a [`Searched`] bound look this far (a fraction of
/// the gate) beyond the last match's distance, or beyond the gate for a
/// point without one, so that the record still decides after the point
/// moves by about half of it: 0.2 mm at a 2 mm gate, twice the motion of a
/// typical third ICP step on TrueDepth ear clouds. Wider costs more per
/// search than it saves (0.05-0.2 of the gate measured within 3 % of each
/// other in instructions).
const REUSE_REACH: f64 = 0.1;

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
pub(crate) fn run<O: Objective>(
    source: &PointCloud,
    target: &PointCloud,
    target_index: &impl NearestNeighbors,
    guess: &Se3,
    objective: &O,
    config: &IcpConfig,
) -> IcpResult {
    let search = Search::new(target, target_index, config.max_correspondence_distance_m);
    run_with(source, target, &search, guess, objective, config)
}

/// [`run`] with the correspondence search chosen.
fn run_with<N: NearestNeighbors, O: Objective>(
    source: &PointCloud,
    target: &PointCloud,
    search: &Search<'_, N>,
    guess: &Se3,
    objective: &O,
    config: &IcpConfig,
) -> IcpResult {
    let mut target_from_source = *guess;
    let mut converged = false;
    let mut iterations = 0;
    let mut previous_step: Option<Vec6> = None;
    let mut previous_fit: Option<(f64, f64)> = None;
    // Each source point's match of the last search (`NO_MATCH` if none): its
    // distance at the new transform bounds the new nearest distance, which
    // prunes the search; at the end, the inlier pairs.
    let mut matches = vec![NO_MATCH; source.len()];
    // What each point's last search established, from the second pass on
    // (the first step, from the initial guess, moves the points too far for
    // a record to be of use).
    let mut searched = vec![Searched::UNKNOWN; source.len()];
    // The squared distances' sum of the last search while the transform has
    // not moved since (the evaluation would repeat that very search).
    let mut current_sum_sq = None;
    for _ in 0..config.max_iterations {
        iterations += 1;
        let system = build_system(
            source,
            target,
            search,
            &mut matches,
            &mut searched,
            iterations > 1,
            &target_from_source,
            Some(objective),
            config,
        );
        current_sum_sq = Some(system.sum_sq_m2);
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
            break;
        }
        previous_fit = Some(fit);
        let Some(step) = solve(&system) else { break };
        target_from_source = Se3::exp(&step) * target_from_source;
        current_sum_sq = None;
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
    let sum_sq = current_sum_sq.unwrap_or_else(|| {
        build_system(
            source,
            target,
            search,
            &mut matches,
            &mut searched,
            true,
            &target_from_source,
            None::<&O>,
            config,
        )
        .sum_sq_m2
    });
    let information = information_of_matches(source, target, &matches, &target_from_source);
    evaluate(
        source.len(),
        &information,
        sum_sq,
        target_from_source,
        converged,
        iterations,
        config,
    )
}

/// The information sums of the inlier pairs `(aligned source point, target
/// normal)` of `matches` (the last search's, at `target_from_source`): what
/// [`crate::information::information_matrix`] pairs at this transform, in one
/// pass with no list of pairs (fixed chunks, summed in order).
fn information_of_matches(
    source: &PointCloud,
    target: &PointCloud,
    matches: &[u32],
    target_from_source: &Se3,
) -> InformationSum {
    let rotation = target_from_source.rotation.matrix();
    let t = target_from_source.translation;
    let normals = target.normals.as_deref().unwrap_or(&[]);
    let centroid = source.points.iter().sum::<Vec3>() / source.len().max(1) as f64;
    let origin = rotation * centroid + t;
    source
        .points
        .par_chunks(CHUNK)
        .zip(matches.par_chunks(CHUNK))
        .map(|(points, matches)| {
            let mut sum = InformationSum::new(origin);
            for (p, &j) in points.iter().zip(matches) {
                if let Some(n) = normals.get(j as usize) {
                    sum.add(&(rotation * p + t), n);
                }
            }
            sum
        })
        .collect::<Vec<_>>()
        .iter()
        .fold(InformationSum::new(origin), |a, b| a.merge(b))
}

/// Both parts of a step are below the convergence thresholds.
fn is_small(step: &Vec6, config: &IcpConfig) -> bool {
    step.fixed_rows::<3>(0).norm() < config.translation_eps_m
        && step.fixed_rows::<3>(3).norm() < config.rotation_eps_rad
}

/// Associates every source point with its nearest target point within the
/// correspondence distance, into `matches`, and accumulates the variant's
/// normal equations, if given (fixed chunks, summed in order:
/// reproducible). The search of each point is bounded by the distance, at
/// this transform, of its last match (`matches` on entry) or else of the
/// nearest of the previous point's match and its [`HINT_NEIGHBORS`] index
/// neighbours either side, which only prunes it: the match is the exact
/// nearest (ties to the lower index) whatever the bound. With `reuse`, a
/// point whose match provably cannot have changed since its last search
/// (see [`Searched`]) is not searched again, and each search made records
/// what it established in `searched`.
#[allow(clippy::too_many_arguments)]
fn build_system<N: NearestNeighbors, O: Objective>(
    source: &PointCloud,
    target: &PointCloud,
    search: &Search<'_, N>,
    matches: &mut [u32],
    searched: &mut [Searched],
    reuse: bool,
    target_from_source: &Se3,
    objective: Option<&O>,
    config: &IcpConfig,
) -> System {
    let gate_m = config.max_correspondence_distance_m;
    let max_sq = gate_m * gate_m;
    let rotation = target_from_source.rotation.matrix();
    let t = target_from_source.translation;
    let dist_sq = |pa: &Vec3, j: u32| {
        target.points.get(j as usize).map_or(f64::INFINITY, |q| {
            let (dx, dy, dz) = (q.x - pa.x, q.y - pa.y, q.z - pa.z);
            dx * dx + dy * dy + dz * dz
        })
    };
    // The nearest of target point `j` and its neighbours in index order:
    // a bound on the nearest distance, tighter than `j`'s alone where the
    // cloud is stored in spatial order (voxel downsampling's output is;
    // measured on the bench pairs' first pass: the median bound 1.3 -> 0.77
    // mm against a true nearest distance of 0.6 mm).
    let near_sq = |pa: &Vec3, j: u32| {
        if j == NO_MATCH {
            return f64::INFINITY;
        }
        let lo = (j as usize).saturating_sub(HINT_NEIGHBORS);
        let hi = (j as usize + HINT_NEIGHBORS + 1).min(target.points.len());
        target.points[lo.min(hi)..hi]
            .iter()
            .fold(f64::INFINITY, |m, q| {
                let (dx, dy, dz) = (q.x - pa.x, q.y - pa.y, q.z - pa.z);
                let d = dx * dx + dy * dy + dz * dz;
                if d < m { d } else { m }
            })
    };
    let chunks: Vec<System> = source
        .points
        .par_chunks(CHUNK)
        .zip(matches.par_chunks_mut(CHUNK))
        .zip(searched.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, ((chunk, chunk_matches), chunk_searched))| {
            let mut system = System::zero();
            let mut previous = NO_MATCH;
            for (k, (p, slot)) in chunk.iter().zip(chunk_matches.iter_mut()).enumerate() {
                let pa = rotation * p + t;
                let record = if reuse {
                    chunk_searched.get_mut(k)
                } else {
                    None
                };
                let found = match record {
                    Some(record) => {
                        record.associate(search, &pa, *slot, dist_sq(&pa, *slot), gate_m)
                    }
                    None => {
                        let j = if *slot == NO_MATCH { previous } else { *slot };
                        let bound_sq = (near_sq(&pa, j) * (1.0 + BOUND_SLACK)).min(max_sq);
                        search
                            .nearest_within_sq(&pa, bound_sq)
                            .filter(|nb| nb.distance_sq <= max_sq)
                    }
                };
                *slot = NO_MATCH;
                if let Some(nb) = found {
                    *slot = nb.index as u32;
                    previous = *slot;
                    system.inliers += 1;
                    system.sum_sq_m2 += nb.distance_sq;
                    if let Some(objective) = objective {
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
            }
            system
        })
        .collect();
    chunks.iter().fold(System::zero(), System::add)
}

/// `δ = −H⁻¹ g` with a tiny Levenberg damping so that unconstrained
/// directions (degenerate geometry) get a zero step instead of a blow-up.
fn solve(system: &System) -> Option<Vec6> {
    let h = system.hessian();
    let scale = (0..6).map(|i| h[(i, i)]).fold(0.0f64, f64::max);
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let damped = h + Mat6::identity() * (1e-9 * scale);
    let step = damped.cholesky()?.solve(&(-system.g));
    step.iter().all(|x| x.is_finite()).then_some(step)
}

/// Fitness, RMSE, information and conditioning at the final transform, from
/// its inlier pairs' information sums and squared distances' sum.
fn evaluate(
    num_source: usize,
    information: &InformationSum,
    sum_sq: f64,
    target_from_source: Se3,
    converged: bool,
    iterations: usize,
    config: &IcpConfig,
) -> IcpResult {
    let n = information.count();
    let ratio = information.constraint_ratio();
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
        information: information.information(),
        constraint_ratio: ratio,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use f2e_geom::KdTree;

    #[test]
    fn a_point_block_adds_what_the_matrix_product_adds() {
        let m0 = nalgebra::Matrix3::new(2.0, 0.3, -0.4, 0.3, 1.5, 0.2, -0.4, 0.2, 0.9);
        let (p, e) = (Vec3::new(0.01, -0.02, 0.25), Vec3::new(1e-3, -2e-3, 5e-4));
        let mut s = System::zero();
        s.add_point_block(&m0, &p, &e);
        s.add_point_block(&m0, &p, &e);
        let mut jac = nalgebra::Matrix3x6::zeros();
        jac.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Mat3::identity());
        jac.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-f2e_geom::lie::hat(&p)));
        let h = jac.transpose() * m0 * jac * 2.0;
        let g = jac.transpose() * m0 * e * 2.0;
        assert!(
            (s.hessian() - h).abs().max() < 1e-12,
            "{} vs {h}",
            s.hessian()
        );
        assert!((s.g - g).abs().max() < 1e-15, "{} vs {g}", s.g);
    }

    /// A wavy sheet with its analytic normals, seen from `target_from_source`.
    fn sheet(target_from_source: &Se3, step_m: f64) -> PointCloud {
        let (mut points, mut normals) = (Vec::new(), Vec::new());
        let n = (0.04 / step_m) as usize;
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f64 * step_m - 0.02, j as f64 * step_m - 0.02);
                let (a, k) = (0.004, 150.0);
                let z = 0.25 + a * (k * x).sin() * (0.7 * k * y).cos();
                let dzdx = a * k * (k * x).cos() * (0.7 * k * y).cos();
                let dzdy = -a * 0.7 * k * (k * x).sin() * (0.7 * k * y).sin();
                points.push(target_from_source.transform_point(&Vec3::new(x, y, z)));
                let normal = Vec3::new(-dzdx, -dzdy, 1.0).normalize();
                normals.push(target_from_source.rotation.matrix() * normal);
            }
        }
        let mut cloud = PointCloud::from_points(points);
        cloud.normals = Some(normals);
        cloud
    }

    /// Passes that reuse the last search (the grid's, with its records)
    /// find exactly the matches and sums of fresh searches (the k-d tree's,
    /// which never skip), over a walk of small and large motions: every
    /// skip made is one a search would have confirmed.
    #[test]
    fn skipped_searches_find_what_a_search_finds() {
        let target = sheet(&Se3::identity(), 0.0008);
        let source = sheet(
            &Se3::exp(&Vec6::new(0.0004, 0.0, 0.0, 0.0, 0.0, 0.0)),
            0.001,
        );
        let tree = KdTree::new(&target.points);
        let objective = super::super::point_to_plane::objective_for_tests(&target);
        let config = IcpConfig {
            max_correspondence_distance_m: 0.002,
            ..Default::default()
        };
        let grid = Search::<KdTree>::Grid(DenseGrid::new(&target.points, 0.002).expect("grid"));
        let fresh = Search::Index(&tree);
        let n = source.len();
        let (mut reused, mut searched) = (vec![NO_MATCH; n], vec![Searched::UNKNOWN; n]);
        let (mut plain, mut unused) = (vec![NO_MATCH; n], vec![Searched::UNKNOWN; n]);
        let mut pose = Se3::identity();
        let mut skipped = 0;
        for step in 0..40 {
            // Mostly micrometre steps (skips), now and then a millimetre one.
            let s = if step % 9 == 4 {
                1e-3
            } else {
                2e-6 * (1 + step % 5) as f64
            };
            let k = step as f64;
            pose = Se3::exp(&Vec6::new(
                s * k.sin(),
                s * (1.3 * k).cos(),
                0.5 * s,
                30.0 * s * (0.7 * k).sin(),
                -20.0 * s,
                10.0 * s * k.cos(),
            )) * pose;
            let before = searched.clone();
            let a = build_system(
                &source,
                &target,
                &grid,
                &mut reused,
                &mut searched,
                step > 0,
                &pose,
                Some(&objective),
                &config,
            );
            let b = build_system(
                &source,
                &target,
                &fresh,
                &mut plain,
                &mut unused,
                step > 0,
                &pose,
                Some(&objective),
                &config,
            );
            let differ = reused.iter().zip(&plain).filter(|(x, y)| x != y).count();
            assert_eq!(differ, 0, "step {step}: matches that differ");
            assert_eq!(
                (a.inliers, a.sum_sq_m2, a.g, a.hessian()),
                (b.inliers, b.sum_sq_m2, b.g, b.hessian()),
                "step {step}"
            );
            skipped += before
                .iter()
                .zip(&searched)
                .filter(|(x, y)| x.others_m > 0.0 && x.at == y.at)
                .count();
        }
        // More than a third of the point-passes skip their search.
        assert!(3 * skipped > 40 * n, "{skipped} of {}", 40 * n);
    }

    /// The grid and the caller's k-d tree give bit-identical results: same
    /// matches (exact, same tie rule), same sums, so the same loop.
    #[test]
    fn grid_and_index_searches_give_identical_results() {
        let truth = Se3::exp(&Vec6::new(0.002, -0.001, 0.0015, 0.02, -0.03, 0.01));
        let target = sheet(&Se3::identity(), 0.0008);
        let source = sheet(&truth.inverse(), 0.001);
        let tree = KdTree::new(&target.points);
        let objective = super::super::point_to_plane::objective_for_tests(&target);
        for (guess, max_dist) in [
            (Se3::identity(), 0.004),
            (truth, 0.002),
            (Se3::identity(), 0.0015),
        ] {
            let config = IcpConfig {
                max_correspondence_distance_m: max_dist,
                ..Default::default()
            };
            let grid = DenseGrid::new(&target.points, max_dist).expect("grid");
            let by_grid = run_with(
                &source,
                &target,
                &Search::<KdTree>::Grid(grid),
                &guess,
                &objective,
                &config,
            );
            let by_tree = run_with(
                &source,
                &target,
                &Search::Index(&tree),
                &guess,
                &objective,
                &config,
            );
            assert_eq!(by_grid, by_tree, "max distance {max_dist}");
            assert!(
                by_grid.num_inliers > 100 && by_grid.iterations > 1,
                "{by_grid:?}"
            );
        }
    }
}
