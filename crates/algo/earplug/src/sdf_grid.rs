//! A dense signed-distance grid: sampling, component selection, extraction.
//!
//! Values are stored as `values[x + nx * (y + ny * z)]` at `origin +
//! voxel_size_m * (x, y, z)`, inside negative, the layout
//! [`f2e_surface::marching_cubes_dense`] takes. The border layer is forced
//! positive before extraction so the mesh is closed by construction.

use f2e_geom::{TriangleMesh, Vec3};
use rayon::prelude::*;

use crate::error::EarplugError;

/// Grids larger than this many samples are refused (about 1.6 GB of f32).
pub const MAX_GRID_SAMPLES: usize = 400_000_000;

/// A dense grid of signed-distance samples.
#[derive(Clone, Debug)]
pub struct SdfGrid {
    /// Samples per axis.
    pub dims: [usize; 3],
    /// Position of sample (0, 0, 0), m.
    pub origin: Vec3,
    /// Sample spacing, m.
    pub voxel_size_m: f64,
    /// Samples, inside negative, m.
    pub values: Vec<f32>,
}

impl SdfGrid {
    /// Samples `f` on a grid covering `[lo, hi]` plus `pad_voxels` on each side.
    pub fn sample(
        lo: &Vec3,
        hi: &Vec3,
        voxel_size_m: f64,
        pad_voxels: usize,
        f: impl Fn(&Vec3) -> f64 + Sync,
    ) -> Result<Self, EarplugError> {
        Self::sample_rows(lo, hi, voxel_size_m, pad_voxels, || (), |p, _| f(p))
    }

    /// [`Self::sample`] row by row: the rows along x are sampled in parallel,
    /// each in order of x with a state from `init` that `f` may keep between
    /// neighbouring samples (e.g. a hint that makes the next query cheaper;
    /// the samples must not depend on it, so the grid is the same however
    /// the rows are split between threads).
    pub fn sample_rows<S>(
        lo: &Vec3,
        hi: &Vec3,
        voxel_size_m: f64,
        pad_voxels: usize,
        init: impl Fn() -> S + Sync,
        f: impl Fn(&Vec3, &mut S) -> f64 + Sync,
    ) -> Result<Self, EarplugError> {
        if !(voxel_size_m.is_finite() && voxel_size_m > 0.0) {
            return Err(EarplugError::InvalidConfig(format!(
                "voxel_size_m must be positive, got {voxel_size_m}"
            )));
        }
        let pad = pad_voxels as f64 * voxel_size_m;
        let origin = lo - Vec3::repeat(pad);
        let extent = hi - lo + Vec3::repeat(2.0 * pad);
        let dims = [0, 1, 2].map(|k| (extent[k] / voxel_size_m).ceil().max(1.0) as usize + 1);
        let total = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
        if total > MAX_GRID_SAMPLES || !extent.iter().all(|x| x.is_finite()) {
            return Err(EarplugError::InvalidConfig(format!(
                "grid of {dims:?} samples at {voxel_size_m} m is too large; raise voxel_size_m"
            )));
        }
        let mut grid = Self {
            dims,
            origin,
            voxel_size_m,
            values: vec![0.0; total],
        };
        grid.fill_rows(init, |_, p, _, state| f(p, state));
        Ok(grid)
    }

    /// A grid with the same layout whose samples are `f(position, own sample)`.
    pub fn map(&self, f: impl Fn(&Vec3, f32) -> f64 + Sync) -> Self {
        self.map_rows(|| (), |_, p, v, _| f(p, v))
    }

    /// [`Self::map`] row by row with a per-row state (see [`Self::sample_rows`]):
    /// `f(index, position, own sample, state)`.
    pub fn map_rows<S>(
        &self,
        init: impl Fn() -> S + Sync,
        f: impl Fn(usize, &Vec3, f32, &mut S) -> f64 + Sync,
    ) -> Self {
        let mut out = self.clone();
        out.fill_rows(init, f);
        out
    }

