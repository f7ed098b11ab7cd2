//! End-to-end checks of Levenberg-Marquardt against known answers.
#![allow(clippy::unwrap_used)]

use f2e_geom::{Se3, Vec3, Vec6};
use f2e_solver::{
    BetweenSe3, LmConfig, PriorSe3, PriorVector, Problem, RobustKernel, VarId, levenberg_marquardt,
    marginal_covariances,
};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn ring(n: usize) -> Vec<Se3> {
    (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            Se3::exp(&Vec6::new(a.cos(), a.sin(), 0.2 * a.sin(), 0.1, -0.2, a))
        })
        .collect()
}

fn random_tangent(rng: &mut ChaCha8Rng, sigma: f64) -> Vec6 {
    let n = Normal::new(0.0, sigma).unwrap();
    Vec6::from_fn(|_, _| n.sample(rng))
}

fn max_pose_error(problem: &Problem, ids: &[VarId<Se3>], truth: &[Se3]) -> f64 {
    ids.iter()
        .zip(truth)
        .map(|(id, t)| (t.inverse() * *problem.value(*id).unwrap()).log().norm())
        .fold(0.0, f64::max)
}

/// Exact measurements: the truth is recovered from starts perturbed in either
/// direction, and the fixed pose does not move.
#[test]
fn recovers_exact_pose_graph_from_perturbed_starts() {
    let truth = ring(30);
    for sign in [1.0, -1.0] {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut problem = Problem::new();
        let ids: Vec<_> = truth
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let d = if i == 0 {
                    Vec6::zeros()
                } else {
                    random_tangent(&mut rng, 0.15) * sign
                };
                problem.add_variable(*t * Se3::exp(&d))
            })
            .collect();
        problem.set_constant(ids[0]);
        for i in 0..truth.len() {
            for k in [1, 2, 5] {
                let j = (i + k) % truth.len();
                problem
                    .add_factor_isotropic(
                        BetweenSe3::new(ids[i], ids[j], truth[i].inverse() * truth[j]),
                        0.01,
                        RobustKernel::None,
                    )
                    .unwrap();
            }
        }
        let before = max_pose_error(&problem, &ids, &truth);
        let report = levenberg_marquardt(&mut problem, &LmConfig::default()).unwrap();
        let after = max_pose_error(&problem, &ids, &truth);
        assert!(before > 0.1, "start must be perturbed");
        assert!(after < 1e-8, "error {after} (report {report:?})");
        assert!(report.converged && report.final_cost < 1e-12);
        assert!(report.final_cost < report.initial_cost);
        assert_eq!(report.per_kind["between_se3"].count, 90);
        assert_eq!(*problem.value(ids[0]).unwrap(), truth[0]);
    }
}

/// A small linear-Gaussian problem: the LM solution equals the closed-form
/// weighted least-squares solution computed densely with nalgebra.
#[test]
fn matches_dense_weighted_least_squares_on_vectors() {
    let mut problem = Problem::new();
    let a = problem.add_variable(Vec3::new(5.0, -3.0, 1.0));
    let b = problem.add_variable(Vec3::zeros());
    // Priors on a (two, different weights) and one on b.
    let m1 = Vec3::new(1.0, 2.0, 3.0);
    let m2 = Vec3::new(1.5, 1.0, 2.0);
    let m3 = Vec3::new(-1.0, 0.0, 4.0);
    let i1 = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 2.0, 0.5, 0.0, 0.5, 3.0]);
    let i2 = DMatrix::identity(3, 3) * 9.0;
    problem
        .add_factor(PriorVector::new(a, m1), &i1, RobustKernel::None)
        .unwrap();
    problem
        .add_factor(PriorVector::new(a, m2), &i2, RobustKernel::None)
        .unwrap();
    problem
        .add_factor_isotropic(PriorVector::new(b, m3), 0.5, RobustKernel::None)
        .unwrap();
    levenberg_marquardt(&mut problem, &LmConfig::default()).unwrap();
    let expected_a = (&i1 + &i2)
        .lu()
        .solve(
            &(&i1 * DVector::from_column_slice(m1.as_slice())
                + &i2 * DVector::from_column_slice(m2.as_slice())),
        )
        .unwrap();
    let got_a = problem.value(a).unwrap();
    for k in 0..3 {
        assert!((got_a[k] - expected_a[k]).abs() < 1e-9);
    }
    assert!((problem.value(b).unwrap() - m3).norm() < 1e-9);
    // Marginal of a is (Ω1 + Ω2)⁻¹; of b is σ² I.
    let covs = marginal_covariances(&problem, &[a.key(), b.key()]).unwrap();
    let expected = (&i1 + &i2).try_inverse().unwrap();
    assert!((&covs[0] - expected).abs().max() < 1e-12);
    assert!((&covs[1] - DMatrix::identity(3, 3) * 0.25).abs().max() < 1e-12);
}

