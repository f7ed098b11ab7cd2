//! Hand-eye calibration recovers a known `flange_from_camera` from synthetic
//! motions, and errors on degenerate motions.

use f2e_geom::{Se3, So3, Vec3, Vec6};
use f2e_robot::{RobotError, hand_eye_ax_xb};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn known_flange_from_camera() -> Se3 {
    Se3::new(So3::from_rpy(1.2, -0.4, 2.0), Vec3::new(0.03, -0.05, 0.08))
}

fn random_pose(rng: &mut ChaCha8Rng, rot_rad: f64, trans_m: f64) -> Se3 {
    let xi = Vec6::from_fn(|k, _| {
        let s = if k < 3 { trans_m } else { rot_rad };
        rng.random_range(-s..s)
    });
    Se3::exp(&xi)
}

/// Motions between random flange poses; camera motions get Gaussian noise
/// (`sigma_rot_rad` per axis, right-multiplied; `sigma_trans_m` per axis).
fn motions(n: usize, sigma_rot_rad: f64, sigma_trans_m: f64, seed: u64) -> Vec<(Se3, Se3)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x = known_flange_from_camera();
    let rot_noise = Normal::new(0.0, sigma_rot_rad.max(1e-300)).expect("sigma");
    let trans_noise = Normal::new(0.0, sigma_trans_m.max(1e-300)).expect("sigma");
    (0..n)
        .map(|_| {
            let a = random_pose(&mut rng, 0.6, 0.1);
            let b = x.inverse() * a * x;
            let noise = Se3::exp(&Vec6::from_fn(|k, _| {
                if k < 3 {
                    trans_noise.sample(&mut rng)
                } else {
                    rot_noise.sample(&mut rng)
                }
            }));
            (a, b * noise)
        })
        .collect()
}

fn errors(estimate: &Se3) -> (f64, f64) {
    let d = estimate.inverse() * known_flange_from_camera();
    (d.rotation.angle(), d.translation.norm())
}

#[test]
fn recovers_exact_x_without_noise() {
    let result = hand_eye_ax_xb(&motions(5, 0.0, 0.0, 1)).expect("well posed");
    let (rot, trans) = errors(&result.flange_from_camera);
    assert!(rot < 1e-10 && trans < 1e-10, "{rot} {trans}");
    assert!(result.rotation_rms_rad < 1e-10 && result.translation_rms_m < 1e-10);
}

#[test]
fn meets_target_with_realistic_noise() {
    // Registration noise of 0.05° and 0.2 mm per motion, 40 motions:
    // target 0.2° and 0.5 mm.
    for seed in 0..5 {
        let result =
            hand_eye_ax_xb(&motions(40, 0.05f64.to_radians(), 2e-4, seed)).expect("well posed");
        let (rot, trans) = errors(&result.flange_from_camera);
        assert!(
            rot.to_degrees() < 0.2,
            "seed {seed}: rotation error {}°",
            rot.to_degrees()
        );
        assert!(trans < 5e-4, "seed {seed}: translation error {trans} m");
    }
}

#[test]
fn errors_on_parallel_axes() {
    let x = known_flange_from_camera();
    let axis = Vec3::new(0.3, -0.2, 0.9);
    let m: Vec<(Se3, Se3)> = [0.2, 0.5, -0.4, 0.8]
        .iter()
        .map(|&angle| {
            let a = Se3::new(
                So3::from_axis_angle(&axis, angle),
                Vec3::new(angle * 0.1, 0.02, 0.0),
            );
            (a, x.inverse() * a * x)
        })
        .collect();
    assert!(matches!(hand_eye_ax_xb(&m), Err(RobotError::Degenerate(_))));
}

#[test]
fn errors_on_too_few_or_pure_translations() {
    let m = motions(1, 0.0, 0.0, 3);
    assert!(matches!(hand_eye_ax_xb(&m), Err(RobotError::TooFew { .. })));
    let pure: Vec<(Se3, Se3)> = (0..5)
        .map(|k| {
            let a = Se3::from_translation(Vec3::new(k as f64 * 0.01, 0.0, 0.0));
            (a, a)
        })
        .collect();
    assert!(matches!(
        hand_eye_ax_xb(&pure),
        Err(RobotError::TooFew { .. })
    ));
    let mut bad = motions(5, 0.0, 0.0, 4);
    bad[2].1.translation.y = f64::NAN;
    assert!(matches!(
        hand_eye_ax_xb(&bad),
        Err(RobotError::NonFinite(_))
    ));
}

#[test]
fn meets_target_with_arm_encoder_noise() {
    // Motions between random Ned poses; the arm side from joints with 1e-3 rad
    // encoder noise, the camera side with 0.05° / 0.2 mm registration noise.
    use f2e_robot::RobotModel;
    let model = RobotModel::Ned;
    let x = known_flange_from_camera();
    let home = RobotModel::home_rad();
    for seed in 0..5 {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
        let enc = Normal::new(0.0, 1e-3).expect("sigma");
        let rot = Normal::new(0.0, 0.05f64.to_radians()).expect("sigma");
        let trans = Normal::new(0.0, 2e-4).expect("sigma");
        let pose = |rng: &mut ChaCha8Rng| {
            let q = model.clamp_to_limits(&std::array::from_fn(|k| {
                home[k] + rng.random_range(-0.4..0.4)
            }));
            let q_read: [f64; 6] = std::array::from_fn(|k| q[k] + enc.sample(rng));
            (model.base_from_tool(&q), model.base_from_tool(&q_read))
        };
        let motions: Vec<(Se3, Se3)> = (0..100)
            .map(|_| {
                let ((fi, fi_read), (fj, fj_read)) = (pose(&mut rng), pose(&mut rng));
                let noise = Se3::exp(&Vec6::from_fn(|k, _| {
                    if k < 3 {
                        trans.sample(&mut rng)
                    } else {
                        rot.sample(&mut rng)
                    }
                }));
                (
                    fi_read.inverse() * fj_read,
                    x.inverse() * fi.inverse() * fj * x * noise,
                )
            })
            .collect();
        let result = hand_eye_ax_xb(&motions).expect("well posed");
        let (r, t) = errors(&result.flange_from_camera);
        assert!(
            r.to_degrees() < 0.2 && t < 5e-4,
            "seed {seed}: {}° {} mm",
            r.to_degrees(),
            t * 1e3
        );
    }
}