    /// Replaces every sample by `f(index, position, sample, row state)`, rows in parallel.
    fn fill_rows<S>(
        &mut self,
        init: impl Fn() -> S + Sync,
        f: impl Fn(usize, &Vec3, f32, &mut S) -> f64 + Sync,
    ) {
        let [nx, ny, _] = self.dims;
        let (origin, h) = (self.origin, self.voxel_size_m);
        self.values
            .par_chunks_mut(nx)
            .enumerate()
            .for_each(|(row, values)| {
                let (y, z) = (row % ny, row / ny);
                let mut state = init();
                for (x, v) in values.iter_mut().enumerate() {
                    let p = origin + Vec3::new(x as f64, y as f64, z as f64) * h;
                    *v = f(row * nx + x, &p, *v, &mut state) as f32;
                }
            });
    }

    /// The first sample index and the sample counts of the part of the grid
    /// covering `[lo, hi]` plus `margin` samples (clamped to the grid).
    pub(crate) fn index_box(
        &self,
        lo: &Vec3,
        hi: &Vec3,
        margin: usize,
    ) -> ([usize; 3], [usize; 3]) {
        let h = self.voxel_size_m;
        let mut first = [0usize; 3];
        let mut count = [0usize; 3];
        for k in 0..3 {
            let n = self.dims[k] as f64;
            let a = (((lo[k] - self.origin[k]) / h).floor() - margin as f64).clamp(0.0, n - 1.0);
            let b = (((hi[k] - self.origin[k]) / h).ceil() + margin as f64).clamp(a, n - 1.0);
            first[k] = a as usize;
            count[k] = b as usize - a as usize + 1;
        }
        (first, count)
    }

