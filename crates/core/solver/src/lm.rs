//! Levenberg-Marquardt on the sparse normal equations.
//!
//! Each iteration linearises every active factor (in parallel), whitens it
//! (`W r`, `W J`), applies its robust kernel by IRLS (`√ρ'(s)` scaling), builds
//! `H = Σ JᵀJ`, `g = Σ Jᵀr` into the fixed sparse pattern, and solves
//! `(H + λ D) δ = −g` with `D = diag(H)` (Marquardt's scaling, floored). Steps
//! are accepted when the cost drops; `λ` follows Nielsen's update.

use crate::error::SolverError;
use crate::factor::Linearization;
use crate::problem::Problem;
use crate::sparse::SparseSystem;
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::time::Instant;

/// Levenberg-Marquardt settings.
#[derive(Clone, Debug, PartialEq)]
pub struct LmConfig {
    /// Maximum number of linearisations.
    pub max_iterations: usize,
    /// Initial damping relative to the largest diagonal entry of `H`.
    pub initial_lambda: f64,
    /// Stop when the relative cost decrease of an accepted step is below this.
    pub relative_cost_tolerance: f64,
    /// Stop when the largest step component is below this (tangent units).
    pub step_tolerance: f64,
    /// Stop when the largest gradient component is below this.
    pub gradient_tolerance: f64,
    /// Smallest diagonal entry used in the damping `D` (keeps unobserved
    /// directions regular).
    pub min_diagonal: f64,
    /// Give up after this many rejected steps in a row.
    pub max_rejections: usize,
    /// Linearise factors and factorise with rayon.
    pub parallel: bool,
}

impl Default for LmConfig {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            initial_lambda: 1e-5,
            relative_cost_tolerance: 1e-8,
            step_tolerance: 1e-10,
            gradient_tolerance: 1e-12,
            min_diagonal: 1e-9,
            max_rejections: 12,
            parallel: true,
        }
    }
}

/// Why the solver stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TerminationReason {
    /// The relative cost decrease fell below the tolerance.
    CostConverged,
    /// The step fell below the tolerance.
    StepConverged,
    /// The gradient fell below the tolerance.
    GradientConverged,
    /// `max_iterations` reached.
    MaxIterations,
    /// Too many rejected steps in a row (at a minimum or badly scaled).
    TooManyRejections,
    /// There was nothing to optimise (no free variables or no factors).
    NothingToDo,
}

/// Residual statistics of one factor kind at the solution.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FactorKindStats {
    /// Active factors of this kind.
    pub count: usize,
    /// `½ Σ ρ(s)` before the solve.
    pub initial_cost: f64,
    /// `½ Σ ρ(s)` after the solve.
    pub final_cost: f64,
    /// RMS of the unwhitened residual norms after the solve.
    pub rms_residual: f64,
}

/// What happened in a solve.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveReport {
    /// Linearisations performed.
    pub iterations: usize,
    /// Steps accepted.
    pub accepted_steps: usize,
    /// `½ Σ ρ(s)` at the start.
    pub initial_cost: f64,
    /// `½ Σ ρ(s)` at the end.
    pub final_cost: f64,
    /// Whether a convergence criterion (not a limit) stopped the solver.
    pub converged: bool,
    /// Why it stopped.
    pub termination: TerminationReason,
    /// Wall time, seconds.
    pub time_s: f64,
    /// Free scalar unknowns.
    pub num_unknowns: usize,
    /// Stored non-zeros of the upper triangle of `H`.
    pub hessian_nnz: usize,
    /// Final damping.
    pub final_lambda: f64,
    /// Per factor kind, sorted by kind.
    pub per_kind: BTreeMap<&'static str, FactorKindStats>,
}

/// One whitened, re-weighted factor.
pub(crate) struct Weighted {
    blocks: Vec<usize>,
    residual: Vec<f64>,
    jacobians: Vec<DMatrix<f64>>,
}

