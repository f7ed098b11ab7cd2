//! Feature matching in 33-D: each source descriptor's nearest target
//! descriptor (and, with the mutual filter, only pairs that are each other's
//! nearest), as Open3D's `RegistrationRANSACBasedOnFeatureMatching` does.
//!
//! Exact brute force, written as a blocked matrix product
//! `‖s − t‖² = ‖s‖² + ‖t‖² − 2 sᵀt` so the inner loop is a SIMD `sgemm`
//! (nalgebra → matrixmultiply); blocks of source rows run in parallel with
//! rayon and are reduced in a fixed order, so the result is deterministic.

use crate::fpfh::{FPFH_DIM, Fpfh};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Source rows per block of the distance matrix.
const BLOCK_ROWS: usize = 256;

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

fn to_matrix(f: &Fpfh) -> (DMatrix<f32>, Vec<f32>) {
    let m = DMatrix::from_fn(FPFH_DIM, f.len(), |r, c| f.0[c][r]);
    let norms = f.0.iter().map(|h| h.iter().map(|x| x * x).sum()).collect();
    (m, norms)
}

fn better(a: (f32, u32), b: (f32, u32)) -> bool {
    a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
}

fn nearest_both_ways(source: &Fpfh, target: &Fpfh) -> Nearest {
    let (s, s_norm) = to_matrix(source);
    let (t, t_norm) = to_matrix(target);
    let nt = target.len();
    let blocks: Vec<BlockBest> = (0..source.len())
        .step_by(BLOCK_ROWS)
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|start| {
            let rows = BLOCK_ROWS.min(source.len() - start);
            let sb = s.columns(start, rows);
            // (rows x nt) = sbᵀ t
            let dots = sb.tr_mul(&t);
            let mut row_best = vec![(f32::INFINITY, u32::MAX); rows];
            let mut col_best = vec![(f32::INFINITY, u32::MAX); nt];
            for j in 0..nt {
                let col = dots.column(j);
                for r in 0..rows {
                    let d = (s_norm[start + r] + t_norm[j] - 2.0 * col[r]).max(0.0);
                    if better((d, j as u32), row_best[r]) {
                        row_best[r] = (d, j as u32);
                    }
                    if better((d, (start + r) as u32), col_best[j]) {
                        col_best[j] = (d, (start + r) as u32);
                    }
                }
            }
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
