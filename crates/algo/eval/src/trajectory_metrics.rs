//! Absolute and relative trajectory error, matching `evo_ape tum GT EST -a`
//! (translation part, SE(3) Umeyama alignment, no scale) and
//! `evo_rpe tum GT EST` (translation part, delta 1 frame).

use f2e_geom::alignment::umeyama_se3;
use f2e_geom::{Se3, Vec3};

/// Summary statistics of a set of errors, as evo prints them (metres).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ErrorStats {
    /// Root mean square.
    pub rmse: f64,
    /// Mean.
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// Population standard deviation.
    pub std: f64,
    /// Smallest error.
    pub min: f64,
    /// Largest error.
    pub max: f64,
    /// Number of errors.
    pub count: usize,
}

impl ErrorStats {
    /// Statistics of `errors`; all zero for an empty slice.
    pub fn from_errors(errors: &[f64]) -> Self {
        if errors.is_empty() {
            return Self::default();
        }
        let n = errors.len() as f64;
        let mean = errors.iter().sum::<f64>() / n;
        let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
        let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
        let mut sorted = errors.to_vec();
        sorted.sort_by(f64::total_cmp);
        let m = sorted.len();
        let median = if m % 2 == 1 {
            sorted[m / 2]
        } else {
            0.5 * (sorted[m / 2 - 1] + sorted[m / 2])
        };
        Self {
            rmse,
            mean,
            median,
            std,
            min: sorted[0],
            max: sorted[m - 1],
            count: m,
        }
    }
}

/// ATE and RPE of one trajectory against ground truth.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrajectoryMetrics {
    /// Absolute translation error after alignment, metres.
    pub ate_m: ErrorStats,
    /// Relative translation error between consecutive poses, metres.
    pub rpe_translation_m: ErrorStats,
    /// Relative rotation error between consecutive poses, degrees.
    pub rpe_rotation_deg: ErrorStats,
    /// Poses matched by timestamp.
    pub matched: usize,
    /// `gt_from_est` alignment used for the ATE.
    pub gt_from_est: Se3,
}

/// Pairs of indices `(i_est, i_gt)` whose stamps differ by at most
/// `max_diff_s` (evo's `associate_trajectories`, default 0.01 s): each
/// estimate takes the nearest ground-truth stamp, each stamp is used once.
pub fn associate(est: &[(f64, Se3)], gt: &[(f64, Se3)], max_diff_s: f64) -> Vec<(usize, usize)> {
    let mut gt_order: Vec<usize> = (0..gt.len()).collect();
    gt_order.sort_by(|&a, &b| gt[a].0.total_cmp(&gt[b].0));
    let stamps: Vec<f64> = gt_order.iter().map(|&i| gt[i].0).collect();
    let mut used = vec![false; gt.len()];
    let mut pairs = Vec::new();
    for (ie, (t, _)) in est.iter().enumerate() {
        let pos = stamps.partition_point(|s| *s < *t);
        let mut best: Option<(usize, f64)> = None;
        for cand in [pos.wrapping_sub(1), pos] {
            if let Some(&s) = stamps.get(cand) {
                let d = (s - t).abs();
                if d <= max_diff_s && best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((cand, d));
                }
            }
        }
        if let Some((k, _)) = best {
            let ig = gt_order[k];
            if !used[ig] {
                used[ig] = true;
                pairs.push((ie, ig));
            }
        }
    }
    pairs
}

/// Absolute trajectory error of matched poses: per-pose translation error
/// after the best rigid alignment of the estimated positions onto the true
/// ones. Returns the errors and `gt_from_est`, or `None` with fewer than three
/// matched poses or collinear positions.
pub fn ate(est: &[Se3], gt: &[Se3]) -> Option<(Vec<f64>, Se3)> {
    let p_est: Vec<Vec3> = est.iter().map(|t| t.translation).collect();
    let p_gt: Vec<Vec3> = gt.iter().map(|t| t.translation).collect();
    let gt_from_est = umeyama_se3(&p_gt, &p_est)?;
    let errors = p_est
        .iter()
        .zip(&p_gt)
        .map(|(pe, pg)| (gt_from_est * *pe - pg).norm())
        .collect();
    Some((errors, gt_from_est))
}

