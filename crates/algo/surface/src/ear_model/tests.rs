use super::*;
use crate::marching_cubes_dense;
use crate::topology::{edge_report, select_triangles};
use f2e_geom::Vec3;

fn sphere(radius: f64, center: Vec3, voxel: f64) -> TriangleMesh {
    let n = ((2.0 * radius) / voxel).ceil() as usize + 5;
    let origin = center - Vec3::repeat(voxel * (n as f64 - 1.0) / 2.0);
    let mut values = Vec::with_capacity(n * n * n);
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = origin + voxel * Vec3::new(x as f64, y as f64, z as f64);
                values.push(((p - center).norm() - radius) as f32);
            }
        }
    }
    marching_cubes_dense(&values, [n; 3], origin, voxel, 0.0).unwrap()
}

fn append(a: &mut TriangleMesh, b: &TriangleMesh, color: [f32; 3]) {
    let base = a.vertices.len() as u32;
    a.vertices.extend_from_slice(&b.vertices);
    a.triangles
        .extend(b.triangles.iter().map(|t| t.map(|i| i + base)));
    a.colors
        .get_or_insert_with(Vec::new)
        .extend(std::iter::repeat_n(color, b.vertices.len()));
}

/// An open tube along z (a canal seen from inside): radius, z range, step.
fn tube(center: Vec3, radius: f64, length: f64, step: f64) -> TriangleMesh {
    let around = ((std::f64::consts::TAU * radius) / step).ceil() as usize;
    let along = (length / step).ceil() as usize + 1;
    let mut v = Vec::new();
    let mut t = Vec::new();
    for j in 0..along {
        for i in 0..around {
            let a = std::f64::consts::TAU * i as f64 / around as f64;
            let z = length * j as f64 / (along - 1) as f64;
            v.push(center + Vec3::new(radius * a.cos(), radius * a.sin(), -z));
        }
    }
    for j in 0..along - 1 {
        for i in 0..around {
            let (a, b) = (
                (j * around + i) as u32,
                (j * around + (i + 1) % around) as u32,
            );
            let (c, d) = (a + around as u32, b + around as u32);
            t.push([a, b, d]);
            t.push([a, d, c]);
        }
    }
    TriangleMesh::new(v, t)
}

fn plane_grid(z: f64, half: f64, step: f64) -> TriangleMesh {
    let n = (2.0 * half / step) as usize + 1;
    let mut v = Vec::new();
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            v.push(Vec3::new(
                -half + i as f64 * step,
                -half + j as f64 * step,
                z,
            ));
        }
    }
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = (i + n * j) as u32;
            t.push([a, a + 1, a + n as u32 + 1]);
            t.push([a, a + n as u32 + 1, a + n as u32]);
        }
    }
    TriangleMesh::new(v, t)
}

fn region() -> EarRegion {
    EarRegion {
        center_in_world: Vec3::zeros(),
        outward_in_world: Vec3::z(),
        radius_m: 0.025,
    }
}

#[test]
fn isolates_cleans_and_keeps_the_size_of_the_ear() {
    let radius = 0.01;
    let full = sphere(radius, Vec3::zeros(), 0.0005);
    // The "ear": the sphere above z = -2 mm, with a small hole at the top.
    let keep: Vec<bool> = (0..full.triangles.len())
        .map(|t| {
            let [a, b, c] = full.triangle_vertices(t);
            let g = (a + b + c) / 3.0;
            g.z > -0.002 && (g - Vec3::new(0.0, 0.0, radius)).norm() > 0.0012
        })
        .collect();
    let mut ear = select_triangles(&full, &keep);
    // A spike: one interior vertex pushed 3 mm out.
    let spike = ear
        .vertices
        .iter()
        .position(|p| (p.normalize() - Vec3::new(0.6, 0.0, 0.8)).norm() < 0.05)
        .unwrap();
    ear.vertices[spike] *= 1.3;
    let mut scene = TriangleMesh::default();
    append(&mut scene, &ear, [0.8, 0.5, 0.4]);
    append(
        &mut scene,
        &plane_grid(-0.005, 0.02, 0.0007),
        [0.9, 0.9, 0.88],
    );
    // Debris: a blob small in every direction.
    append(
        &mut scene,
        &sphere(0.0008, Vec3::new(0.016, 0.0, 0.0), 0.0003),
        [0.8, 0.5, 0.4],
    );
    // A real piece cut off from the rest: a canal-like tube 6 mm below the
    // cap, a few per cent of its area.
    append(
        &mut scene,
        &tube(Vec3::new(0.0, 0.0, -0.008), 0.0015, 0.006, 0.0005),
        [0.8, 0.5, 0.4],
    );
    // A far-away background the crop must remove.
    append(&mut scene, &plane_grid(-0.2, 0.05, 0.005), [0.3, 0.3, 0.3]);

    let result = ear_model(&scene, &region(), &EarModelConfig::default()).unwrap();
    let r = &result.report;
    let card = r.card.expect("the card plane was not found");
    assert!(
        card.normal_in_world.z.abs() > 0.999 && (card.offset_m.abs() - 0.005).abs() < 1e-4,
        "{card:?}"
    );
    assert!(r.components_removed >= 1, "{r:?}");
    assert!(r.spike_vertices_removed >= 1, "{r:?}");
    assert!(r.holes_filled >= 1, "{r:?}");
    let m = &result.mesh;
    assert!(
        m.vertices.iter().all(|p| p.z > -0.0035 || p.z < -0.0075),
        "card left over"
    );
    assert!(
        m.vertices.iter().filter(|p| p.z < -0.008).count() > 100,
        "the tube was dropped"
    );
    assert!(
        m.vertices
            .iter()
            .all(|p| (p - Vec3::new(0.016, 0.0, 0.0)).norm() > 0.002),
        "blob left over"
    );
    let cap: Vec<&Vec3> = m.vertices.iter().filter(|p| p.z > -0.0035).collect();
    assert!(
        cap.iter().all(|p| p.norm() < radius + 0.0005),
        "spike left over"
    );
    // Taubin keeps the radius (a plain Laplacian would shrink it).
    let mean_r = cap.iter().map(|p| p.norm()).sum::<f64>() / cap.len() as f64;
    assert!((mean_r - radius).abs() < 0.00005, "mean radius {mean_r}");
    let report = edge_report(m);
    assert_eq!(
        report.non_manifold_edges + report.misoriented_edges,
        0,
        "{report:?}"
    );
    assert_eq!(r.boundary_loops_left, 1, "only the rim stays open: {r:?}");
}

