//! Coloured ICP (Park, Zhou & Koltun 2017, "Colored Point Cloud Registration
//! Revisited"; Open3D's `registration_colored_icp`): a point-to-plane term and
//! a photometric term on the target's tangent plane,
//! `E = λ Σ (n_q·(T p − q))² + (1 − λ) Σ (I_q + d_qᵀ(π(T p) − q) − I_p)²`
//! (paper eq. 5-9), with `π` the projection onto the tangent plane at `q` and
//! `d_q` the target's intensity gradient fitted on that plane (eq. 10).

use super::config::{IcpConfig, IcpResult};
use super::engine::{Objective, System, check_inputs, run};
use crate::error::RegisterError;
use crate::information::point_to_plane_jacobian;
use f2e_geom::{KdTree, Mat3, NearestNeighbors, PointCloud, Se3, Vec3, Vec6};
use rayon::prelude::*;

/// Intensity `(r + g + b) / 3` (Open3D).
fn intensity(c: &[f32; 3]) -> f64 {
    (c[0] as f64 + c[1] as f64 + c[2] as f64) / 3.0
}

/// The intensity gradient of every point of `cloud` (which needs normals and
/// colours) on its tangent plane, fitted to at most `max_neighbors`
/// neighbours within `radius_m` by least squares with Open3D's extra row
/// that keeps the gradient orthogonal to the normal. Zero where fewer than
/// four neighbours exist.
pub fn color_gradients(
    cloud: &PointCloud,
    index: &impl NearestNeighbors,
    radius_m: f64,
    max_neighbors: usize,
) -> Result<Vec<Vec3>, RegisterError> {
    let normals = cloud
        .normals
        .as_deref()
        .ok_or(RegisterError::MissingNormals("target"))?;
    let colors = cloud
        .colors
        .as_deref()
        .ok_or(RegisterError::MissingColors("target"))?;
    Ok(cloud
        .points
        .par_iter()
        .enumerate()
        .map_init(Vec::new, |nbrs, (i, p)| {
            index.knn_within(p, max_neighbors, radius_m, nbrs);
            if nbrs.len() < 4 {
                return Vec3::zeros();
            }
            let n = normals[i];
            let ip = intensity(&colors[i]);
            let mut ata = Mat3::zeros();
            let mut atb = Vec3::zeros();
            for nb in &nbrs[1..] {
                let q = cloud.points[nb.index];
                let q_proj = q - (q - p).dot(&n) * n;
                let a = q_proj - p;
                ata += a * a.transpose();
                atb += a * (intensity(&colors[nb.index]) - ip);
            }
            let a = n * (nbrs.len() - 1) as f64;
            ata += a * a.transpose();
            ata.cholesky()
                .map(|c| c.solve(&atb))
                .unwrap_or_else(Vec3::zeros)
        })
        .collect())
}

struct Colored<'a> {
    target_points: &'a [Vec3],
    target_normals: &'a [Vec3],
    target_colors: &'a [[f32; 3]],
    target_gradients: &'a [Vec3],
    source_colors: &'a [[f32; 3]],
}

impl Objective for Colored<'_> {
    fn linearize(
        &self,
        i: usize,
        pa: &Vec3,
        j: usize,
        _r: &Mat3,
        config: &IcpConfig,
        s: &mut System,
    ) {
        let (q, n, d) = (
            self.target_points[j],
            self.target_normals[j],
            self.target_gradients[j],
        );
        let lambda = config.colored_lambda_geometric;
        let r_geo = n.dot(&(pa - q));
        // The kernel acts on the geometric residual and weights both terms.
        let w = config.kernel.weight(r_geo);
        let sg = lambda.sqrt();
        s.add_row(&(sg * point_to_plane_jacobian(pa, &n)), sg * r_geo, w);
        let sc = (1.0 - lambda).sqrt();
        let projected = pa - r_geo * n;
        let r_col = intensity(&self.target_colors[j]) + d.dot(&(projected - q))
            - intensity(&self.source_colors[i]);
        // dr/dp' = dᵀ (I − n nᵀ) =: aᵀ, and dp'/dδ = [I, −p'^].
        let a = d - n * n.dot(&d);
        let c = pa.cross(&a);
        let jac = Vec6::new(a.x, a.y, a.z, c.x, c.y, c.z);
        s.add_row(&(sc * jac), sc * r_col, w);
    }
}

