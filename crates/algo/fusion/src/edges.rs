//! Registration edges: which pairs to register (consecutive frames, all pairs
//! inside each group of the paper's full smoothing, loop closures), run in
//! parallel, converted to right-perturbation information for the graph.

use crate::config::FusionConfig;
use f2e_geom::{Mat6, Se3};
use f2e_register::{
    PreparedCloud, RegistrationConfig, register_pair, register_pair_from_close_guess,
};
use rayon::prelude::*;

/// Why an edge was added.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EdgeKind {
    /// Frames `i` and `i + 1`.
    Consecutive,
    /// Two frames of the same group (full smoothing).
    Group,
    /// Non-adjacent frames that see the same part of the ear.
    LoopClosure,
}

/// One registration result as a graph edge.
#[derive(Clone, Debug, PartialEq)]
pub struct RegistrationEdge {
    /// Index of frame `i` (the target).
    pub i: usize,
    /// Index of frame `j` (the source).
    pub j: usize,
    /// Why it exists.
    pub kind: EdgeKind,
    /// The measured `camera_i_from_camera_j`.
    pub camera_i_from_camera_j: Se3,
    /// Information of the right-perturbation residual, scaled by
    /// `1 / registration_point_sigma_m²`.
    pub information: Mat6,
    /// Registration overlap.
    pub overlap: f64,
    /// Registration inlier RMS, m.
    pub rmse_m: f64,
    /// Whether global registration produced the start.
    pub used_global: bool,
}

/// Consecutive pairs `(i, i + 1)`.
pub fn consecutive_pairs(num_frames: usize) -> Vec<(usize, usize, EdgeKind)> {
    (1..num_frames)
        .map(|j| (j - 1, j, EdgeKind::Consecutive))
        .collect()
}

/// All non-consecutive pairs inside groups of `group_size` frames.
pub fn group_pairs(num_frames: usize, group_size: usize) -> Vec<(usize, usize, EdgeKind)> {
    let mut out = Vec::new();
    let mut start = 0;
    while start < num_frames {
        let end = (start + group_size).min(num_frames);
        for i in start..end {
            for j in i + 2..end {
                out.push((i, j, EdgeKind::Group));
            }
        }
        start = end;
    }
    out
}

/// Pairs across each boundary between consecutive groups of `group_size`
/// frames: every frame within `reach` frames before a boundary with every
/// frame within `reach` after it, less the consecutive pair. Without them a
/// group's end is held to the next group by that single edge. `reach` is at
/// most `group_size` (so a pair crosses one boundary only).
pub fn group_link_pairs(
    num_frames: usize,
    group_size: usize,
    reach: usize,
) -> Vec<(usize, usize, EdgeKind)> {
    let g = group_size.max(1);
    let reach = reach.min(g);
    let mut out = Vec::new();
    for boundary in (g..num_frames).step_by(g) {
        for i in boundary - reach..boundary {
            for j in (boundary..(boundary + reach).min(num_frames)).filter(|&j| j > i + 1) {
                out.push((i, j, EdgeKind::Group));
            }
        }
    }
    out
}

/// Loop-closure candidates from a trajectory estimate: far apart in time, close
/// in space and viewing direction; at most `loop_max_per_frame` per frame, the
/// closest first.
pub fn loop_closure_pairs(
    world_from_camera: &[Se3],
    config: &FusionConfig,
) -> Vec<(usize, usize, EdgeKind)> {
    let cos_max = config.loop_max_angle_deg.to_radians().cos();
    let mut count = vec![0usize; world_from_camera.len()];
    let mut out = Vec::new();
    for i in 0..world_from_camera.len() {
        let mut candidates: Vec<(f64, usize)> = Vec::new();
        for j in i + config.loop_min_frame_gap.max(2)..world_from_camera.len() {
            let (a, b) = (&world_from_camera[i], &world_from_camera[j]);
            let d = (a.translation - b.translation).norm();
            let za = a.rotation * f2e_geom::Vec3::z();
            let zb = b.rotation * f2e_geom::Vec3::z();
            if d < config.loop_max_distance_m && za.dot(&zb) > cos_max {
                candidates.push((d, j));
            }
        }
        candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
        for (_, j) in candidates {
            if count[i] >= config.loop_max_per_frame {
                break;
            }
            if count[j] >= config.loop_max_per_frame {
                continue;
            }
            count[i] += 1;
            count[j] += 1;
            out.push((i, j, EdgeKind::LoopClosure));
        }
    }
    out
}

