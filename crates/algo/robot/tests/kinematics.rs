//! Forward kinematics against the domain-facts §3 test vectors, the Jacobian
//! against numeric differences, IK round trips.

use f2e_geom::testing::assert_jacobian_numeric;
use f2e_geom::{Se3, Vec3, Vec6};
use f2e_robot::{IkConfig, Link, RobotModel};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const TEST_Q: [f64; 6] = [0.3, -0.2, 0.4, 0.5, -0.6, 0.7];

fn assert_pose(pose: &Se3, xyz: [f64; 3], rpy: Option<[f64; 3]>, what: &str) {
    for k in 0..3 {
        assert!(
            (pose.translation[k] - xyz[k]).abs() < 1e-6,
            "{what}: xyz {:?} vs {xyz:?}",
            pose.translation
        );
    }
    if let Some(rpy) = rpy {
        let (r, p, y) = pose.rotation.to_rpy();
        for (got, want) in [r, p, y].iter().zip(rpy) {
            assert!(
                (got - want).abs() < 1e-6,
                "{what}: rpy ({r}, {p}, {y}) vs {rpy:?}"
            );
        }
    }
}

#[test]
fn ned_fk_matches_domain_facts_vectors() {
    let m = RobotModel::Ned;
    let zero = [0.0; 6];
    let home = RobotModel::home_rad();
    assert_pose(
        &m.base_from_tool(&zero),
        [0.2882, 0.0, 0.43425],
        Some([0.0; 3]),
        "Ned q=0 tool",
    );
    assert_pose(
        &m.base_from_link(&zero, Link::Hand),
        [0.2667, 0.0, 0.43425],
        None,
        "Ned q=0 hand",
    );
    assert_pose(
        &m.base_from_tool(&home),
        [0.135129, 0.0, 0.213478],
        Some([0.0, 0.75, 0.0]),
        "Ned home",
    );
    assert_pose(
        &m.base_from_link(&home, Link::Hand),
        [0.119398, 0.0, 0.228133],
        None,
        "Ned home hand",
    );
    assert_pose(
        &m.base_from_tool(&TEST_Q),
        [0.304158, 0.101930, 0.458601],
        Some([1.219267, 0.327497, 0.589945]),
        "Ned test q",
    );
}

#[test]
fn ned2_fk_matches_domain_facts_vectors() {
    let m = RobotModel::Ned2;
    let zero = [0.0; 6];
    assert_pose(
        &m.base_from_tool(&zero),
        [0.2952, 0.0, 0.42905],
        Some([0.0; 3]),
        "Ned2 q=0",
    );
    assert_pose(
        &m.base_from_link(&zero, Link::Hand),
        [0.2667, 0.0, 0.42905],
        None,
        "Ned2 q=0 hand",
    );
    assert_pose(
        &m.base_from_tool(&RobotModel::home_rad()),
        [0.140251, 0.0, 0.203507],
        Some([0.0, 0.75, 0.0]),
        "Ned2 home",
    );
    assert_pose(
        &m.base_from_tool(&TEST_Q),
        [0.309665, 0.105617, 0.451149],
        Some([1.219267, 0.327497, 0.589945]),
        "Ned2 test q",
    );
}

#[test]
fn home_quaternion_matches_domain_facts() {
    let q = RobotModel::Ned
        .base_from_tool(&RobotModel::home_rad())
        .rotation
        .to_xyzw();
    let want = [0.0, 0.366273, 0.0, 0.930508];
    let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
    for k in 0..4 {
        assert!((sign * q[k] - want[k]).abs() < 1e-6, "{q:?}");
    }
}

#[test]
fn links_chain_to_the_tool() {
    for m in [RobotModel::Ned, RobotModel::Ned2] {
        let base_from_hand = m.base_from_link(&TEST_Q, Link::Hand);
        let tool = base_from_hand * m.hand_from_tool();
        let diff = (tool.inverse() * m.base_from_tool(&TEST_Q)).log().norm();
        assert!(diff < 1e-12);
        assert_eq!(m.base_from_link(&TEST_Q, Link::Base), Se3::identity());
    }
}

#[test]
fn jacobian_matches_numeric() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for m in [RobotModel::Ned, RobotModel::Ned2] {
        for _ in 0..10 {
            let q: [f64; 6] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            let base_from_tool = m.base_from_tool(&q);
            let f = |dq: &DVector<f64>| {
                let qq: [f64; 6] = std::array::from_fn(|k| q[k] + dq[k]);
                let delta: Vec6 = (base_from_tool.inverse() * m.base_from_tool(&qq)).log();
                DVector::from_column_slice(delta.as_slice())
            };
            let analytic = DMatrix::from_column_slice(6, 6, m.jacobian(&q).as_slice());
            assert_jacobian_numeric(f, &DVector::zeros(6), &analytic, 1e-6);
        }
    }
}