/// `½ Σ ρ(s)` per kind and the RMS unwhitened residual, at the current values.
fn evaluate_costs(
    problem: &Problem,
) -> Result<(f64, BTreeMap<&'static str, FactorKindStats>), SolverError> {
    let per_factor: Vec<(&'static str, f64, f64)> = problem
        .factors
        .par_iter()
        .filter(|f| f.active)
        .map(|f| {
            let r = f.factor.residual(&problem.values)?;
            let s = (&f.sqrt_information * &r).norm_squared();
            Ok((
                f.factor.kind(),
                0.5 * f.kernel.evaluate(s).0,
                r.norm_squared(),
            ))
        })
        .collect::<Result<_, SolverError>>()?;
    let mut total = 0.0;
    let mut kinds: BTreeMap<&'static str, FactorKindStats> = BTreeMap::new();
    for (kind, cost, r2) in per_factor {
        total += cost;
        let k = kinds.entry(kind).or_default();
        k.count += 1;
        k.final_cost += cost;
        k.rms_residual += r2;
    }
    for k in kinds.values_mut() {
        k.rms_residual = (k.rms_residual / k.count.max(1) as f64).sqrt();
    }
    Ok((total, kinds))
}

/// Linearises every active factor, whitened and re-weighted.
pub(crate) fn linearize_all(
    problem: &Problem,
    block_of_var: &[Option<usize>],
    parallel: bool,
) -> Result<Vec<Weighted>, SolverError> {
    let one = |f: &crate::problem::FactorEntry| -> Result<Option<Weighted>, SolverError> {
        if !f.active {
            return Ok(None);
        }
        let kind = f.factor.kind();
        let Linearization {
            residual,
            jacobians,
        } = f.factor.linearize(&problem.values)?;
        let keys = f.factor.keys();
        if jacobians.len() != keys.len()
            || residual.len() != f.sqrt_information.ncols()
            || jacobians.iter().any(|j| j.nrows() != residual.len())
        {
            return Err(SolverError::BadLinearization {
                kind,
                reason: "residual or Jacobian shape does not match the factor".into(),
            });
        }
        let e = &f.sqrt_information * residual;
        if !e.iter().all(|x| x.is_finite()) {
            return Err(SolverError::BadLinearization {
                kind,
                reason: "non-finite residual".into(),
            });
        }
        let (_, w) = f.kernel.evaluate(e.norm_squared());
        let sw = w.max(0.0).sqrt();
        let mut blocks = Vec::new();
        let mut jacs = Vec::new();
        for (key, j) in keys.iter().zip(jacobians) {
            if let Some(b) = block_of_var.get(key.0).copied().flatten() {
                let wj = &f.sqrt_information * j * sw;
                if !wj.iter().all(|x| x.is_finite()) {
                    return Err(SolverError::BadLinearization {
                        kind,
                        reason: "non-finite Jacobian".into(),
                    });
                }
                blocks.push(b);
                jacs.push(wj);
            }
        }
        Ok(Some(Weighted {
            blocks,
            residual: (e * sw).as_slice().to_vec(),
            jacobians: jacs,
        }))
    };
    let out: Vec<Option<Weighted>> = if parallel {
        problem
            .factors
            .par_iter()
            .map(one)
            .collect::<Result<_, _>>()?
    } else {
        problem.factors.iter().map(one).collect::<Result<_, _>>()?
    };
    Ok(out.into_iter().flatten().collect())
}

/// Accumulates `H` and `g` into `system`.
pub(crate) fn accumulate(system: &mut SparseSystem, factors: &[Weighted]) {
    system.clear();
    for f in factors {
        let r = nalgebra::DVector::from_column_slice(&f.residual);
        for (a, ja) in f.blocks.iter().zip(&f.jacobians) {
            system.add_gradient(*a, (ja.transpose() * &r).as_slice());
            for (b, jb) in f.blocks.iter().zip(&f.jacobians) {
                if a <= b {
                    system.add_block(*a, *b, &ja.tr_mul(jb));
                }
            }
        }
    }
}

/// Applies `x ⊞ δ` to every free variable.
fn retract_all(problem: &mut Problem, system: &SparseSystem, delta: &[f64]) {
    let layout = &system.layout;
    for (i, v) in problem.values.vars.iter_mut().enumerate() {
        if let Some(b) = layout.block_of_var[i] {
            let off = layout.offsets[b];
            *v = v.retracted(&delta[off..off + layout.dims[b]]);
        }
    }
}

/// Minimises the problem in place from its current values.
pub fn levenberg_marquardt(
    problem: &mut Problem,
    config: &LmConfig,
) -> Result<SolveReport, SolverError> {
    let start = Instant::now();
    if !(config.initial_lambda > 0.0 && config.min_diagonal > 0.0) {
        return Err(SolverError::BadConfig(
            "initial_lambda and min_diagonal must be positive".into(),
        ));
    }
    if let Some(i) = problem.values.vars.iter().position(|v| !v.finite()) {
        return Err(SolverError::NonFiniteValue(i));
    }
    let (initial_cost, initial_kinds) = evaluate_costs(problem)?;
    let mut system = SparseSystem::new(problem, config.parallel)?;
    let mut report = SolveReport {
        iterations: 0,
        accepted_steps: 0,
        initial_cost,
        final_cost: initial_cost,
        converged: false,
        termination: TerminationReason::MaxIterations,
        time_s: 0.0,
        num_unknowns: system.layout.n,
        hessian_nnz: system.nnz(),
        final_lambda: 0.0,
        per_kind: BTreeMap::new(),
    };
    let mut cost = initial_cost;
    if system.layout.n == 0 || problem.factors.iter().all(|f| !f.active) {
        report.termination = TerminationReason::NothingToDo;
        report.converged = true;
    } else {
        let mut lambda = f64::NAN;
        let mut nu = 2.0;
        let mut rejections = 0;
        'outer: while report.iterations < config.max_iterations {
            report.iterations += 1;
            let lin = linearize_all(problem, &system.layout.block_of_var, config.parallel)?;
            accumulate(&mut system, &lin);
            let g_max = system.gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()));
            if g_max < config.gradient_tolerance {
                report.termination = TerminationReason::GradientConverged;
                report.converged = true;
                break;
            }
            let diag: Vec<f64> = system
                .diagonal()
                .iter()
                .map(|d| d.max(config.min_diagonal))
                .collect();
            if lambda.is_nan() {
                lambda = config.initial_lambda;
            }
            let rhs: Vec<f64> = system.gradient.iter().map(|g| -g).collect();
            loop {
                let damping: Vec<f64> = diag.iter().map(|d| lambda * d).collect();
                let Some(delta) = system.solve_damped(&damping, &rhs) else {
                    lambda *= nu;
                    nu *= 2.0;
                    rejections += 1;
                    if rejections > config.max_rejections {
                        report.termination = TerminationReason::TooManyRejections;
                        break 'outer;
                    }
                    continue;
                };
                let step_max = delta.iter().fold(0.0f64, |m, d| m.max(d.abs()));
                // Predicted decrease ½ δᵀ(λ D δ − g).
                let predicted: f64 = 0.5
                    * delta
                        .iter()
                        .zip(&damping)
                        .zip(&system.gradient)
                        .map(|((d, l), g)| d * (l * d - g))
                        .sum::<f64>();
                let saved = problem.values.clone();
                retract_all(problem, &system, &delta);
                let new_cost = match evaluate_costs(problem) {
                    Ok((c, _)) if c.is_finite() => c,
                    _ => f64::INFINITY,
                };
                if new_cost < cost {
                    let rho = (cost - new_cost) / predicted.max(f64::MIN_POSITIVE);
                    lambda *= (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3));
                    lambda = lambda.max(1e-12);
                    nu = 2.0;
                    rejections = 0;
                    report.accepted_steps += 1;
                    let rel = (cost - new_cost) / cost.max(f64::MIN_POSITIVE);
                    cost = new_cost;
                    tracing::debug!(
                        iteration = report.iterations,
                        cost,
                        lambda,
                        "lm step accepted"
                    );
                    if rel < config.relative_cost_tolerance {
                        report.termination = TerminationReason::CostConverged;
                        report.converged = true;
                        break 'outer;
                    }
                    if step_max < config.step_tolerance {
                        report.termination = TerminationReason::StepConverged;
                        report.converged = true;
                        break 'outer;
                    }
                    break;
                }
                problem.values = saved;
                if step_max < config.step_tolerance {
                    report.termination = TerminationReason::StepConverged;
                    report.converged = true;
                    break 'outer;
                }
                lambda *= nu;
                nu *= 2.0;
                rejections += 1;
                if rejections > config.max_rejections {
                    report.termination = TerminationReason::TooManyRejections;
                    // At a minimum to numerical precision, every step is rejected.
                    report.converged = cost < 1e-20 || (predicted.abs() < 1e-12 * cost.max(1e-300));
                    break 'outer;
                }
            }
        }
        report.final_lambda = lambda;
    }
    let (final_cost, mut kinds) = evaluate_costs(problem)?;
    for (kind, stats) in kinds.iter_mut() {
        stats.initial_cost = initial_kinds.get(kind).map_or(0.0, |k| k.final_cost);
    }
    report.final_cost = final_cost;
    report.per_kind = kinds;
    report.time_s = start.elapsed().as_secs_f64();
    Ok(report)
}