/// Coloured ICP of `source` onto `target` (both need colours; the target
/// needs normals) from `guess_target_from_source`.
pub fn colored_icp(
    source: &PointCloud,
    target: &PointCloud,
    guess_target_from_source: &Se3,
    config: &IcpConfig,
) -> Result<IcpResult, RegisterError> {
    check_inputs(source, target, guess_target_from_source, config)?;
    let tree = KdTree::new(&target.points);
    let gradients = color_gradients(
        target,
        &tree,
        config.colored_gradient_radius_m(),
        config.colored_gradient_max_neighbors,
    )?;
    colored_icp_with(
        source,
        target,
        &gradients,
        &tree,
        guess_target_from_source,
        config,
    )
}

/// [`colored_icp`] with precomputed target gradients ([`color_gradients`])
/// and target index.
pub fn colored_icp_with(
    source: &PointCloud,
    target: &PointCloud,
    target_gradients: &[Vec3],
    target_index: &impl NearestNeighbors,
    guess_target_from_source: &Se3,
    config: &IcpConfig,
) -> Result<IcpResult, RegisterError> {
    check_inputs(source, target, guess_target_from_source, config)?;
    let source_colors = source
        .colors
        .as_deref()
        .ok_or(RegisterError::MissingColors("source"))?;
    let target_colors = target
        .colors
        .as_deref()
        .ok_or(RegisterError::MissingColors("target"))?;
    if target_gradients.len() != target.len() {
        return Err(RegisterError::SizeMismatch {
            what: "target colour gradients",
            got: target_gradients.len().to_string(),
            expected: target.len().to_string(),
        });
    }
    let objective = Colored {
        target_points: &target.points,
        target_normals: target.normals.as_deref().unwrap_or(&[]),
        target_colors,
        target_gradients,
        source_colors,
    };
    Ok(run(
        source,
        target,
        target_index,
        guess_target_from_source,
        &objective,
        config,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use f2e_geom::testing::assert_jacobian_numeric;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn photometric_jacobian_matches_numeric() {
        let t_hat = Se3::exp(&Vec6::new(0.02, -0.01, 0.03, 0.2, -0.1, 0.3));
        let p = Vec3::new(0.01, 0.02, 0.2);
        let q = Vec3::new(0.015, 0.01, 0.25);
        let n = Vec3::new(0.3, -0.2, 0.9).normalize();
        let d = Vec3::new(5.0, -3.0, 1.0);
        let f = |x: &DVector<f64>| {
            let t = Se3::exp(&Vec6::from_iterator(x.iter().copied())) * t_hat;
            let pa = t.transform_point(&p);
            let proj = pa - n.dot(&(pa - q)) * n;
            DVector::from_element(1, 0.4 + d.dot(&(proj - q)) - 0.3)
        };
        let pa = t_hat.transform_point(&p);
        let a = d - n * n.dot(&d);
        let c = pa.cross(&a);
        let jac = DMatrix::from_row_slice(1, 6, &[a.x, a.y, a.z, c.x, c.y, c.z]);
        assert_jacobian_numeric(f, &DVector::zeros(6), &jac, 1e-7);
    }

    #[test]
    fn gradient_of_a_linear_ramp_on_a_plane() {
        let mut pts = Vec::new();
        let mut cols = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let (x, y) = (i as f64 * 1e-3, j as f64 * 1e-3);
                pts.push(Vec3::new(x, y, 0.2));
                let v = (0.2 + 10.0 * x + 5.0 * y) as f32;
                cols.push([v; 3]);
            }
        }
        let cloud = PointCloud {
            normals: Some(vec![Vec3::z(); pts.len()]),
            colors: Some(cols),
            points: pts,
        };
        let tree = KdTree::new(&cloud.points);
        let g = color_gradients(&cloud, &tree, 0.003, 30).unwrap();
        let mid = g[10 * 20 + 10];
        assert!((mid - Vec3::new(10.0, 5.0, 0.0)).norm() < 1e-3, "{mid:?}");
    }
}