/// Relative pose errors between poses `delta` apart: translation (m) and
/// rotation (rad) of `(gt_i⁻¹ gt_j)⁻¹ (est_i⁻¹ est_j)`.
pub fn rpe(est: &[Se3], gt: &[Se3], delta: usize) -> (Vec<f64>, Vec<f64>) {
    let mut trans = Vec::new();
    let mut rot = Vec::new();
    let n = est.len().min(gt.len());
    for i in 0..n.saturating_sub(delta) {
        let j = i + delta;
        let e = (gt[i].inverse() * gt[j]).inverse() * (est[i].inverse() * est[j]);
        trans.push(e.translation.norm());
        rot.push(e.rotation.angle());
    }
    (trans, rot)
}

/// evo's default largest stamp difference when matching poses, seconds.
pub const DEFAULT_MAX_DIFF_S: f64 = 0.01;

/// Associates by timestamp ([`DEFAULT_MAX_DIFF_S`]) and computes ATE and RPE (delta 1).
pub fn evaluate_trajectory(est: &[(f64, Se3)], gt: &[(f64, Se3)]) -> Option<TrajectoryMetrics> {
    evaluate_trajectory_with(est, gt, DEFAULT_MAX_DIFF_S)
}

/// As [`evaluate_trajectory`], with a chosen largest stamp difference.
pub fn evaluate_trajectory_with(
    est: &[(f64, Se3)],
    gt: &[(f64, Se3)],
    max_diff_s: f64,
) -> Option<TrajectoryMetrics> {
    let pairs = associate(est, gt, max_diff_s);
    let e: Vec<Se3> = pairs.iter().map(|&(i, _)| est[i].1).collect();
    let g: Vec<Se3> = pairs.iter().map(|&(_, j)| gt[j].1).collect();
    let (ate_errors, gt_from_est) = ate(&e, &g)?;
    let (rt, rr) = rpe(&e, &g, 1);
    let rr_deg: Vec<f64> = rr.iter().map(|r| r.to_degrees()).collect();
    Some(TrajectoryMetrics {
        ate_m: ErrorStats::from_errors(&ate_errors),
        rpe_translation_m: ErrorStats::from_errors(&rt),
        rpe_rotation_deg: ErrorStats::from_errors(&rr_deg),
        matched: pairs.len(),
        gt_from_est,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use f2e_geom::{So3, Vec6};

    fn arc(n: usize) -> Vec<(f64, Se3)> {
        (0..n)
            .map(|i| {
                let a = i as f64 * 0.03;
                (
                    i as f64 * 0.1,
                    Se3::new(
                        So3::rot_y(a),
                        Vec3::new(0.25 * a.sin(), 0.01 * a, 0.25 * a.cos()),
                    ),
                )
            })
            .collect()
    }

    #[test]
    fn ate_is_zero_for_a_rigidly_moved_copy_and_sees_noise() {
        let gt = arc(60);
        let moved = Se3::exp(&Vec6::new(1.0, 2.0, -0.5, 0.3, 0.2, -0.1));
        let est: Vec<(f64, Se3)> = gt.iter().map(|(t, p)| (*t + 0.001, moved * *p)).collect();
        let m = evaluate_trajectory(&est, &gt).unwrap();
        assert_eq!(m.matched, 60);
        assert!(m.ate_m.rmse < 1e-9);
        assert!(m.rpe_translation_m.rmse < 1e-9);
        // A 1 mm bump on one pose shows up.
        let mut bumped = est.clone();
        bumped[30].1.translation += moved.rotation * Vec3::new(0.001, 0.0, 0.0);
        let m2 = evaluate_trajectory(&bumped, &gt).unwrap();
        assert!(m2.ate_m.max > 5e-4 && m2.ate_m.max < 1.1e-3);
        assert_relative_eq!(m2.rpe_translation_m.max, 0.001, epsilon = 1e-6);
    }

    #[test]
    fn association_respects_max_diff() {
        let gt = arc(10);
        let est: Vec<(f64, Se3)> = gt.iter().map(|(t, p)| (*t + 0.02, *p)).collect();
        assert!(associate(&est, &gt, 0.01).is_empty());
        assert_eq!(associate(&est, &gt, 0.03).len(), 10);
    }

    #[test]
    fn stats_match_hand_computation() {
        let s = ErrorStats::from_errors(&[1.0, 2.0, 3.0, 4.0]);
        assert_relative_eq!(s.mean, 2.5);
        assert_relative_eq!(s.median, 2.5);
        assert_relative_eq!(s.rmse, (30.0f64 / 4.0).sqrt());
        assert_relative_eq!(s.std, 1.25f64.sqrt());
    }
}
