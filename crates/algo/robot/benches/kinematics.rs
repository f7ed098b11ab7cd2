//! FK, Jacobian and IK speed: `cargo bench -p f2e_robot --bench kinematics`.

use criterion::{Criterion, criterion_group, criterion_main};
use f2e_robot::{IkConfig, RobotModel};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let m = RobotModel::Ned;
    let q = [0.3, -0.2, 0.4, 0.5, -0.6, 0.7];
    c.bench_function("Ned base_from_tool", |b| {
        b.iter(|| m.base_from_tool(black_box(&q)))
    });
    c.bench_function("Ned jacobian", |b| b.iter(|| m.jacobian(black_box(&q))));
    let target = m.base_from_tool(&q);
    let seed = [0.4, -0.1, 0.3, 0.6, -0.5, 0.6];
    let config = IkConfig::default();
    c.bench_function("Ned IK from a 0.1 rad seed", |b| {
        b.iter(|| m.inverse_kinematics(black_box(&target), &seed, &config))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