#[test]
fn no_card_is_found_on_a_saturated_surface() {
    let full = sphere(0.01, Vec3::zeros(), 0.0005);
    let mut scene = TriangleMesh::default();
    append(&mut scene, &full, [0.8, 0.5, 0.4]);
    append(
        &mut scene,
        &plane_grid(-0.012, 0.02, 0.0007),
        [0.8, 0.45, 0.35],
    );
    let result = ear_model(&scene, &region(), &EarModelConfig::default()).unwrap();
    assert!(result.report.card.is_none());
}

#[test]
fn taubin_keeps_volume_where_laplacian_shrinks() {
    let mut noisy = sphere(0.01, Vec3::zeros(), 0.0005);
    for (i, p) in noisy.vertices.iter_mut().enumerate() {
        let n = ((i as f64 * 12.9898).sin() * 43758.5453).rem_euclid(1.0) - 0.5;
        *p *= 1.0 + 0.02 * n;
    }
    let rough = |m: &TriangleMesh| {
        let r: Vec<f64> = m.vertices.iter().map(|p| p.norm()).collect();
        let mean = r.iter().sum::<f64>() / r.len() as f64;
        (
            mean,
            (r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / r.len() as f64).sqrt(),
        )
    };
    let (_, std0) = rough(&noisy);
    let mut taubin = noisy.clone();
    taubin_smooth(&mut taubin, 10, 0.5, -0.53);
    let (mean_t, std_t) = rough(&taubin);
    let mut plain = noisy;
    for _ in 0..20 {
        taubin_smooth_one_sided(&mut plain, 0.5);
    }
    let (mean_p, _) = rough(&plain);
    eprintln!(
        "noise std {std0:e} -> {std_t:e}; mean radius Taubin {mean_t:e}, Laplacian {mean_p:e}"
    );
    assert!(std_t < 0.5 * std0, "{std_t} vs {std0}");
    assert!(
        (mean_t - 0.01).abs() < 0.00002,
        "Taubin mean radius {mean_t}"
    );
    assert!(
        0.01 - mean_p > 3.0 * (0.01 - mean_t).abs(),
        "Laplacian {mean_p} vs Taubin {mean_t}"
    );
}

/// One shrinking Laplacian step (the reference Taubin improves on).
fn taubin_smooth_one_sided(mesh: &mut TriangleMesh, lambda: f64) {
    let adj = crate::topology::vertex_neighbors(mesh);
    let old = mesh.vertices.clone();
    for (i, nbrs) in adj.iter().enumerate() {
        let mean: Vec3 = nbrs.iter().map(|&j| old[j as usize]).sum::<Vec3>() / nbrs.len() as f64;
        mesh.vertices[i] = old[i] + lambda * (mean - old[i]);
    }
}

#[test]
fn empty_crop_is_an_error() {
    let far = sphere(0.01, Vec3::new(1.0, 0.0, 0.0), 0.001);
    assert!(matches!(
        ear_model(&far, &region(), &EarModelConfig::default()),
        Err(SurfaceError::NotEnoughInput(_))
    ));
    let bad = EarModelConfig {
        taubin_mu: 0.1,
        ..EarModelConfig::default()
    };
    assert!(ear_model(&far, &region(), &bad).is_err());
}