    /// The samples from index `first`, `dims` of them per axis, as a grid of its own.
    pub(crate) fn crop(&self, first: [usize; 3], dims: [usize; 3]) -> Self {
        let [nx, ny, _] = self.dims;
        let mut values = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                let row = first[0] + nx * (first[1] + y + ny * (first[2] + z));
                values.extend_from_slice(&self.values[row..row + dims[0]]);
            }
        }
        Self {
            dims,
            origin: self.position(first[0], first[1], first[2]),
            voxel_size_m: self.voxel_size_m,
            values,
        }
    }

    /// Writes this grid's samples into `full` from index `first` (the inverse of [`Self::crop`]).
    pub(crate) fn paste_into(&self, full: &mut SdfGrid, first: [usize; 3]) {
        let [nx, ny, _] = full.dims;
        let [cx, cy, cz] = self.dims;
        for z in 0..cz {
            for y in 0..cy {
                let row = first[0] + nx * (first[1] + y + ny * (first[2] + z));
                let src = cx * (y + cy * z);
                full.values[row..row + cx].copy_from_slice(&self.values[src..src + cx]);
            }
        }
    }

    /// Position of sample `(x, y, z)`.
    pub fn position(&self, x: usize, y: usize, z: usize) -> Vec3 {
        self.origin + Vec3::new(x as f64, y as f64, z as f64) * self.voxel_size_m
    }

    /// The sample index nearest to `p`, if inside the grid.
    pub fn nearest_index(&self, p: &Vec3) -> Option<usize> {
        let q = (p - self.origin) / self.voxel_size_m;
        let c = [0, 1, 2].map(|k| q[k].round());
        if (0..3).any(|k| c[k] < 0.0 || c[k] >= self.dims[k] as f64) {
            return None;
        }
        Some(c[0] as usize + self.dims[0] * (c[1] as usize + self.dims[1] * c[2] as usize))
    }

    /// Number of inside (negative) samples.
    pub fn inside_count(&self) -> usize {
        self.values.iter().filter(|&&v| v < 0.0).count()
    }

    /// The 6-connected sets of inside samples: a label per sample
    /// (`u32::MAX` outside) and each set's sample count, labelled in order
    /// of their first sample.
    pub fn inside_components(&self) -> (Vec<u32>, Vec<usize>) {
        let [nx, ny, nz] = self.dims;
        let mut label = vec![u32::MAX; self.values.len()];
        let mut sizes: Vec<usize> = Vec::new();
        let mut stack = Vec::new();
        for start in 0..self.values.len() {
            if self.values[start] >= 0.0 || label[start] != u32::MAX {
                continue;
            }
            let id = sizes.len() as u32;
            label[start] = id;
            stack.push(start);
            let mut size = 0usize;
            while let Some(i) = stack.pop() {
                size += 1;
                for j in face_neighbours(i, nx, ny, nz).into_iter().flatten() {
                    if self.values[j] < 0.0 && label[j] == u32::MAX {
                        label[j] = id;
                        stack.push(j);
                    }
                }
            }
            sizes.push(size);
        }
        (label, sizes)
    }

    /// The indices of the inside samples outside the largest 6-connected set
    /// (ties: the set reached first in sample order).
    pub fn minor_components(&self) -> Vec<usize> {
        let (label, sizes) = self.inside_components();
        let Some((best, _)) = sizes
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))
        else {
            return Vec::new();
        };
        (0..label.len())
            .filter(|&i| label[i] != u32::MAX && label[i] != best as u32)
            .collect()
    }

    /// Keeps only the largest 6-connected set of inside samples (ties: the
    /// one reached first in sample order); every other inside sample becomes
    /// a small positive value. Returns how many inside samples were kept.
    pub fn keep_largest_component(&mut self) -> usize {
        let minor = self.minor_components();
        let tiny = (0.5 * self.voxel_size_m) as f32;
        for &i in &minor {
            self.values[i] = tiny;
        }
        self.inside_count()
    }

    /// Fills enclosed cavities: outside (non-negative) samples not
    /// 6-connected to the grid border become a small negative value. Returns
    /// how many were filled. A printed or cast solid has no sealed voids.
    pub fn fill_cavities(&mut self) -> usize {
        let [nx, ny, nz] = self.dims;
        let mut reached = vec![false; self.values.len()];
        let mut stack = Vec::new();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    if x == 0 || y == 0 || z == 0 || x + 1 == nx || y + 1 == ny || z + 1 == nz {
                        let i = x + nx * (y + ny * z);
                        if self.values[i] >= 0.0 && !reached[i] {
                            reached[i] = true;
                            stack.push(i);
                        }
                    }
                }
            }
        }
        while let Some(i) = stack.pop() {
            for j in face_neighbours(i, nx, ny, nz).into_iter().flatten() {
                if !reached[j] && self.values[j] >= 0.0 {
                    reached[j] = true;
                    stack.push(j);
                }
            }
        }
        let tiny = -(0.5 * self.voxel_size_m) as f32;
        let mut filled = 0;
        for (v, r) in self.values.iter_mut().zip(&reached) {
            if *v >= 0.0 && !r {
                *v = tiny;
                filled += 1;
            }
        }
        filled
    }

    /// Forces the outermost layer of samples positive (closes the surface).
    pub fn close_border(&mut self) {
        let [nx, ny, nz] = self.dims;
        let pos = self.voxel_size_m as f32;
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    if x == 0 || y == 0 || z == 0 || x + 1 == nx || y + 1 == ny || z + 1 == nz {
                        let i = x + nx * (y + ny * z);
                        self.values[i] = self.values[i].max(pos);
                    }
                }
            }
        }
    }

    /// Extracts the zero level set as a closed, outward-oriented mesh.
    pub fn extract(&mut self) -> Result<TriangleMesh, EarplugError> {
        self.close_border();
        // Samples at or within a hair of zero (as CSG of exact distances
        // makes at sharp features) put vertices on or a hair from a grid
        // corner, where the neighbouring cubes' triangles meet in slivers
        // that numerically cross. They move to a hair from zero on their own
        // side (exact zeros outward), so no sample changes side for the
        // callers that read the grid afterwards. The hair is a ten-thousandth
        // of a voxel, or more where the grid lies far from the origin: the
        // vertices nearest to one another (two near one corner, about a hair
        // apart) must stay apart when written as f32 millimetres (STL, 3MF),
        // whose spacing is 30 nm half a metre out, where a robot scan's world
        // puts the ear; at 25 nm two such vertices became one in an STL of a
        // plug, which then read back with two non-manifold edges.
        let far_m = (0..3)
            .map(|k| {
                self.origin[k]
                    .abs()
                    .max((self.origin[k] + self.dims[k] as f64 * self.voxel_size_m).abs())
            })
            .fold(0.0f64, f64::max);
        let hair = (1e-4 * self.voxel_size_m).max(32.0 * f64::from(f32::EPSILON) * far_m) as f32;
        for v in &mut self.values {
            if *v == 0.0 {
                *v = hair;
            } else if v.abs() < hair {
                *v = hair.copysign(*v);
            }
        }
        Ok(f2e_surface::marching_cubes_dense(
            &self.values,
            self.dims,
            self.origin,
            self.voxel_size_m,
            0.0,
        )?)
    }
}

