//! The scale target: a 1,000-pose graph with 20,000 relative-pose edges (each pose
//! linked to its 20 successors, as in grouped full smoothing with overlapping
//! windows), noisy measurements, started from a drifted odometry chain.

use criterion::{Criterion, criterion_group, criterion_main};
use f2e_geom::{Se3, Vec6};
use f2e_solver::{BetweenSe3, LmConfig, Problem, RobustKernel, levenberg_marquardt};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn build(num_poses: usize, window: usize, seed: u64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 1e-3).unwrap_or_else(|_| unreachable!());
    let mut sample = |s: f64| Vec6::from_fn(|_, _| noise.sample(&mut rng) * s);
    let truth: Vec<Se3> = (0..num_poses)
        .map(|i| {
            let t = i as f64 * 0.01;
            Se3::exp(&Vec6::new(t.cos(), t.sin(), 0.1 * t, 0.0, 0.0, t))
        })
        .collect();
    let mut problem = Problem::new();
    let mut ids = Vec::new();
    let mut drifted = truth[0];
    for i in 0..num_poses {
        if i > 0 {
            drifted = drifted * (truth[i - 1].inverse() * truth[i]) * Se3::exp(&sample(3.0));
        }
        ids.push(problem.add_variable(drifted));
    }
    problem.set_constant(ids[0]);
    for i in 0..num_poses {
        for k in 1..=window {
            let j = (i + k) % num_poses;
            let measured = truth[i].inverse() * truth[j] * Se3::exp(&sample(1.0));
            problem
                .add_factor_isotropic(
                    BetweenSe3::new(ids[i], ids[j], measured),
                    1e-3,
                    RobustKernel::Huber(3.0),
                )
                .unwrap_or_else(|e| panic!("{e}"));
        }
    }
    problem
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("pose_graph");
    group.sample_size(10);
    group.bench_function("1000_poses_20000_edges", |b| {
        b.iter_batched(
            || build(1000, 20, 7),
            |mut problem| {
                let report = levenberg_marquardt(&mut problem, &LmConfig::default())
                    .unwrap_or_else(|e| panic!("{e}"));
                assert!(report.final_cost < report.initial_cost);
                report
            },
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
