//! The rigid alignment of an estimated trajectory that superimposes what its
//! cameras see, for comparing a reconstructed surface with the true one.
//!
//! The ATE aligns camera *positions* (as `evo_ape -a` does). A surface is
//! placed by positions and orientations together: where the estimate's
//! orientations are off by a common tilt that its positions do not show
//! (a scan around an ear constrains the look-at point far better than the
//! orbit), the position alignment misplaces a perfectly shaped ear model
//! by the tilt times the viewing distance. Here the pairs to align are
//! points around the true scene centre, as each camera sees them: the
//! centre and four points `radius_m` beside it in the image plane, carried
//! by the estimated and by the true pose.

use crate::trajectory_metrics::{DEFAULT_MAX_DIFF_S, associate};
use f2e_geom::alignment::umeyama_se3;
use f2e_geom::{Se3, Vec3};

/// `gt_from_est` that best superimposes the points around `center_in_gt`
/// (true world frame) as the matched cameras see them (poses associated by
/// timestamp as for the ATE, `world_from_camera`). `None` with fewer than
/// two matched poses that see the centre in front of them.
pub fn scene_alignment(
    est: &[(f64, Se3)],
    gt: &[(f64, Se3)],
    center_in_gt: &Vec3,
    radius_m: f64,
) -> Option<Se3> {
    let (mut p_est, mut p_gt) = (Vec::new(), Vec::new());
    for (ie, ig) in associate(est, gt, DEFAULT_MAX_DIFF_S) {
        let (e, g) = (&est[ie].1, &gt[ig].1);
        let center_in_camera = g.inverse().transform_point(center_in_gt);
        if center_in_camera.z.is_nan() || center_in_camera.z <= 0.0 {
            continue;
        }
        for offset in [
            Vec3::zeros(),
            Vec3::new(radius_m, 0.0, 0.0),
            Vec3::new(-radius_m, 0.0, 0.0),
            Vec3::new(0.0, radius_m, 0.0),
            Vec3::new(0.0, -radius_m, 0.0),
        ] {
            let q = center_in_camera + offset;
            p_est.push(e.transform_point(&q));
            p_gt.push(g.transform_point(&q));
        }
    }
    if p_est.len() < 10 {
        return None;
    }
    umeyama_se3(&p_gt, &p_est)
}

#[cfg(test)]
mod tests {
    use super::*;
    use f2e_geom::Vec6;

    /// Cameras on an arc 0.23 m from `center`, looking at it.
    fn orbit(center: &Vec3) -> Vec<(f64, Se3)> {
        (0..40)
            .map(|k| {
                let a = -1.0 + k as f64 * 0.05;
                let rotation = f2e_geom::So3::exp(&Vec3::new(0.0, a, 0.0));
                let position = center - rotation * Vec3::new(0.0, 0.0, 0.23);
                (k as f64 * 0.1, Se3::new(rotation, position))
            })
            .collect()
    }

    fn mean_error(est: &[(f64, Se3)], gt: &[(f64, Se3)], gt_from_est: &Se3, c: &Vec3) -> f64 {
        let sum: f64 = est
            .iter()
            .zip(gt)
            .map(|((_, e), (_, g))| {
                let q = g.inverse().transform_point(c);
                (gt_from_est.transform_point(&e.transform_point(&q)) - g.transform_point(&q)).norm()
            })
            .sum();
        sum / est.len() as f64
    }

    #[test]
    fn a_rigidly_moved_trajectory_is_moved_back_exactly() {
        let c = Vec3::new(0.01, -0.08, 0.02);
        let gt = orbit(&c);
        let moved = Se3::exp(&Vec6::new(0.3, -0.1, 0.2, 0.4, -0.2, 0.9));
        let est: Vec<(f64, Se3)> = gt.iter().map(|(t, p)| (*t, moved * *p)).collect();
        let a = scene_alignment(&est, &gt, &c, 0.025).expect("alignment");
        let err = (a * moved).log().norm();
        assert!(err < 1e-9, "{err}");
    }

    #[test]
    fn a_common_tilt_of_the_cameras_is_taken_out_where_positions_cannot() {
        let c = Vec3::new(0.0, 0.0, 0.0);
        let gt = orbit(&c);
        // Every camera tilted by 0.2 degrees about its own x axis: the
        // positions are untouched, so their alignment is the identity and
        // leaves the seen ear 0.8 mm off; the scene alignment moves it back.
        let tilt = Se3::exp(&Vec6::new(0.0, 0.0, 0.0, 0.2f64.to_radians(), 0.0, 0.0));
        let est: Vec<(f64, Se3)> = gt.iter().map(|(t, p)| (*t, *p * tilt)).collect();
        let by_positions = crate::ate(
            &est.iter().map(|(_, p)| *p).collect::<Vec<_>>(),
            &gt.iter().map(|(_, p)| *p).collect::<Vec<_>>(),
        )
        .expect("ate")
        .1;
        let by_scene = scene_alignment(&est, &gt, &c, 0.025).expect("alignment");
        let e_positions = mean_error(&est, &gt, &by_positions, &c);
        let e_scene = mean_error(&est, &gt, &by_scene, &c);
        assert!(e_positions > 0.7e-3, "{e_positions}");
        assert!(e_scene < 0.1 * e_positions, "{e_scene} vs {e_positions}");
    }
}
