//! Hand-eye accuracy vs registration noise, and IK success from perturbed seeds.
//!
//! `cargo run -p f2e_robot --release --example hand_eye_accuracy`

use f2e_geom::{Se3, So3, Vec3, Vec6};
use f2e_robot::{IkConfig, RobotModel, hand_eye_ax_xb};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn main() {
    let x = Se3::new(So3::from_rpy(1.2, -0.4, 2.0), Vec3::new(0.03, -0.05, 0.08));
    println!(
        "hand-eye (A X = X B), motions between random Ned poses near home (±0.4 rad), 20 seeds each"
    );
    println!("camera-motion noise per axis; joints behind A with encoder noise 0 or 1e-3 rad");
    println!(
        "noise_rot_deg noise_trans_mm joint_noise_rad motions | rot_err_deg mean/max | trans_err_mm mean/max"
    );
    for &(sigma_deg, sigma_mm, joint_noise) in &[
        (0.0f64, 0.0f64, 0.0f64),
        (0.02, 0.1, 0.0),
        (0.05, 0.2, 0.0),
        (0.1, 0.5, 0.0),
        (0.2, 1.0, 0.0),
        (0.05, 0.2, 1e-3),
        (0.1, 0.5, 1e-3),
    ] {
        for &n in &[10usize, 40, 100] {
            let (mut rs, mut ts) = (Vec::new(), Vec::new());
            for seed in 0..20 {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let motions = arm_motions(
                    &mut rng,
                    &x,
                    n,
                    sigma_deg.to_radians(),
                    sigma_mm * 1e-3,
                    joint_noise,
                );
                let result = match hand_eye_ax_xb(&motions) {
                    Ok(r) => r,
                    Err(e) => {
                        println!("  error: {e}");
                        continue;
                    }
                };
                let d = result.flange_from_camera.inverse() * x;
                rs.push(d.rotation.angle().to_degrees());
                ts.push(d.translation.norm() * 1e3);
            }
            println!(
                "{sigma_deg:>13} {sigma_mm:>14} {joint_noise:>15} {n:>7} | {:>8.4} / {:>8.4} | {:>8.4} / {:>8.4}",
                mean(&rs),
                max(&rs),
                mean(&ts),
                max(&ts)
            );
        }
    }

    println!(
        "\nIK from seeds perturbed by ±0.2 rad (uniform), targets from random in-limit joints (middle 50% of each range)"
    );
    for model in [RobotModel::Ned, RobotModel::Ned2] {
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let limits = model.joint_limits_rad();
        let (mut ok, mut iters) = (0, Vec::new());
        let trials = 500;
        for _ in 0..trials {
            let q: [f64; 6] = std::array::from_fn(|k| {
                let (lo, hi) = limits[k];
                rng.random_range(lo + 0.25 * (hi - lo)..hi - 0.25 * (hi - lo))
            });
            let seed: [f64; 6] = std::array::from_fn(|k| q[k] + rng.random_range(-0.2..0.2));
            if let Ok(r) =
                model.inverse_kinematics(&model.base_from_tool(&q), &seed, &IkConfig::default())
            {
                if r.converged {
                    ok += 1;
                }
                iters.push(r.iterations as f64);
            }
        }
        println!(
            "{model}: converged {ok}/{trials}, mean iterations {:.1}",
            mean(&iters)
        );
    }
}

/// Motions between Ned poses (random joints near home): camera motions with
/// Gaussian noise, arm motions from joints with encoder noise `joint_noise`.
fn arm_motions(
    rng: &mut ChaCha8Rng,
    x: &Se3,
    n: usize,
    sigma_rot: f64,
    sigma_trans: f64,
    joint_noise: f64,
) -> Vec<(Se3, Se3)> {
    let model = RobotModel::Ned;
    let home = RobotModel::home_rad();
    let rot = Normal::new(0.0, sigma_rot.max(1e-300)).expect("sigma");
    let trans = Normal::new(0.0, sigma_trans.max(1e-300)).expect("sigma");
    let enc = Normal::new(0.0, joint_noise.max(1e-300)).expect("sigma");
    // (true pose, pose from noisy encoder readings)
    let pose = |rng: &mut ChaCha8Rng| {
        let q = model.clamp_to_limits(&std::array::from_fn(|k| {
            home[k] + rng.random_range(-0.4..0.4)
        }));
        let q_read: [f64; 6] = std::array::from_fn(|k| q[k] + enc.sample(rng));
        (model.base_from_tool(&q), model.base_from_tool(&q_read))
    };
    (0..n)
        .map(|_| {
            let ((fi, fi_read), (fj, fj_read)) = (pose(rng), pose(rng));
            let a = fi_read.inverse() * fj_read;
            let b = x.inverse() * (fi.inverse() * fj) * *x;
            let noise = Se3::exp(&Vec6::from_fn(|k, _| {
                if k < 3 {
                    trans.sample(rng)
                } else {
                    rot.sample(rng)
                }
            }));
            (a, b * noise)
        })
        .collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}
