//! Feature matching in 33-D: each source descriptor's nearest target
//! descriptor (and, with the mutual filter, only pairs that are each other's
//! nearest), as Open3D's `RegistrationRANSACBasedOnFeatureMatching` does.
//!
//! Exact brute force, written as a blocked matrix product
//! `‖s − t‖² = ‖s‖² + ‖t‖² − 2 sᵀt`: each tile of dot products is one
//! `sgemm` (nalgebra's `gemm` hands dynamic f32 matrices to matrixmultiply,
//! which picks AVX/FMA kernels at run time), small enough to stay in cache
//! while the row and column minima are taken from it. Blocks of source rows
//! run in parallel with rayon and are reduced in a fixed order, so the result
//! is deterministic.

use crate::fpfh::{FPFH_DIM, Fpfh};
use nalgebra::{DMatrix, DMatrixViewMut};
use rayon::prelude::*;

/// Source rows per parallel block of the distance matrix.
const BLOCK_ROWS: usize = 256;

/// Target columns per tile of one block (a tile of `BLOCK_ROWS x TILE_COLS`
/// f32 dot products, 512 KiB, stays in L2).
const TILE_COLS: usize = 512;

/// Lanes of the running minimum over a tile column (lets the loop vectorise).
const LANES: usize = 8;

/// A putative match: source point index, target point index.
pub type Correspondence = (u32, u32);

/// Best `(distance², index)` per row and per column of one block.
type BlockBest = (Vec<(f32, u32)>, Vec<(f32, u32)>);

/// The best `(distance², index)` per row of source and per column of target.
struct Nearest {
    source_to_target: Vec<(f32, u32)>,
    target_to_source: Vec<(f32, u32)>,
}

/// Nearest-descriptor correspondences from `source` to `target`, sorted by
/// source index. With `mutual`, only pairs that are nearest both ways.
/// Ties go to the lower index. Empty if either side is empty.
pub fn match_features(source: &Fpfh, target: &Fpfh, mutual: bool) -> Vec<Correspondence> {
    if source.is_empty() || target.is_empty() {
        return Vec::new();
    }
    let nearest = nearest_both_ways(source, target);
    nearest
        .source_to_target
        .iter()
        .enumerate()
        .filter(|&(i, &(_, j))| !mutual || nearest.target_to_source[j as usize].1 == i as u32)
        .map(|(i, &(_, j))| (i as u32, j))
        .collect()
}

/// Descriptors as the columns (`by_column`) or rows of a matrix, and their squared norms.
fn to_matrix(f: &Fpfh, by_column: bool) -> (DMatrix<f32>, Vec<f32>) {
    let m = if by_column {
        DMatrix::from_fn(FPFH_DIM, f.len(), |r, c| f.0[c][r])
    } else {
        DMatrix::from_fn(f.len(), FPFH_DIM, |r, c| f.0[r][c])
    };
    let norms = f.0.iter().map(|h| h.iter().map(|x| x * x).sum()).collect();
    (m, norms)
}