/// The up to six face neighbours of flat sample index `i` in an
/// `nx × ny × nz` grid (x fastest), `None` past the grid's faces.
pub(crate) fn face_neighbours(i: usize, nx: usize, ny: usize, nz: usize) -> [Option<usize>; 6] {
    let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
    [
        (x > 0).then(|| i - 1),
        (x + 1 < nx).then(|| i + 1),
        (y > 0).then(|| i - nx),
        (y + 1 < ny).then(|| i + nx),
        (z > 0).then(|| i - nx * ny),
        (z + 1 < nz).then(|| i + nx * ny),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hollow ball (shell between radii 2 and 4 mm): the sealed void is
    /// filled, the outside is not, and the surface becomes one component.
    #[test]
    fn sealed_voids_are_filled() {
        let shell = |p: &Vec3| (p.norm() - 3e-3).abs() - 1e-3;
        let (lo, hi) = (Vec3::repeat(-5e-3), Vec3::repeat(5e-3));
        let mut g = SdfGrid::sample(&lo, &hi, 0.5e-3, 1, shell).unwrap();
        let before = g.inside_count();
        let filled = g.fill_cavities();
        // The void is the ball of radius 2 mm: (4/3)π(2 mm)³ / (0.5 mm)³ ≈ 268 samples.
        assert!((200..340).contains(&filled), "filled {filled}");
        assert_eq!(g.inside_count(), before + filled);
        let centre = g.nearest_index(&Vec3::zeros()).unwrap();
        assert!(g.values[centre] < 0.0);
        let corner = g.nearest_index(&Vec3::repeat(4.9e-3)).unwrap();
        assert!(g.values[corner] > 0.0);
        let mesh = g.extract().unwrap();
        assert_eq!(f2e_geom::mesh_checks::check_mesh(&mesh).components, 1);
    }

    /// Two balls joined by nothing: the larger is kept, whatever the
    /// sample order; the smaller's samples turn outside.
    #[test]
    fn the_largest_component_is_kept() {
        let big = Vec3::new(2e-3, 0.0, 0.0);
        let small = Vec3::new(-3.5e-3, 0.0, 0.0);
        for flip in [1.0, -1.0] {
            let field = |p: &Vec3| {
                let p = Vec3::new(p.x * flip, p.y, p.z);
                ((p - big).norm() - 2.5e-3).min((p - small).norm() - 1e-3)
            };
            let (lo, hi) = (Vec3::repeat(-5e-3), Vec3::repeat(5e-3));
            let mut g = SdfGrid::sample(&lo, &hi, 0.25e-3, 1, field).unwrap();
            let before = g.inside_count();
            let kept = g.keep_largest_component();
            assert_eq!(g.inside_count(), kept);
            assert!(
                kept < before && kept > before * 9 / 10,
                "{kept} of {before}"
            );
            let centre = g.nearest_index(&Vec3::new(big.x * flip, 0.0, 0.0)).unwrap();
            let gone = g
                .nearest_index(&Vec3::new(small.x * flip, 0.0, 0.0))
                .unwrap();
            assert!(g.values[centre] < 0.0 && g.values[gone] > 0.0);
        }
    }

    /// Samples a hair from zero (as CSG of exact distances makes at sharp
    /// features) must not put marching-cubes vertices a hair apart.
    #[test]
    fn near_zero_samples_give_a_clean_surface() {
        let ball = |p: &Vec3| p.norm() - 3e-3;
        let (lo, hi) = (Vec3::repeat(-4e-3), Vec3::repeat(4e-3));
        let mut g = SdfGrid::sample(&lo, &hi, 0.5e-3, 1, ball).unwrap();
        let hair = (1e-9 * g.voxel_size_m) as f32;
        let mut moved = 0;
        for v in &mut g.values {
            if v.abs() < 0.15e-3 {
                *v = hair.copysign(*v);
                moved += 1;
            }
        }
        assert!(moved > 50, "moved {moved}");
        let mesh = g.extract().unwrap();
        let report = f2e_geom::mesh_checks::check_mesh(&mesh);
        assert!(report.is_solid(), "{}", report.failures());
        let mut closest = f64::INFINITY;
        for (i, a) in mesh.vertices.iter().enumerate() {
            for b in &mesh.vertices[i + 1..] {
                closest = closest.min((a - b).norm());
            }
        }
        assert!(
            closest > 1e-5 * g.voxel_size_m,
            "vertices {closest} m apart"
        );
    }
}
