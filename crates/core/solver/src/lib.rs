//! Sparse non-linear least squares on manifolds, written for the fit2ear pose graph.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`variable`] | the [`Variable`] trait (`retract` = RIGHT perturbation for SE(3), additive for vectors) and typed [`VarId`] handles |
//! | [`values`] | [`Values`]: the current estimate of every variable |
//! | [`factor`] | the [`Factor`] trait: a residual with analytic Jacobians |
//! | [`factors`] | stock factors: [`BetweenSe3`], [`PriorSe3`], [`PriorVector`] |
//! | [`kernel`] | robust kernels ([`RobustKernel`]: Huber, Cauchy, Geman-McClure) |
//! | [`problem`] | [`Problem`]: variables, constants (gauge), factors with information and kernel |
//! | [`sparse`] | the block-sparse normal equations on a faer sparse Cholesky, symbolic analysis reused |
//! | [`lm`] | [`levenberg_marquardt`], its [`LmConfig`] and [`SolveReport`] |
//! | [`marginals`] | [`marginal_covariances`] of selected variables |
//! | [`testing`] | [`testing::assert_factor_jacobians`]: numeric check for every factor |
//! | [`error`] | [`SolverError`] |
//!
//! Manifold convention (fixed for the workspace): an SE(3) variable is updated as
//! `x ⊞ δ = x * Se3::exp(δ)` with `δ = [rho; phi]`; every Jacobian is w.r.t. that `δ`.
//!
//! ```
//! use f2e_geom::{Se3, Vec6};
//! use f2e_solver::{BetweenSe3, LmConfig, Problem, RobustKernel, levenberg_marquardt};
//! let mut problem = Problem::new();
//! let a = problem.add_variable(Se3::identity());
//! let b = problem.add_variable(Se3::exp(&Vec6::new(0.1, 0.0, 0.0, 0.0, 0.2, 0.0)));
//! problem.set_constant(a);
//! let measured = Se3::exp(&Vec6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0));
//! problem
//!     .add_factor_isotropic(BetweenSe3::new(a, b, measured), 0.01, RobustKernel::None)
//!     .unwrap();
//! let report = levenberg_marquardt(&mut problem, &LmConfig::default()).unwrap();
//! assert!(report.final_cost < 1e-12);
//! ```
#![deny(missing_docs)]

pub mod error;
pub mod factor;
pub mod factors;
pub mod kernel;
pub mod lm;
pub mod marginals;
pub mod problem;
pub mod sparse;
pub mod testing;
pub mod values;
pub mod variable;

pub use error::SolverError;
pub use factor::{Factor, Linearization};
pub use factors::{BetweenSe3, PriorSe3, PriorVector};
pub use kernel::RobustKernel;
pub use lm::{FactorKindStats, LmConfig, SolveReport, TerminationReason, levenberg_marquardt};
pub use marginals::marginal_covariances;
pub use problem::{FactorId, Problem};
pub use values::Values;
pub use variable::{VarId, VarKey, Variable};
