//! Block-sparse normal equations `H δ = −g` on a faer sparse Cholesky.
//!
//! The sparsity pattern (upper triangle, compressed columns) follows the
//! factor graph: a block `(i, j)` exists when some factor touches both free
//! variables. It is built once per solve; the AMD ordering and the symbolic
//! factorisation are computed once and reused by every numeric factorisation
//! (each LM iteration and each damping retry).

use crate::error::SolverError;
use crate::problem::Problem;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use nalgebra::DMatrix;
use std::collections::{BTreeSet, HashMap};

/// Which variables are free and where their columns start.
#[derive(Clone, Debug)]
pub struct BlockLayout {
    /// For each variable of the problem: its block index if free.
    pub block_of_var: Vec<Option<usize>>,
    /// First scalar column of each block.
    pub offsets: Vec<usize>,
    /// Tangent dimension of each block.
    pub dims: Vec<usize>,
    /// Total number of scalar unknowns.
    pub n: usize,
}

impl BlockLayout {
    /// The free variables of `problem` in index order.
    pub fn new(problem: &Problem) -> Result<Self, SolverError> {
        let mut block_of_var = vec![None; problem.num_variables()];
        let mut offsets = Vec::new();
        let mut dims = Vec::new();
        let mut n = 0;
        for (i, v) in problem.values.vars.iter().enumerate() {
            if problem.constant[i] {
                continue;
            }
            block_of_var[i] = Some(offsets.len());
            offsets.push(n);
            dims.push(v.dim());
            n += v.dim();
        }
        Ok(Self {
            block_of_var,
            offsets,
            dims,
            n,
        })
    }
}

/// The normal equations with a fixed pattern and a reusable factorisation.
pub struct SparseSystem {
    /// Layout of the unknowns.
    pub layout: BlockLayout,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Values of `H` (upper triangle).
    values: Vec<f64>,
    /// Position of each scalar diagonal entry in `values`.
    diag_pos: Vec<usize>,
    pair_prefix: HashMap<(usize, usize), usize>,
    diag_prefix: Vec<usize>,
    /// The gradient `g = Σ Jᵀ W ρ' r`.
    pub gradient: Vec<f64>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    damped: Vec<f64>,
    mem: MemBuffer,
    par: Par,
}

