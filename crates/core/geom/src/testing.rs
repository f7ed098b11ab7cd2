//! Test helpers shared by every crate: numeric Jacobians by central differences.
//!
//! Every analytic Jacobian in the workspace is checked with
//! [`assert_jacobian_numeric`] in its own test module.

use crate::mesh::TriangleMesh;
use crate::types::Vec3;
use nalgebra::{DMatrix, DVector};

/// Central-difference Jacobian of `f` at `x` with step `eps`.
pub fn numeric_jacobian(
    f: impl Fn(&DVector<f64>) -> DVector<f64>,
    x: &DVector<f64>,
    eps: f64,
) -> DMatrix<f64> {
    let f0 = f(x);
    let mut jac = DMatrix::zeros(f0.len(), x.len());
    for i in 0..x.len() {
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[i] += eps;
        xm[i] -= eps;
        let col = (f(&xp) - f(&xm)) / (2.0 * eps);
        jac.set_column(i, &col);
    }
    jac
}

/// Panics (this is for tests) unless `analytic` matches the central-difference
/// Jacobian of `f` at `x` to `tol`, relative to the larger of 1 and the
/// Jacobian's largest entry.
pub fn assert_jacobian_numeric(
    f: impl Fn(&DVector<f64>) -> DVector<f64>,
    x: &DVector<f64>,
    analytic: &DMatrix<f64>,
    tol: f64,
) {
    let numeric = numeric_jacobian(f, x, 1e-6);
    assert_eq!(numeric.shape(), analytic.shape(), "Jacobian shape");
    let scale = numeric.abs().max().max(1.0);
    let err = (&numeric - analytic).abs().max();
    assert!(
        err <= tol * scale,
        "analytic Jacobian differs from numeric by {err:.3e} (tol {tol:.1e}, scale {scale:.3e})\nanalytic: {analytic:.6}\nnumeric: {numeric:.6}"
    );
}

/// A closed axis-aligned box from `lo` to `hi` with outward (counter-clockwise)
/// triangles: the test fixture for mesh checks, volumes and signed distances.
pub fn box_mesh(lo: Vec3, hi: Vec3) -> TriangleMesh {
    let v: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    let t = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    TriangleMesh::new(v, t)
}

/// A flat open sheet in the plane z = 0: `n` x `n` vertices `spacing_m`
/// apart (vertex `x + n y` at `(x, y) spacing_m`), two triangles per cell,
/// normals along +z: the fixture for open meshes and orientation repair.
pub fn grid_mesh(n: usize, spacing_m: f64) -> TriangleMesh {
    let vertices: Vec<Vec3> = (0..n * n)
        .map(|i| Vec3::new((i % n) as f64, (i / n) as f64, 0.0) * spacing_m)
        .collect();
    let mut triangles = Vec::new();
    for y in 0..n.saturating_sub(1) {
        for x in 0..n - 1 {
            let i = (x + n * y) as u32;
            let n = n as u32;
            triangles.push([i, i + 1, i + n + 1]);
            triangles.push([i, i + n + 1, i + n]);
        }
    }
    TriangleMesh::new(vertices, triangles)
}

/// A seeded stream of uniform numbers in [0, 1) (a 64-bit LCG): test
/// fixtures that must not depend on a random-number crate's version.
pub fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The integer lattice `nx x ny x nz` (z spaced 0.5) with every point
/// twice: exact distance ties for nearest-neighbour tests.
pub fn doubled_lattice(nx: usize, ny: usize, nz: usize) -> Vec<Vec3> {
    let mut grid = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                grid.push(Vec3::new(i as f64, j as f64, k as f64 * 0.5));
            }
        }
    }
    let mut doubled = grid.clone();
    doubled.extend(grid);
    doubled
}
