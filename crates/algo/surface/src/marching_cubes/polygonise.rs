//! The marching-cubes core shared by dense SDF grids and TSDF blocks: it
//! polygonises a box of cubes of a local sample grid into a [`Fragment`]
//! whose vertices are keyed by their global grid edge, and [`merge_fragments`]
//! welds fragments into one mesh with shared vertices.

use super::table::{EDGE_CORNERS, case_table};
use crate::fast_hash::IntMap;
use f2e_geom::{TriangleMesh, Vec3};

/// Bits per packed voxel coordinate in an edge key.
const KEY_BITS: u32 = 20;
/// Offset that makes coordinates in `[-2^19, 2^19)` non-negative.
const KEY_OFFSET: i64 = 1 << (KEY_BITS - 1);
/// The largest absolute voxel coordinate an edge key can hold.
pub(crate) const MAX_KEY_COORD: i64 = KEY_OFFSET - 2;

/// A local block of samples: `values[x + nx * (y + ny * z)]`, NaN = unknown.
pub(crate) struct SampleGrid<'a> {
    /// Samples per axis.
    pub dims: [usize; 3],
    /// The values (inside negative).
    pub values: &'a [f32],
    /// Optional per-sample colour.
    pub colors: Option<&'a [[f32; 3]]>,
    /// Global voxel coordinates of local sample (0, 0, 0).
    pub offset: [i64; 3],
}

/// How cubes are accepted.
#[derive(Clone, Copy)]
pub(crate) struct CubeRules {
    /// The iso value.
    pub iso: f32,
    /// Reject cubes whose sign change is between two samples that are both at
    /// least this far from `iso` (truncated TSDF values: a depth discontinuity,
    /// not a surface). `f32::INFINITY` accepts everything.
    pub max_crossing_abs: f32,
}

/// Triangles of one polygonised box, vertices keyed by global grid edge.
#[derive(Default)]
pub(crate) struct Fragment {
    keys: Vec<u64>,
    shared: Vec<bool>,
    positions: Vec<Vec3>,
    colors: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
}

fn edge_key(v: [i64; 3], axis: u8) -> u64 {
    let pack = |c: i64| ((c + KEY_OFFSET) as u64) & ((1 << KEY_BITS) - 1);
    (pack(v[0]) << (2 * KEY_BITS + 2))
        | (pack(v[1]) << (KEY_BITS + 2))
        | (pack(v[2]) << 2)
        | axis as u64
}

/// Polygonises the cubes with lower corner in `[lo, hi)` (local indices).
/// Vertex positions are in grid units (global voxel coordinates).
pub(crate) fn polygonise(
    grid: &SampleGrid,
    lo: [usize; 3],
    hi: [usize; 3],
    rules: CubeRules,
) -> Fragment {
    let [nx, ny, _] = grid.dims;
    let idx = |x: usize, y: usize, z: usize| x + nx * (y + ny * z);
    let table = case_table();
    let mut frag = Fragment::default();
    let mut local: IntMap<u64, u32> = IntMap::default();
    let mut vals = [0f32; 8];
    let mut corner_idx = [0usize; 8];
    for z in lo[2]..hi[2] {
        for y in lo[1]..hi[1] {
            for x in lo[0]..hi[0] {
                let mut case = 0usize;
                let mut known = true;
                for c in 0..8 {
                    let i = idx(x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1));
                    let v = grid.values[i];
                    if !v.is_finite() {
                        known = false;
                        break;
                    }
                    corner_idx[c] = i;
                    vals[c] = v;
                    if v < rules.iso {
                        case |= 1 << c;
                    }
                }
                if !known || case == 0 || case == 255 {
                    continue;
                }
                if rules.max_crossing_abs.is_finite() && spurious(&vals, case, rules) {
                    continue;
                }
                let mut tri_vertex = [0u32; 3];
                for tri in &table[case] {
                    for (slot, &e) in tri.iter().enumerate() {
                        let (a, b, axis) = EDGE_CORNERS[e as usize];
                        let va = [
                            grid.offset[0] + (x + (a as usize & 1)) as i64,
                            grid.offset[1] + (y + ((a as usize >> 1) & 1)) as i64,
                            grid.offset[2] + (z + ((a as usize >> 2) & 1)) as i64,
                        ];
                        let key = edge_key(va, axis);
                        let id = *local.entry(key).or_insert_with(|| {
                            let (fa, fb) = (vals[a as usize], vals[b as usize]);
                            let t = ((rules.iso - fa) / (fb - fa)).clamp(0.0, 1.0) as f64;
                            let mut p = Vec3::new(va[0] as f64, va[1] as f64, va[2] as f64);
                            p[axis as usize] += t;
                            let color = grid.colors.map_or([0.0; 3], |c| {
                                let (ca, cb) =
                                    (c[corner_idx[a as usize]], c[corner_idx[b as usize]]);
                                let t = t as f32;
                                std::array::from_fn(|k| ca[k] + t * (cb[k] - ca[k]))
                            });
                            let local_v = [
                                va[0] - grid.offset[0],
                                va[1] - grid.offset[1],
                                va[2] - grid.offset[2],
                            ];
                            let on_border = (0..3)
                                .any(|k| local_v[k] <= lo[k] as i64 || local_v[k] >= hi[k] as i64);
                            frag.keys.push(key);
                            frag.shared.push(on_border);
                            frag.positions.push(p);
                            frag.colors.push(color);
                            (frag.positions.len() - 1) as u32
                        });
                        tri_vertex[slot] = id;
                    }
                    frag.triangles.push(tri_vertex);
                }
            }
        }
    }
    frag
}

