//! Preintegration throughput: `cargo bench -p f2e_imu --bench preintegration`.

use criterion::{Criterion, criterion_group, criterion_main};
use f2e_geom::{Se3, Vec3};
use f2e_imu::{ImuBias, ImuMeasurement, PreintegrationParams, imu_residual, preintegrate_between};
use std::hint::black_box;

fn samples() -> Vec<ImuMeasurement> {
    (0..1000)
        .map(|k| {
            let t = k as f64 * 0.01;
            ImuMeasurement::new(
                k * 10_000_000,
                Vec3::new(0.1 * t.sin(), 0.2, 9.8),
                Vec3::new(0.3 * t.cos(), -0.1, 0.2),
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let data = samples();
    let params = PreintegrationParams::z_up(9.81);
    let bias = ImuBias::zero();
    c.bench_function("preintegrate_between 100 ms of 100 Hz (10 samples)", |b| {
        b.iter(|| {
            preintegrate_between(
                black_box(&data),
                1_005_000_000,
                1_105_000_000,
                &params,
                &bias,
            )
        })
    });
    c.bench_function("preintegrate_between 5 s of 100 Hz (500 samples)", |b| {
        b.iter(|| {
            preintegrate_between(
                black_box(&data),
                1_005_000_000,
                6_005_000_000,
                &params,
                &bias,
            )
        })
    });
    let pim =
        preintegrate_between(&data, 1_005_000_000, 1_105_000_000, &params, &bias).expect("covered");
    let (pose_j, vel_j) = pim.predict(&Se3::identity(), &Vec3::zeros(), &bias);
    c.bench_function("imu_residual with Jacobians", |b| {
        b.iter(|| {
            imu_residual(
                black_box(&pim),
                &Se3::identity(),
                &Vec3::zeros(),
                &pose_j,
                &vel_j,
                &bias,
            )
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
