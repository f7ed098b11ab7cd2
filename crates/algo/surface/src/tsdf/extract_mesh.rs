//! Marching cubes over the allocated blocks of a TSDF.

use super::config::BLOCK_EDGE;
use super::volume::TsdfVolume;
use crate::marching_cubes::polygonise::{CubeRules, SampleGrid, merge_fragments, polygonise};
use f2e_geom::{TriangleMesh, Vec3};
use rayon::prelude::*;

/// Samples per padded block edge (the block plus one layer of its +x/+y/+z
/// neighbours, so cubes straddling block borders are polygonised once).
const PADDED: usize = BLOCK_EDGE + 1;

/// A sign change between two readings both at least this close to the
/// truncation limit is a depth discontinuity, not a surface.
const TRUNCATED_ABS: f32 = 0.999;

/// sRGB byte to linear [0, 1].
fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl TsdfVolume {
    /// The zero level set as a mesh in the world frame: shared vertices,
    /// triangles CCW seen from the free-space side (normals towards the
    /// cameras), linear-RGB vertex colours when colour was integrated, and
    /// area-weighted vertex normals. Unobserved voxels and depth
    /// discontinuities produce no triangles.
    pub fn extract_mesh(&self) -> TriangleMesh {
        let min_weight = self.config.min_extract_weight.max(f32::MIN_POSITIVE);
        let lut: Vec<f32> = (0..=255u8).map(srgb_to_linear).collect();
        let rules = CubeRules {
            iso: 0.0,
            max_crossing_abs: TRUNCATED_ABS,
        };
        let fragments: Vec<_> = self
            .blocks
            .par_iter()
            .map_init(
                || {
                    (
                        vec![f32::NAN; PADDED.pow(3)],
                        vec![[0f32; 3]; PADDED.pow(3)],
                    )
                },
                |(values, colors), block| {
                    values.fill(f32::NAN);
                    for dz in 0..2 {
                        for dy in 0..2 {
                            for dx in 0..2 {
                                let c = [
                                    block.coords[0] + dx,
                                    block.coords[1] + dy,
                                    block.coords[2] + dz,
                                ];
                                let Some(src) = (if (dx, dy, dz) == (0, 0, 0) {
                                    Some(block)
                                } else {
                                    self.block(c)
                                }) else {
                                    continue;
                                };
                                let range = |d: i32| if d == 0 { 0..BLOCK_EDGE } else { 0..1 };
                                for z in range(dz) {
                                    for y in range(dy) {
                                        for x in range(dx) {
                                            let v = x + BLOCK_EDGE * (y + BLOCK_EDGE * z);
                                            let (lx, ly, lz) = (
                                                x + dx as usize * BLOCK_EDGE,
                                                y + dy as usize * BLOCK_EDGE,
                                                z + dz as usize * BLOCK_EDGE,
                                            );
                                            let l = lx + PADDED * (ly + PADDED * lz);
                                            if src.weight[v] >= min_weight {
                                                values[l] = src.tsdf[v];
                                                colors[l] = src.color[v].map(|c| lut[c as usize]);
                                            }
                                        }
                                    }
                                }
                            }
                        }
                    }
                    let grid = SampleGrid {
                        dims: [PADDED; 3],
                        values,
                        colors: Some(colors),
                        offset: block.coords.map(|c| c as i64 * BLOCK_EDGE as i64),
                    };
                    polygonise(&grid, [0; 3], [BLOCK_EDGE; 3], rules)
                },
            )
            .collect();
        let with_colors = self.has_color;
        let mut mesh = merge_fragments(
            fragments,
            Vec3::zeros(),
            self.config.voxel_size_m,
            with_colors,
        );
        mesh.compute_vertex_normals();
        mesh
    }
}