/// A cube whose every sign change joins two far-from-iso samples.
fn spurious(vals: &[f32; 8], case: usize, rules: CubeRules) -> bool {
    let _ = case;
    EDGE_CORNERS.iter().all(|&(a, b, _)| {
        let (fa, fb) = (vals[a as usize] - rules.iso, vals[b as usize] - rules.iso);
        (fa < 0.0) == (fb < 0.0)
            || (fa.abs() >= rules.max_crossing_abs && fb.abs() >= rules.max_crossing_abs)
    })
}

/// Welds fragments into one mesh: vertices on fragment borders are merged by
/// edge key. Positions map from grid units by `origin + voxel_size * p`.
/// Degenerate triangles (two corners welded together) are dropped.
pub(crate) fn merge_fragments(
    fragments: Vec<Fragment>,
    origin: Vec3,
    voxel_size_m: f64,
    with_colors: bool,
) -> TriangleMesh {
    let n_vertices: usize = fragments.iter().map(|f| f.positions.len()).sum();
    let n_triangles: usize = fragments.iter().map(|f| f.triangles.len()).sum();
    let mut vertices = Vec::with_capacity(n_vertices);
    let mut colors = Vec::with_capacity(if with_colors { n_vertices } else { 0 });
    let mut triangles = Vec::with_capacity(n_triangles);
    let mut shared: IntMap<u64, u32> = IntMap::default();
    let mut remap = Vec::new();
    for frag in fragments {
        remap.clear();
        for i in 0..frag.positions.len() {
            let push = |vertices: &mut Vec<Vec3>, colors: &mut Vec<[f32; 3]>| {
                vertices.push(origin + voxel_size_m * frag.positions[i]);
                if with_colors {
                    colors.push(frag.colors[i]);
                }
                (vertices.len() - 1) as u32
            };
            let id = if frag.shared[i] {
                match shared.get(&frag.keys[i]) {
                    Some(&id) => id,
                    None => {
                        let id = push(&mut vertices, &mut colors);
                        shared.insert(frag.keys[i], id);
                        id
                    }
                }
            } else {
                push(&mut vertices, &mut colors)
            };
            remap.push(id);
        }
        for t in &frag.triangles {
            let m = t.map(|i| remap[i as usize]);
            if m[0] != m[1] && m[1] != m[2] && m[0] != m[2] {
                triangles.push(m);
            }
        }
    }
    let mut mesh = TriangleMesh::new(vertices, triangles);
    if with_colors {
        mesh.colors = Some(colors);
    }
    mesh
}