#[test]
fn jacobian_check_can_fail() {
    // The numeric check must notice a wrong column (here joint order swapped).
    let m = RobotModel::Ned;
    let q = TEST_Q;
    let mut jac = m.jacobian(&q);
    jac.swap_columns(0, 1);
    let base_from_tool = m.base_from_tool(&q);
    let result = std::panic::catch_unwind(|| {
        let f = |dq: &DVector<f64>| {
            let qq: [f64; 6] = std::array::from_fn(|k| q[k] + dq[k]);
            DVector::from_column_slice(
                (base_from_tool.inverse() * m.base_from_tool(&qq))
                    .log()
                    .as_slice(),
            )
        };
        let analytic = DMatrix::from_column_slice(6, 6, jac.as_slice());
        assert_jacobian_numeric(f, &DVector::zeros(6), &analytic, 1e-6);
    });
    assert!(result.is_err());
}

#[test]
fn limits_and_home() {
    for m in [RobotModel::Ned, RobotModel::Ned2] {
        assert!(m.within_limits(&RobotModel::home_rad()));
        assert!(m.within_limits(&[0.0; 6]));
        let limits = m.joint_limits_rad();
        let mut q = [0.0; 6];
        q[1] = limits[1].1 + 1e-3;
        assert!(!m.within_limits(&q));
        q[1] = f64::NAN;
        assert!(!m.within_limits(&q));
        assert!(
            (limits[0].1 - if m == RobotModel::Ned { 170f64 } else { 171.88 }.to_radians()).abs()
                < 1e-12
        );
    }
}

#[test]
fn ik_round_trips_from_perturbed_seeds() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let config = IkConfig::default();
    for m in [RobotModel::Ned, RobotModel::Ned2] {
        let limits = m.joint_limits_rad();
        let mut converged = 0;
        let trials = 40;
        for _ in 0..trials {
            // A reachable target away from the limits, and a seed 0.2 rad off.
            let q_true: [f64; 6] = std::array::from_fn(|k| {
                let (lo, hi) = limits[k];
                let margin = 0.25 * (hi - lo);
                rng.random_range(lo + margin..hi - margin)
            });
            let target = m.base_from_tool(&q_true);
            let seed: [f64; 6] = std::array::from_fn(|k| q_true[k] + rng.random_range(-0.2..0.2));
            let result = m
                .inverse_kinematics(&target, &seed, &config)
                .expect("valid input");
            assert!(
                m.within_limits(&result.q),
                "IK left the limits: {:?}",
                result.q
            );
            if result.converged {
                converged += 1;
                let reached = m.base_from_tool(&result.q);
                assert!((reached.translation - target.translation).norm() < 1e-6);
                assert!((reached.rotation.inverse() * target.rotation).angle() < 1e-6);
            }
        }
        assert!(
            converged >= trials - 2,
            "{m:?}: only {converged}/{trials} converged"
        );
    }
}

#[test]
fn ik_respects_limits_for_unreachable_targets() {
    let m = RobotModel::Ned;
    // Far out of reach.
    let target = Se3::from_translation(Vec3::new(2.0, 0.0, 0.3));
    let result = m
        .inverse_kinematics(&target, &RobotModel::home_rad(), &IkConfig::default())
        .expect("valid input");
    assert!(!result.converged);
    assert!(m.within_limits(&result.q));
    assert!(result.position_error_m > 1.0);
}

#[test]
fn ik_rejects_non_finite_input() {
    let m = RobotModel::Ned2;
    let mut target = Se3::identity();
    target.translation.x = f64::NAN;
    assert!(
        m.inverse_kinematics(&target, &[0.0; 6], &IkConfig::default())
            .is_err()
    );
    let mut seed = [0.0; 6];
    seed[3] = f64::INFINITY;
    assert!(
        m.inverse_kinematics(&Se3::identity(), &seed, &IkConfig::default())
            .is_err()
    );
}

#[test]
fn model_names_round_trip() {
    for m in [RobotModel::Ned, RobotModel::Ned2] {
        assert_eq!(RobotModel::from_name(m.name()), Some(m));
        let json = serde_json::to_string(&m).expect("serialises");
        assert_eq!(json, format!("\"{}\"", m.name()));
        assert_eq!(
            serde_json::from_str::<RobotModel>(&json).expect("parses"),
            m
        );
    }
    assert_eq!(
        "NED2".parse::<RobotModel>().expect("parses"),
        RobotModel::Ned2
    );
    assert_eq!(RobotModel::from_name("niryo_ned"), Some(RobotModel::Ned));
    assert!("ur5".parse::<RobotModel>().is_err());
}
