//! Removing the feature card: the plane through the most card-coloured
//! vertices (black, white or strongly saturated print, while skin is
//! moderately saturated; RANSAC), accepted as the card only if enough of the
//! cropped vertices lie on it with card colours. Vertices on the plane with card colours,
//! and on-plane vertices next to them, are removed; skin that crosses the
//! plane (the ear through the card's hole) stays.

use super::config::{CardPlane, EarModelConfig};
use crate::topology::select_triangles;
use f2e_geom::{TriangleMesh, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Vertices scored per RANSAC hypothesis, at most.
const MAX_SCORED_VERTICES: usize = 20_000;

fn saturation(c: &[f32; 3]) -> f32 {
    let max = c[0].max(c[1]).max(c[2]);
    let min = c[0].min(c[1]).min(c[2]);
    if max <= 0.0 { 0.0 } else { (max - min) / max }
}

fn card_colored(c: &[f32; 3], config: &EarModelConfig) -> bool {
    let s = saturation(c);
    let [lo, hi] = config.card_skin_saturation_range;
    s < lo || s > hi
}

/// The mesh without the card, and the card plane if one was found.
pub(crate) fn remove_card(
    mesh: &TriangleMesh,
    config: &EarModelConfig,
) -> (TriangleMesh, Option<CardPlane>) {
    let Some((normal, offset)) = find_card_plane(mesh, config) else {
        return (mesh.clone(), None);
    };
    let tol = config.card_plane_tolerance_m;
    let on_plane: Vec<bool> = mesh
        .vertices
        .iter()
        .map(|p| (normal.dot(p) - offset).abs() <= tol)
        .collect();
    let mut on_card: Vec<bool> = (0..mesh.vertices.len())
        .map(|i| {
            on_plane[i]
                && mesh
                    .colors
                    .as_ref()
                    .is_none_or(|c| card_colored(&c[i], config))
        })
        .collect();
    // Blended colours at print edges can look like skin: take on-plane
    // vertices next to two card vertices as well.
    let adj = crate::topology::vertex_neighbors(mesh);
    let grown: Vec<bool> = (0..mesh.vertices.len())
        .map(|i| {
            on_card[i]
                || (on_plane[i] && adj[i].iter().filter(|&&j| on_card[j as usize]).count() >= 2)
        })
        .collect();
    on_card = grown;
    let keep: Vec<bool> = mesh
        .triangles
        .iter()
        .map(|t| t.iter().filter(|&&v| on_card[v as usize]).count() < 2)
        .collect();
    let removed = on_card.iter().filter(|&&c| c).count();
    (
        select_triangles(mesh, &keep),
        Some(CardPlane {
            normal_in_world: normal,
            offset_m: offset,
            vertices_removed: removed,
        }),
    )
}

/// The card plane. With vertex colours, RANSAC samples and scores only the
/// card-coloured vertices, so the card is found even where it is a small part
/// of the crop (the ear ball holds only a rim of it: 5.6 % of the vertices on
/// the demo, where a dominant-plane search found a tilted patch of head skin
/// instead). Without colours, the dominant plane of all vertices.
fn find_card_plane(mesh: &TriangleMesh, config: &EarModelConfig) -> Option<(Vec3, f64)> {
    let n = mesh.vertices.len();
    if n < 3 {
        return None;
    }
    let candidates: Vec<usize> = match &mesh.colors {
        Some(colors) => (0..n)
            .filter(|&i| card_colored(&colors[i], config))
            .collect(),
        None => (0..n).collect(),
    };
    if candidates.len() < 3
        || (candidates.len() as f64) < config.card_min_vertex_fraction * n as f64
    {
        return None;
    }
    let step = candidates.len().div_ceil(MAX_SCORED_VERTICES);
    let scored: Vec<usize> = candidates.iter().copied().step_by(step).collect();
    let tol = config.card_plane_tolerance_m;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut best: Option<(usize, Vec3, f64)> = None;
    for _ in 0..config.card_ransac_iterations {
        let [a, b, c] = [0; 3].map(|_| mesh.vertices[scored[rng.random_range(0..scored.len())]]);
        let Some(normal) = (b - a).cross(&(c - a)).try_normalize(1e-18) else {
            continue;
        };
        let offset = normal.dot(&a);
        let count = scored
            .iter()
            .filter(|&&i| (normal.dot(&mesh.vertices[i]) - offset).abs() <= tol)
            .count();
        if best.is_none_or(|(bc, _, _)| count > bc) {
            best = Some((count, normal, offset));
        }
    }
    let (_, normal, offset) = best?;
    let on_plane = |i: &usize| (normal.dot(&mesh.vertices[*i]) - offset).abs() <= tol;
    let card_inliers: Vec<usize> = candidates.iter().copied().filter(on_plane).collect();
    if (card_inliers.len() as f64) < config.card_min_vertex_fraction * n as f64 {
        return None;
    }
    if mesh.colors.is_some() {
        // Mostly card colours on the plane: a skin plane with a few
        // highlights or shadows on it is not the card.
        let all = (0..n).filter(on_plane).count();
        if (card_inliers.len() as f64) < config.card_min_color_fraction * all as f64 {
            return None;
        }
    }
    refine_plane(mesh, &card_inliers).or(Some((normal, offset)))
}

/// Least-squares plane (PCA) through the inliers.
fn refine_plane(mesh: &TriangleMesh, inliers: &[usize]) -> Option<(Vec3, f64)> {
    if inliers.len() < 3 {
        return None;
    }
    let mean = inliers.iter().map(|&i| mesh.vertices[i]).sum::<Vec3>() / inliers.len() as f64;
    let cov = inliers.iter().fold(f2e_geom::Mat3::zeros(), |acc, &i| {
        let d = mesh.vertices[i] - mean;
        acc + d * d.transpose()
    });
    let eig = cov.symmetric_eigen();
    let k = eig.eigenvalues.imin();
    let normal = eig
        .eigenvectors
        .column(k)
        .into_owned()
        .try_normalize(1e-18)?;
    Some((normal, normal.dot(&mean)))
}