fn better(a: (f32, u32), b: (f32, u32)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

fn nearest_both_ways(source: &Fpfh, target: &Fpfh) -> Nearest {
    // Source descriptors as rows, target descriptors as columns: each tile
    // is (block rows x tile columns) = s_block · t_tile.
    let (s, s_norm) = to_matrix(source, false);
    let (t, t_norm) = to_matrix(target, true);
    let nt = target.len();
    let blocks: Vec<BlockBest> = (0..source.len())
        .step_by(BLOCK_ROWS)
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|start| {
            let rows = BLOCK_ROWS.min(source.len() - start);
            let sb = s.rows(start, rows);
            let sn = &s_norm[start..start + rows];
            let mut tile = vec![0.0f32; rows * TILE_COLS.min(nt)];
            let mut row_d = vec![f32::INFINITY; rows];
            let mut row_j = vec![u32::MAX; rows];
            let mut col_best = Vec::with_capacity(nt);
            for j0 in (0..nt).step_by(TILE_COLS) {
                let cols = TILE_COLS.min(nt - j0);
                let dots = &mut tile[..rows * cols];
                DMatrixViewMut::from_slice(dots, rows, cols).gemm(
                    1.0,
                    &sb,
                    &t.columns(j0, cols),
                    0.0,
                );
                for (c, col) in dots.chunks_exact_mut(rows).enumerate() {
                    let j = (j0 + c) as u32;
                    distances_into_rows(col, sn, t_norm[j0 + c], j, &mut row_d, &mut row_j);
                    let (d, r) = argmin(col);
                    col_best.push((d, (start + r) as u32));
                }
            }
            let row_best = row_d.into_iter().zip(row_j).collect();
            (row_best, col_best)
        })
        .collect();
    let mut source_to_target = Vec::with_capacity(source.len());
    let mut target_to_source = vec![(f32::INFINITY, u32::MAX); nt];
    for (rows, cols) in blocks {
        source_to_target.extend(rows);
        for (acc, c) in target_to_source.iter_mut().zip(cols) {
            if better(c, *acc) {
                *acc = c;
            }
        }
    }
    Nearest {
        source_to_target,
        target_to_source,
    }
}

/// Turns one tile column of dot products `sᵣ · t_j` into squared distances
/// (in place) and keeps each row's best target; columns come in increasing
/// `j`, so a strict `<` leaves ties with the lower index.
fn distances_into_rows(
    col: &mut [f32],
    s_norm: &[f32],
    t_norm: f32,
    j: u32,
    row_d: &mut [f32],
    row_j: &mut [u32],
) {
    for (((x, sn), bd), bj) in col.iter_mut().zip(s_norm).zip(row_d).zip(row_j) {
        let d = (sn + t_norm - 2.0 * *x).max(0.0);
        *x = d;
        let closer = d < *bd;
        *bd = if closer { d } else { *bd };
        *bj = if closer { j } else { *bj };
    }
}

/// The smallest value of `v` and its first position (`v` not empty, no NaN).
fn argmin(v: &[f32]) -> (f32, usize) {
    let mut lanes = [f32::INFINITY; LANES];
    let mut chunks = v.chunks_exact(LANES);
    for c in &mut chunks {
        for (m, x) in lanes.iter_mut().zip(c) {
            *m = if *x < *m { *x } else { *m };
        }
    }
    let mut min = lanes.iter().copied().fold(f32::INFINITY, f32::min);
    for x in chunks.remainder() {
        min = if *x < min { *x } else { min };
    }
    let at = v.iter().position(|x| *x == min).unwrap_or(0);
    (min, at)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random_features(n: usize, seed: u64) -> Fpfh {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        Fpfh(
            (0..n)
                .map(|_| std::array::from_fn(|_| rng.random_range(0.0..50.0)))
                .collect(),
        )
    }

    fn brute(a: &[f32; FPFH_DIM], set: &Fpfh) -> u32 {
        let mut best = (f64::INFINITY, 0u32);
        for (j, b) in set.0.iter().enumerate() {
            let d: f64 = a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum();
            if d < best.0 {
                best = (d, j as u32);
            }
        }
        best.1
    }

    #[test]
    fn agrees_with_a_plain_loop() {
        let s = random_features(700, 1);
        let t = random_features(300, 2);
        let all = match_features(&s, &t, false);
        assert_eq!(all.len(), 700);
        for &(i, j) in &all {
            assert_eq!(j, brute(&s.0[i as usize], &t), "source {i}");
        }
        let mutual = match_features(&s, &t, true);
        assert!(!mutual.is_empty() && mutual.len() < 300);
        for &(i, j) in &mutual {
            assert_eq!(brute(&t.0[j as usize], &s), i);
        }
        assert!(match_features(&Fpfh::default(), &t, true).is_empty());
    }
}
