//! Filling small holes: each boundary loop with a short perimeter is closed
//! by a fan around its centroid, oriented like the surrounding surface. The
//! longest loop (the crop rim) is never filled.

use crate::topology::boundary_loops;
use f2e_geom::{TriangleMesh, Vec3};

/// Fills the boundary loops with perimeter up to `max_perimeter_m`, except
/// the longest one. Returns the mesh, the number of holes filled and the
/// number of loops left open.
pub fn fill_small_holes(mesh: &TriangleMesh, max_perimeter_m: f64) -> (TriangleMesh, usize, usize) {
    let loops = boundary_loops(mesh);
    let perimeter = |l: &Vec<u32>| {
        (0..l.len())
            .map(|k| {
                (mesh.vertices[l[k] as usize] - mesh.vertices[l[(k + 1) % l.len()] as usize]).norm()
            })
            .sum::<f64>()
    };
    let perimeters: Vec<f64> = loops.iter().map(perimeter).collect();
    let longest = (0..loops.len()).max_by(|&a, &b| perimeters[a].total_cmp(&perimeters[b]));
    let mut out = mesh.clone();
    let (mut filled, mut open) = (0, 0);
    for (i, l) in loops.iter().enumerate() {
        if Some(i) == longest || perimeters[i] > max_perimeter_m {
            open += 1;
            continue;
        }
        let centroid = l.iter().map(|&v| mesh.vertices[v as usize]).sum::<Vec3>() / l.len() as f64;
        let c = out.vertices.len() as u32;
        out.vertices.push(centroid);
        if let Some(colors) = &mut out.colors {
            let mean = l.iter().fold([0f32; 3], |acc, &v| {
                let col = colors[v as usize];
                [acc[0] + col[0], acc[1] + col[1], acc[2] + col[2]]
            });
            colors.push(mean.map(|x| x / l.len() as f32));
        }
        if let Some(normals) = &mut out.normals {
            normals.push(Vec3::z());
        }
        // The loop follows the boundary edges (a -> b) of existing triangles,
        // so the patch uses them reversed: (b, a, centre).
        for k in 0..l.len() {
            let (a, b) = (l[k], l[(k + 1) % l.len()]);
            out.triangles.push([b, a, c]);
        }
        filled += 1;
    }
    if out.normals.is_some() {
        out.compute_vertex_normals();
    }
    (out, filled, open)
}