impl SparseSystem {
    /// Builds the pattern of `problem`'s active factors and analyses it.
    pub fn new(problem: &Problem, parallel: bool) -> Result<Self, SolverError> {
        let layout = BlockLayout::new(problem)?;
        let nb = layout.dims.len();
        // Upper neighbours of each block column.
        let mut upper: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); nb];
        for entry in problem.factors.iter().filter(|f| f.active) {
            let blocks: Vec<usize> = entry
                .factor
                .keys()
                .iter()
                .filter_map(|k| layout.block_of_var.get(k.0).copied().flatten())
                .collect();
            for &a in &blocks {
                for &b in &blocks {
                    if a < b {
                        upper[b].insert(a);
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(layout.n + 1);
        let mut row_idx = Vec::new();
        let mut pair_prefix = HashMap::new();
        let mut diag_prefix = vec![0; nb];
        let mut diag_pos = vec![0; layout.n];
        col_ptr.push(0);
        for j in 0..nb {
            let mut prefix = 0;
            for &i in &upper[j] {
                pair_prefix.insert((i, j), prefix);
                prefix += layout.dims[i];
            }
            diag_prefix[j] = prefix;
            for c in 0..layout.dims[j] {
                for &i in &upper[j] {
                    row_idx.extend(layout.offsets[i]..layout.offsets[i] + layout.dims[i]);
                }
                row_idx.extend(layout.offsets[j]..=layout.offsets[j] + c);
                diag_pos[layout.offsets[j] + c] = row_idx.len() - 1;
                col_ptr.push(row_idx.len());
            }
        }
        let par = if parallel { Par::rayon(0) } else { Par::Seq };
        let symbolic = {
            let sym =
                SymbolicSparseColMatRef::new_checked(layout.n, layout.n, &col_ptr, None, &row_idx);
            factorize_symbolic_cholesky(
                sym,
                Side::Upper,
                SymmetricOrdering::Amd,
                CholeskySymbolicParams::default(),
            )
            .map_err(|e| SolverError::Singular(format!("symbolic analysis failed: {e:?}")))?
        };
        let req = symbolic
            .factorize_numeric_llt_scratch::<f64>(par, Default::default())
            .or(symbolic.solve_in_place_scratch::<f64>(1, par));
        let mem = MemBuffer::try_new(req)
            .map_err(|_| SolverError::Singular("out of memory for the factorisation".into()))?;
        let nnz = row_idx.len();
        Ok(Self {
            l_values: vec![0.0; symbolic.len_val()],
            symbolic,
            values: vec![0.0; nnz],
            damped: vec![0.0; nnz],
            gradient: vec![0.0; layout.n],
            diag_pos,
            pair_prefix,
            diag_prefix,
            col_ptr,
            row_idx,
            layout,
            mem,
            par,
        })
    }

    /// Zeroes `H` and `g`.
    pub fn clear(&mut self) {
        self.values.fill(0.0);
        self.gradient.fill(0.0);
    }

    /// Adds `m` (rows of block `bi`, columns of block `bj`) to `H`.
    pub fn add_block(&mut self, bi: usize, bj: usize, m: &DMatrix<f64>) {
        use std::cmp::Ordering;
        match bi.cmp(&bj) {
            Ordering::Less => {
                let Some(&prefix) = self.pair_prefix.get(&(bi, bj)) else {
                    debug_assert!(false, "block ({bi},{bj}) not in the pattern");
                    return;
                };
                let off = self.layout.offsets[bj];
                for c in 0..m.ncols() {
                    let base = self.col_ptr[off + c] + prefix;
                    for r in 0..m.nrows() {
                        self.values[base + r] += m[(r, c)];
                    }
                }
            }
            Ordering::Greater => self.add_block(bj, bi, &m.transpose()),
            Ordering::Equal => {
                let off = self.layout.offsets[bj];
                let prefix = self.diag_prefix[bj];
                for c in 0..m.ncols() {
                    let base = self.col_ptr[off + c] + prefix;
                    for r in 0..=c {
                        self.values[base + r] += m[(r, c)];
                    }
                }
            }
        }
    }

    /// Adds `v` to the gradient of block `b`.
    pub fn add_gradient(&mut self, b: usize, v: &[f64]) {
        let off = self.layout.offsets[b];
        for (g, x) in self.gradient[off..off + v.len()].iter_mut().zip(v) {
            *g += x;
        }
    }

    /// The diagonal of `H`.
    pub fn diagonal(&self) -> Vec<f64> {
        self.diag_pos.iter().map(|&p| self.values[p]).collect()
    }

    /// Solves `(H + diag(damping)) x = rhs`; `None` if not positive definite.
    pub fn solve_damped(&mut self, damping: &[f64], rhs: &[f64]) -> Option<Vec<f64>> {
        self.solve_damped_many(damping, std::slice::from_ref(&rhs))?
            .pop()
    }

    /// Solves `(H + diag(damping)) x = b` for each `b` of `rhs` with one
    /// factorisation; `None` if not positive definite or a solution is not
    /// finite.
    pub fn solve_damped_many(&mut self, damping: &[f64], rhs: &[&[f64]]) -> Option<Vec<Vec<f64>>> {
        self.damped.copy_from_slice(&self.values);
        for (&p, &d) in self.diag_pos.iter().zip(damping) {
            self.damped[p] += d;
        }
        let sym = SymbolicSparseColMatRef::new_checked(
            self.layout.n,
            self.layout.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        let a = SparseColMatRef::new(sym, &self.damped);
        let stack = MemStack::new(&mut self.mem);
        self.symbolic
            .factorize_numeric_llt(
                &mut self.l_values,
                a,
                Side::Upper,
                LltRegularization::default(),
                self.par,
                stack,
                Default::default(),
            )
            .ok()?;
        let llt = LltRef::new(&self.symbolic, &self.l_values);
        let mut out = Vec::with_capacity(rhs.len());
        for b in rhs {
            let mut x = b.to_vec();
            let n = x.len();
            llt.solve_in_place_with_conj(
                Conj::No,
                MatMut::from_column_major_slice_mut(&mut x, n, 1),
                self.par,
                MemStack::new(&mut self.mem),
            );
            if !x.iter().all(|v| v.is_finite()) {
                return None;
            }
            out.push(x);
        }
        Some(out)
    }

    /// Number of stored non-zeros of the upper triangle of `H`.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }
}
