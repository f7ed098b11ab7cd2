//! The pose graph alone, on synthetic registration edges: it reaches the noise
//! floor, and replacing 10 % of the edges with wrong ones barely changes the
//! result (robust kernel + outlier rejection).
#![allow(clippy::unwrap_used)]

use f2e_fusion::edges::{consecutive_pairs, group_pairs};
use f2e_fusion::{Calibration, EdgeKind, FusionConfig, GraphSetup, RegistrationEdge, solve_graph};
use f2e_geom::{Mat6, Se3, Vec6};

/// A small deterministic generator (no rand dev-dependency needed).
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
    fn tangent(&mut self, t: f64, r: f64) -> Vec6 {
        Vec6::new(
            self.normal() * t,
            self.normal() * t,
            self.normal() * t,
            self.normal() * r,
            self.normal() * r,
            self.normal() * r,
        )
    }
}

fn truth(n: usize) -> Vec<Se3> {
    (0..n)
        .map(|k| {
            let a = k as f64 / n as f64 * 2.2;
            Se3::exp(&Vec6::new(
                0.23 * a.sin(),
                0.02 * a,
                0.23 * (1.0 - a.cos()),
                0.05,
                -a,
                0.02,
            ))
        })
        .collect()
}

fn edges(truth: &[Se3], rng: &mut Lcg, sigma_t: f64, sigma_r: f64) -> Vec<RegistrationEdge> {
    let n = truth.len();
    let mut pairs = consecutive_pairs(n);
    pairs.extend(group_pairs(n, 5));
    let info = Mat6::from_diagonal(&Vec6::new(
        1.0 / sigma_t.powi(2),
        1.0 / sigma_t.powi(2),
        1.0 / sigma_t.powi(2),
        1.0 / sigma_r.powi(2),
        1.0 / sigma_r.powi(2),
        1.0 / sigma_r.powi(2),
    ));
    pairs
        .into_iter()
        .map(|(i, j, kind)| RegistrationEdge {
            i,
            j,
            kind,
            camera_i_from_camera_j: truth[i].inverse()
                * truth[j]
                * Se3::exp(&rng.tangent(sigma_t, sigma_r)),
            information: info,
            overlap: 0.9,
            rmse_m: 1e-3,
            used_global: false,
        })
        .collect()
}

fn ate(est: &[Se3], gt: &[Se3]) -> f64 {
    let (e, _) = f2e_eval::ate(est, gt).unwrap();
    (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
}

fn setup(truth: &[Se3], chain: Vec<Se3>) -> GraphSetup {
    GraphSetup {
        frame_timestamps_ns: (0..truth.len() as i64).map(|k| k * 100_000_000).collect(),
        initial_world_from_camera: chain,
        imu: None,
        robot: None,
        calibration: Calibration::default(),
    }
}

fn chain_from(edges: &[RegistrationEdge], n: usize) -> Vec<Se3> {
    let mut out = vec![Se3::identity(); n];
    for e in edges.iter().filter(|e| e.kind == EdgeKind::Consecutive) {
        out[e.j] = out[e.i] * e.camera_i_from_camera_j;
    }
    out
}

#[test]
fn ten_percent_wrong_edges_keep_ate_within_1_5x() {
    let gt = truth(100);
    let mut rng = Lcg(42);
    let clean = edges(&gt, &mut rng, 2e-4, 1e-3);
    let init = chain_from(&clean, gt.len());
    let config = FusionConfig::default();
    let clean_result = solve_graph(&setup(&gt, init.clone()), &clean, &config).unwrap();
    let clean_ate = ate(&clean_result.world_from_camera, &gt);

    // Replace every tenth non-consecutive edge with a wrong one (1-3 cm, 3-10°),
    // 10 % of all edges.
    let mut corrupted = clean.clone();
    let target = corrupted.len() / 10;
    let mut replaced = 0;
    for e in corrupted
        .iter_mut()
        .filter(|e| e.kind != EdgeKind::Consecutive)
    {
        if replaced >= target {
            break;
        }
        if rng.uniform() < 0.35 {
            let wrong = Se3::exp(&Vec6::new(
                0.01 + 0.02 * rng.uniform(),
                -0.01,
                0.005,
                (3.0 + 7.0 * rng.uniform()).to_radians(),
                0.02,
                -0.03,
            ));
            e.camera_i_from_camera_j = e.camera_i_from_camera_j * wrong;
            replaced += 1;
        }
    }
    assert_eq!(replaced, target);
    let robust = solve_graph(&setup(&gt, init), &corrupted, &config).unwrap();
    let robust_ate = ate(&robust.world_from_camera, &gt);
    eprintln!(
        "clean ATE {:.4} mm, with {replaced} wrong edges {:.4} mm, rejected {}",
        clean_ate * 1e3,
        robust_ate * 1e3,
        robust.edges.rejected_outliers
    );
    assert!(clean_ate < 1e-3);
    assert!(robust_ate < 1.5 * clean_ate, "{robust_ate} vs {clean_ate}");
    assert!(robust.edges.rejected_outliers >= replaced * 8 / 10);
}

#[test]
fn graph_beats_the_odometry_chain() {
    let gt = truth(60);
    let mut rng = Lcg(7);
    let e = edges(&gt, &mut rng, 3e-4, 2e-3);
    let init = chain_from(&e, gt.len());
    let result = solve_graph(&setup(&gt, init.clone()), &e, &FusionConfig::default()).unwrap();
    let (chain_ate, graph_ate) = (ate(&init, &gt), ate(&result.world_from_camera, &gt));
    eprintln!(
        "chain {:.4} mm, graph {:.4} mm",
        chain_ate * 1e3,
        graph_ate * 1e3
    );
    assert!(result.report.converged);
    assert!(graph_ate < 0.9 * chain_ate);
    assert_eq!(result.edges.consecutive, 59);
}