/// Registers the pairs in parallel from guesses `camera_i_from_camera_j`
/// (`None`: global registration; a group pair's guess is taken as close
/// when `config.close_group_guesses`). Failed or low-overlap pairs are
/// dropped; the second value counts them.
pub fn register_pairs(
    clouds: &[PreparedCloud],
    pairs: &[(usize, usize, EdgeKind)],
    guess: impl Fn(usize, usize) -> Option<Se3> + Sync,
    registration: &RegistrationConfig,
    config: &FusionConfig,
) -> Result<(Vec<RegistrationEdge>, usize), f2e_register::RegisterError> {
    let results: Vec<Option<RegistrationEdge>> = pairs
        .par_iter()
        .map(
            |&(i, j, kind)| -> Result<Option<RegistrationEdge>, f2e_register::RegisterError> {
                let g = guess(i, j);
                let r = match (&g, kind) {
                    (Some(g), EdgeKind::Group) if config.close_group_guesses => {
                        register_pair_from_close_guess(&clouds[j], &clouds[i], g, registration)?
                    }
                    _ => register_pair(&clouds[j], &clouds[i], g.as_ref(), registration)?,
                };
                if !r.converged || r.overlap < config.min_overlap {
                    return Ok(None);
                }
                Ok(Some(RegistrationEdge {
                    i,
                    j,
                    kind,
                    camera_i_from_camera_j: r.target_from_source,
                    information: right_information(&r.target_from_source, &r.information)
                        / config.registration_point_sigma_m.powi(2),
                    overlap: r.overlap,
                    rmse_m: r.rmse_m,
                    used_global: r.used_global,
                }))
            },
        )
        .collect::<Result<_, _>>()?;
    let dropped = results.iter().filter(|r| r.is_none()).count();
    Ok((results.into_iter().flatten().collect(), dropped))
}

/// Converts information of a LEFT perturbation `T = exp(δ) T̂` into that of the
/// RIGHT perturbation `T = T̂ exp(ε)` (`δ = Ad_T ε`): `Ω_R = Ad_Tᵀ Ω_L Ad_T`.
pub fn right_information(target_from_source: &Se3, left_information: &Mat6) -> Mat6 {
    let ad = target_from_source.adjoint();
    let m = ad.transpose() * left_information * ad;
    (m + m.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use f2e_geom::Vec6;

    #[test]
    fn groups_cover_all_pairs_once() {
        let g = group_pairs(12, 5);
        // Groups {0..5}, {5..10}, {10, 11}: C(5,2) − 4 twice, 0 for the last.
        assert_eq!(g.len(), 12);
        assert!(g.iter().all(|&(i, j, _)| j > i + 1 && i / 5 == j / 5));
        assert_eq!(consecutive_pairs(12).len(), 11);
    }

    #[test]
    fn group_links_cross_each_boundary_once() {
        // Boundaries at 5 and 10: (3, 5), (3, 6), (4, 6), then (8, 10), (8, 11), (9, 11).
        let links = group_link_pairs(12, 5, 2);
        let ij: Vec<(usize, usize)> = links.iter().map(|&(i, j, _)| (i, j)).collect();
        assert_eq!(ij, vec![(3, 5), (3, 6), (4, 6), (8, 10), (8, 11), (9, 11)]);
        // None is consecutive or inside a group, so none repeats another edge.
        assert!(links.iter().all(|&(i, j, _)| j > i + 1 && i / 5 != j / 5));
        assert!(group_link_pairs(12, 5, 0).is_empty());
        // A reach beyond the group is clamped: no pair crosses two boundaries.
        let wide = group_link_pairs(20, 3, 9);
        assert!(wide.iter().all(|&(i, j, _)| j / 3 == i / 3 + 1));
        let mut unique: Vec<(usize, usize)> = wide.iter().map(|&(i, j, _)| (i, j)).collect();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), wide.len());
    }

    #[test]
    fn right_information_matches_perturbation_mapping() {
        // Covariance of δ (left) maps to Ad⁻¹ Σ Ad⁻ᵀ for ε (right).
        let t = Se3::exp(&Vec6::new(0.1, -0.2, 0.3, 0.3, 0.2, -0.1));
        let l = Mat6::from_diagonal(&Vec6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0));
        let r = right_information(&t, &l);
        let ad_inv = t.inverse().adjoint();
        let cov_r = ad_inv * l.try_inverse().unwrap() * ad_inv.transpose();
        assert!((r.try_inverse().unwrap() - cov_r).abs().max() < 1e-9);
        // And directly: exp(δ) T = T exp(Ad_T⁻¹ δ).
        let d = Vec6::new(1e-3, 2e-3, -1e-3, 2e-3, 1e-3, 3e-3);
        let eps = (t.inverse() * Se3::exp(&d) * t).log();
        assert!((eps - ad_inv * d).norm() < 1e-12);
    }

    #[test]
    fn loop_closures_need_time_gap_and_proximity() {
        let poses: Vec<Se3> = (0..30)
            .map(|k| {
                // Goes out and comes back: frame k and 29 − k coincide.
                let x = 0.01 * (15.0 - (k as f64 - 14.5).abs());
                Se3::from_translation(f2e_geom::Vec3::new(x, 0.0, 0.0))
            })
            .collect();
        let pairs = loop_closure_pairs(&poses, &FusionConfig::default());
        assert!(!pairs.is_empty());
        for (i, j, _) in pairs {
            assert!(j - i >= 10);
            assert!((poses[i].translation - poses[j].translation).norm() < 0.015);
        }
    }
}
