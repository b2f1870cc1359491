//! Coarse-level matrices of the multigrid (`mod.rs`): the Galerkin product with a sparse
//! accumulator, CSR storage and the product of a row, and the dense LU of the coarsest level.

use super::{chunk_len, Transfer};
use crate::ppe::gather_dot;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Rows of a chunk of a coarse matrix: off-diagonal counts, columns, values, diagonals.
type CsrChunk = (Vec<usize>, Vec<u32>, Vec<f32>, Vec<f64>);

/// Sparse accumulator (Gilbert, Moler & Schreiber 1992) of one coarse row: dense sums over the
/// coarse columns, the columns touched in the order first met.
pub(super) struct Accumulator {
    sum: Vec<f64>,
    seen: Vec<bool>,
    touched: Vec<u32>,
}

impl Accumulator {
    pub(super) fn new(n: usize) -> Accumulator {
        Accumulator {
            sum: vec![0.0; n],
            seen: vec![false; n],
            touched: Vec::new(),
        }
    }

    /// Add v to column j of the current row.
    #[inline]
    pub(super) fn push(&mut self, j: u32, v: f64) {
        let ju = j as usize;
        if !self.seen[ju] {
            self.seen[ju] = true;
            self.touched.push(j);
        }
        self.sum[ju] += v;
    }

    /// Visit the current row's (column, sum) in the order first met, and clear the row.
    pub(super) fn drain(&mut self, mut f: impl FnMut(u32, f64)) {
        for &j in &self.touched {
            let ju = j as usize;
            f(j, self.sum[ju]);
            self.sum[ju] = 0.0;
            self.seen[ju] = false;
        }
        self.touched.clear();
    }
}

/// A coarse matrix: off-diagonal entries in CSR (single precision, as on the fine level: the
/// preconditioner only has to be close) and the diagonal in f64.
#[derive(Serialize, Deserialize)]
pub(super) struct Csr {
    pub(super) off: Vec<usize>,
    pub(super) idx: Vec<u32>,
    pub(super) val: Vec<f32>,
    pub(super) diag: Vec<f64>,
}

impl Csr {
    pub(super) fn n(&self) -> usize {
        self.diag.len()
    }

    pub(super) fn row(&self, i: usize, x: &[f64]) -> f64 {
        let (a, b) = (self.off[i], self.off[i + 1]);
        self.diag[i] * x[i] + gather_dot(&self.val[a..b], &self.idx[a..b], x)
    }

    /// The Galerkin operator P^T A P for aggregates `t`, where `row_entries(i, push)` lists the
    /// entries (aggregate of the column, value) of fine row i, its diagonal included.
    pub(super) fn galerkin(
        t: &Transfer,
        row_entries: impl Fn(usize, &mut Accumulator) + Sync,
    ) -> Csr {
        let nc = t.n_coarse();
        let rows_per = chunk_len(nc);
        let chunks: Vec<CsrChunk> = (0..nc.div_ceil(rows_per))
            .into_par_iter()
            .map(|ch| {
                let mut acc = Accumulator::new(nc);
                let (mut len, mut idx, mut val, mut diag) = (vec![], vec![], vec![], vec![]);
                for c in ch * rows_per..((ch + 1) * rows_per).min(nc) {
                    let (a, b) = (t.off[c] as usize, t.off[c + 1] as usize);
                    for &i in &t.members[a..b] {
                        row_entries(i as usize, &mut acc);
                    }
                    // Columns stay in the order first met (fixed by the member and
                    // neighbour order), so the row sums of the SpMV are in a fixed order.
                    let mut d = 0.0;
                    let mut count = 0;
                    for &j in &acc.touched {
                        let j = j as usize;
                        if j == c {
                            d = acc.sum[j];
                        } else {
                            idx.push(j as u32);
                            val.push(acc.sum[j] as f32);
                            count += 1;
                        }
                        acc.sum[j] = 0.0;
                        acc.seen[j] = false;
                    }
                    acc.touched.clear();
                    len.push(count);
                    diag.push(d);
                }
                (len, idx, val, diag)
            })
            .collect();
        let mut off = Vec::with_capacity(nc + 1);
        off.push(0);
        let (mut idx, mut val, mut diag) = (vec![], vec![], Vec::with_capacity(nc));
        for (len, i, v, d) in chunks {
            for l in len {
                off.push(off.last().copied().unwrap_or(0) + l);
            }
            idx.extend(i);
            val.extend(v);
            diag.extend(d);
        }
        Csr {
            off,
            idx,
            val,
            diag,
        }
    }

    /// P^T A P of this matrix for aggregates `t`.
    pub(super) fn coarsen(&self, t: &Transfer) -> Csr {
        Csr::galerkin(t, |i, acc| {
            acc.push(t.agg[i], self.diag[i]);
            for k in self.off[i]..self.off[i + 1] {
                let j = self.idx[k] as usize;
                acc.push(t.agg[j], self.val[k] as f64);
            }
        })
    }
}

/// Dense LU with partial pivoting of the coarsest matrix (row-major).
#[derive(Serialize, Deserialize)]
pub(super) struct DenseLu {
    n: usize,
    lu: Vec<f64>,
    piv: Vec<usize>,
}

impl DenseLu {
    pub(super) fn of(a: &Csr) -> DenseLu {
        let n = a.n();
        let mut lu = vec![0.0; n * n];
        for i in 0..n {
            lu[i * n + i] = a.diag[i];
            for k in a.off[i]..a.off[i + 1] {
                lu[i * n + a.idx[k] as usize] += a.val[k] as f64;
            }
        }
        let scale = lu
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(f64::MIN_POSITIVE);
        let mut piv = vec![0; n];
        for k in 0..n {
            let p = (k..n)
                .max_by(|&x, &y| lu[x * n + k].abs().total_cmp(&lu[y * n + k].abs()))
                .unwrap_or(k);
            piv[k] = p;
            if p != k {
                for c in 0..n {
                    lu.swap(k * n + c, p * n + c);
                }
            }
            // A singular coarse matrix (a fluid region without a free surface) gets a tiny
            // regularisation: the preconditioner stays defined; the Krylov solve stays exact.
            if lu[k * n + k].abs() < 1e-12 * scale {
                lu[k * n + k] = 1e-12 * scale;
            }
            let d = lu[k * n + k];
            for r in k + 1..n {
                let f = lu[r * n + k] / d;
                lu[r * n + k] = f;
                if f != 0.0 {
                    for c in k + 1..n {
                        lu[r * n + c] -= f * lu[k * n + c];
                    }
                }
            }
        }
        DenseLu { n, lu, piv }
    }

    pub(super) fn solve(&self, b: &[f64], x: &mut [f64]) {
        let n = self.n;
        x.copy_from_slice(b);
        for k in 0..n {
            x.swap(k, self.piv[k]);
        }
        for r in 0..n {
            let s: f64 = (0..r).map(|c| self.lu[r * n + c] * x[c]).sum();
            x[r] -= s;
        }
        for r in (0..n).rev() {
            let s: f64 = (r + 1..n).map(|c| self.lu[r * n + c] * x[c]).sum();
            x[r] = (x[r] - s) / self.lu[r * n + r];
        }
    }
}
