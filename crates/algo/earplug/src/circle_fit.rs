//! Least-squares circle through planar points (Kåsa's algebraic fit), with
//! one robust refit: the centre of a canal cross-section seen only on one
//! side, where the points' centroid lies towards the seen wall.

use nalgebra::{Matrix3, Vector3};

/// A fitted circle in the plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// Centre `(x, y)`.
    pub center: [f64; 2],
    /// Radius.
    pub radius: f64,
    /// RMS distance of the kept points from the circle.
    pub rms: f64,
    /// Points kept by the robust refit.
    pub inliers: usize,
}

/// Kåsa's fit: minimises `sum (x² + y² + D x + E y + F)²`, linear in
/// `(D, E, F)`. `None` for fewer than 3 points or collinear points.
fn kasa(points: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if points.len() < 3 {
        return None;
    }
    // Centre and scale the data for conditioning.
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(sx, sy), p| (sx + p[0], sy + p[1]));
    let (mx, my) = (mx / n, my / n);
    let spread = (points
        .iter()
        .map(|p| (p[0] - mx).powi(2) + (p[1] - my).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    if !(spread.is_finite() && spread > 0.0) {
        return None;
    }
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for p in points {
        let (x, y) = ((p[0] - mx) / spread, (p[1] - my) / spread);
        let row = Vector3::new(x, y, 1.0);
        a += row * row.transpose();
        b -= row * (x * x + y * y);
    }
    let chol = a.cholesky()?;
    // Collinear points leave the normal matrix (numerically) singular.
    let d = chol.l_dirty().diagonal();
    if d.min() <= 1e-6 * d.max() {
        return None;
    }
    let sol = chol.solve(&b);
    let (cx, cy) = (-0.5 * sol.x, -0.5 * sol.y);
    let r2 = cx * cx + cy * cy - sol.z;
    (r2.is_finite() && r2 > 0.0).then(|| ([cx * spread + mx, cy * spread + my], r2.sqrt() * spread))
}

/// Fits a circle to `points`, then refits to the points within
/// `inlier_band` of the first circle (strays of a neighbouring fold pull an
/// algebraic fit). `None` when either fit is degenerate.
pub fn fit_circle(points: &[[f64; 2]], inlier_band: f64) -> Option<Circle> {
    let (c0, r0) = kasa(points)?;
    let dist = |c: &[f64; 2], p: &[f64; 2]| (p[0] - c[0]).hypot(p[1] - c[1]);
    let kept: Vec<[f64; 2]> = points
        .iter()
        .filter(|p| (dist(&c0, p) - r0).abs() <= inlier_band)
        .copied()
        .collect();
    let (center, radius) = kasa(&kept)?;
    let rms = (kept
        .iter()
        .map(|p| (dist(&center, p) - radius).powi(2))
        .sum::<f64>()
        / kept.len() as f64)
        .sqrt();
    Some(Circle {
        center,
        radius,
        rms,
        inliers: kept.len(),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn arc(c: [f64; 2], r: f64, from: f64, to: f64, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let a = from + (to - from) * i as f64 / (n - 1) as f64;
                [c[0] + r * a.cos(), c[1] + r * a.sin()]
            })
            .collect()
    }

    #[test]
    fn a_half_ring_gives_its_centre_where_the_centroid_does_not() {
        let c = [1.0e-3, -2.0e-3];
        let pts = arc(c, 4e-3, 0.0, std::f64::consts::PI, 40);
        let fit = fit_circle(&pts, 1e-3).unwrap();
        assert!((fit.center[0] - c[0]).abs() < 1e-9 && (fit.center[1] - c[1]).abs() < 1e-9);
        assert!((fit.radius - 4e-3).abs() < 1e-9 && fit.rms < 1e-9);
        let centroid_y = pts.iter().map(|p| p[1]).sum::<f64>() / pts.len() as f64;
        assert!(
            centroid_y - c[1] > 2e-3,
            "the centroid is pulled to the arc"
        );
    }

    #[test]
    fn noise_and_strays_do_not_move_the_centre_much() {
        let c = [0.0, 0.0];
        let mut pts = arc(c, 4e-3, -0.3, 2.8, 60);
        // Deterministic ±0.1 mm noise and a stray fold 3 mm inside.
        for (i, p) in pts.iter_mut().enumerate() {
            let s = 1.0 + 0.1e-3 / 4e-3 * if i % 2 == 0 { 1.0 } else { -1.0 };
            *p = [p[0] * s, p[1] * s];
        }
        pts.extend(arc(c, 1e-3, 0.0, 1.0, 8));
        let fit = fit_circle(&pts, 1e-3).unwrap();
        assert!(fit.center[0].hypot(fit.center[1]) < 0.1e-3, "{fit:?}");
        assert!((fit.radius - 4e-3).abs() < 0.1e-3);
        assert_eq!(fit.inliers, 60);
    }

    #[test]
    fn degenerate_input_gives_none() {
        assert!(fit_circle(&[[0.0, 0.0], [1.0, 0.0]], 1.0).is_none());
        let line: Vec<[f64; 2]> = (0..10).map(|i| [i as f64, 2.0 * i as f64]).collect();
        assert!(fit_circle(&line, 1.0).is_none());
    }
}