/// Marginal of the end of a two-edge chain from a fixed anchor: with small
/// rotations the covariances of the two edges add up (first order).
#[test]
fn marginal_of_chain_adds_edge_covariances() {
    let mut problem = Problem::new();
    let x0 = problem.add_variable(Se3::identity());
    let x1 = problem.add_variable(Se3::from_translation(Vec3::new(0.1, 0.0, 0.0)));
    let x2 = problem.add_variable(Se3::from_translation(Vec3::new(0.2, 0.0, 0.0)));
    problem.set_constant(x0);
    let step = Se3::from_translation(Vec3::new(0.1, 0.0, 0.0));
    problem
        .add_factor_isotropic(BetweenSe3::new(x0, x1, step), 0.01, RobustKernel::None)
        .unwrap();
    problem
        .add_factor_isotropic(BetweenSe3::new(x1, x2, step), 0.02, RobustKernel::None)
        .unwrap();
    levenberg_marquardt(&mut problem, &LmConfig::default()).unwrap();
    let covs = marginal_covariances(&problem, &[x2.key(), x0.key()]).unwrap();
    // Rotation variance of x2: 0.01² + 0.02².
    assert!((covs[0][(5, 5)] - 5e-4).abs() < 1e-9, "{}", covs[0]);
    // y translation of x2 also gets lever-arm terms from x1's yaw: larger than the sum.
    assert!(covs[0][(1, 1)] > 5e-4);
    assert!(covs[1].norm() == 0.0);
}

/// One grossly wrong edge: with Cauchy the estimate stays near the truth,
/// without a kernel it is pulled away.
#[test]
fn robust_kernel_suppresses_an_outlier_edge() {
    let truth = ring(12);
    let solve = |kernel: RobustKernel| {
        let mut problem = Problem::new();
        let ids: Vec<_> = truth.iter().map(|t| problem.add_variable(*t)).collect();
        problem.set_constant(ids[0]);
        for i in 0..truth.len() {
            for k in [1, 2, 3] {
                let j = (i + k) % truth.len();
                let mut m = truth[i].inverse() * truth[j];
                if i == 4 && k == 2 {
                    m = m * Se3::exp(&Vec6::new(0.3, -0.2, 0.1, 0.5, 0.0, 0.3));
                }
                problem
                    .add_factor_isotropic(BetweenSe3::new(ids[i], ids[j], m), 0.01, kernel)
                    .unwrap();
            }
        }
        levenberg_marquardt(&mut problem, &LmConfig::default()).unwrap();
        max_pose_error(&problem, &ids, &truth)
    };
    let plain = solve(RobustKernel::None);
    let robust = solve(RobustKernel::Cauchy(1.0));
    assert!(plain > 0.02, "plain {plain}");
    assert!(robust < 0.2 * plain, "robust {robust} vs plain {plain}");
}

/// Prior-anchored graph (no constant variable): the gauge is fixed by the prior.
#[test]
fn prior_fixes_the_gauge() {
    let truth = ring(8);
    let mut problem = Problem::new();
    let ids: Vec<_> = truth
        .iter()
        .map(|t| problem.add_variable(*t * Se3::exp(&Vec6::new(0.05, 0.0, -0.03, 0.02, 0.01, 0.0))))
        .collect();
    problem
        .add_factor_isotropic(PriorSe3::new(ids[0], truth[0]), 1e-4, RobustKernel::None)
        .unwrap();
    for i in 0..7 {
        problem
            .add_factor_isotropic(
                BetweenSe3::new(ids[i], ids[i + 1], truth[i].inverse() * truth[i + 1]),
                0.01,
                RobustKernel::None,
            )
            .unwrap();
    }
    let report = levenberg_marquardt(&mut problem, &LmConfig::default()).unwrap();
    assert!(max_pose_error(&problem, &ids, &truth) < 1e-8, "{report:?}");
}

/// The benchmark graph at reduced size converges and reaches the noise floor.
#[test]
fn noisy_windowed_graph_converges() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let truth: Vec<Se3> = (0..100)
        .map(|i| {
            let t = i as f64 * 0.05;
            Se3::exp(&Vec6::new(t.cos(), t.sin(), 0.1 * t, 0.0, 0.0, t))
        })
        .collect();
    let mut problem = Problem::new();
    let ids: Vec<_> = truth
        .iter()
        .map(|t| {
            let d = random_tangent(&mut rng, 0.02);
            problem.add_variable(*t * Se3::exp(&d))
        })
        .collect();
    problem.set_constant(ids[0]);
    problem.set_value(ids[0], truth[0]).unwrap();
    for i in 0..100 {
        for k in 1..=10 {
            let j = (i + k) % 100;
            let m = truth[i].inverse() * truth[j] * Se3::exp(&random_tangent(&mut rng, 1e-3));
            problem
                .add_factor_isotropic(BetweenSe3::new(ids[i], ids[j], m), 1e-3, RobustKernel::None)
                .unwrap();
        }
    }
    let report = levenberg_marquardt(&mut problem, &LmConfig::default()).unwrap();
    assert!(report.converged, "{report:?}");
    // 6000 residuals, 594 unknowns: expected ½χ² ≈ ½(6000 − 594).
    let expected = 0.5 * (6000.0 - 594.0);
    assert!(
        (report.final_cost - expected).abs() < 0.15 * expected,
        "{}",
        report.final_cost
    );
    assert!(max_pose_error(&problem, &ids, &truth) < 5e-3);
}
