//! The PPE solved across ranks (domain decomposition, issue 17): BiCGSTAB ([`bicgstab_in`]) on
//! the owned rows of every rank, with global reductions and a halo exchange of the operator's
//! input.
//!
//! # The vectors
//! A rank holds its owned particles `0..n_owned` and the halo copies after them (exchange.rs's
//! [`Halo`]); its PPE system is assembled over that local set, in any order of it (the solver
//! sorts the set by cell: `at[k]` is the system row of particle k). Every Krylov vector holds
//! the owned rows only, in the order `0..n_owned`; the global vector is the concatenation of the
//! ranks' owned rows in rank order, which for a Morton-key partition (partition.rs) is the
//! one-rank order of the particles.
//!
//! - Inner products and norms: [`GlobalSums`], the [`Reductions`] of `comm::BlockLayout`:
//!   sum_i a_i b_i over the whole line, bit-identical to `reduce`'s sum of the one-rank vector
//!   for any split. So on N ranks BiCGSTAB takes the one-rank iterates up to the rounding of the
//!   matrix-vector product and the preconditioner, and where both are the one-rank ones (the
//!   owned rows equal the global rows bit for bit and Jacobi), the same bits.
//! - Matrix-vector product: [`DistributedPpe`]. (A x)_i for an owned row i reads x_j of its
//!   neighbours (fluid rows: sum_j L_ij (x_i - x_j) form of `ppe.rs`; wall rows: the marker's
//!   fluid neighbours), some of them halo copies, so the product first copies x into the
//!   local set's layout and overwrites the copies with their owners' values
//!   ([`Halo::refresh_f64`], one all-to-all), then evaluates `PpeSystem::row_times` of the owned
//!   rows. The halo covers every neighbour of an owned row and of an owned wall's marker
//!   (halo.rs), so each owned row reads the values it reads on one rank.
//!
//! # The rows of a rank
//! A rank assembles over its owned particles and halo copies sorted in the cells of the whole
//! set (`CellGrid::sort_order_at` / `build_at` with the `halo::CellGeometry` origin): the local
//! order is then a subsequence of the one-rank order, every neighbour row comes out in the
//! one-rank order, and the owned rows equal the one-rank rows bit for bit (the tests check
//! kind, diagonal, right-hand side and every off-diagonal by particle id), provided that what
//! the rows read at a copy is its owner's value. That includes fields that a copy cannot
//! compute itself because its own neighbourhood reaches beyond the halo: rho and the
//! free-surface flags, the mirrored u^n, u* and the mirrored u* (refreshed from the owners
//! before the next operator reads them; without the u refreshes 104 of the 1962 rows of the
//! test tank on 2 ranks had another <div u*>). The wall rows' `Markers::bulk` flag reads the
//! kernel sums of the marker's fluid neighbours, i.e. their neighbours too; it came out the
//! same on every split of the test tank. The step on a rank (ranks.rs) takes all of these, and
//! the bulk flags' input, from the owners; its module doc lists every such field of the step.
//!
//! # Preconditioners
//! - Jacobi (`linalg::Jacobi::of` the [`DistributedPpe`]): the owned diagonal, local.
//! - Multigrid per rank ([`BlockJacobi`] around `multigrid::Multigrid`): each rank builds the
//!   aggregation hierarchy of its own system with the copies' rows made Dirichlet
//!   (`PpeSystem::keep_rows`) and applies it to its owned residual with zeros on the copies:
//!   M^-1 = diag(M_1^-1, ..., M_N^-1), block Jacobi across ranks. The couplings of owned rows
//!   to halo rows are left out of the preconditioner (they are homogeneous Dirichlet values in
//!   M_r), the operator keeps them. M is a fixed linear operator, so BiCGSTAB stays exact: the
//!   converged solution is that of the one-rank system to the solver tolerance; only the
//!   iteration count depends on N.
//!
//!   Why this form first: it needs no communication inside the preconditioner (the cycle is
//!   the one-rank code on the rank's rows, and a rank's coarse levels are its own), and it is
//!   already what the smoothers do (Jacobi is local). Its cost is that the coarse levels see
//!   the rank boundary as a Dirichlet boundary, so the smooth error modes that cross ranks are
//!   corrected by the Krylov iteration only and the iteration count grows with N: on the
//!   2D tank of the tests (1416 fluid rows) 8 iterations on 1 rank, 17, 22 and 24 on 2, 3 and
//!   4 ranks (Jacobi: 62 on any N). Leaving the cut couplings out of the diagonal as well (a
//!   Neumann instead of a Dirichlet cut) was no better (18, 23, 27).
//! - Multigrid across ranks ([`DistributedMultigrid`], `multigrid/across.rs`, issue 17): the
//!   first coarse level is the one-rank first level, assembled from every rank's owned rows
//!   (the aggregates are cells of a grid fixed by position, so every rank names them by the
//!   same key) and all-gathered; every rank runs the one-rank coarse levels and dense LU on it
//!   redundantly; the fine level keeps the per-rank Jacobi smoothing of the owned rows after a
//!   halo refresh. Two collectives per application (the halo refresh of the smoothed z, the
//!   all-gather of the coarse residual), eight in the set-up. On one rank it is the one-rank
//!   multigrid bit for bit; on N ranks its iteration count is the one-rank count (the tests:
//!   8 on 1-4 ranks on the tank above).

use crate::comm::{BlockLayout, Comm};
use crate::exchange::Halo;
use crate::linalg::{LinearOperator, Preconditioner, Reductions};
use crate::ppe::PpeSystem;
use rayon::prelude::*;
use std::sync::Mutex;

pub use crate::linalg::bicgstab_in;
pub use crate::multigrid::DistributedMultigrid;

/// The inner products of the owned rows of every rank, global and bit-identical to the
/// one-rank `reduce` sums ([`BlockLayout`]). Each call is a collective (one all-gather).
pub struct GlobalSums<'a> {
    layout: BlockLayout,
    comm: &'a dyn Comm,
}

impl<'a> GlobalSums<'a> {
    /// The sums of `n_owned` rows on this rank (one all-gather of the lengths: a collective).
    pub fn new(comm: &'a dyn Comm, n_owned: usize) -> GlobalSums<'a> {
        GlobalSums {
            layout: BlockLayout::new(comm, n_owned),
            comm,
        }
    }

    /// The global line of the owned rows.
    pub fn layout(&self) -> &BlockLayout {
        &self.layout
    }
}

impl Reductions for GlobalSums<'_> {
    fn dot(&self, a: &[f64], b: &[f64]) -> f64 {
        debug_assert_eq!(a.len(), b.len());
        self.layout.sum(self.comm, |i| a[i] * b[i])
    }

    fn dot2(&self, t: &[f64], r: &[f64]) -> (f64, f64) {
        debug_assert_eq!(t.len(), r.len());
        let [tt, tr] = self
            .layout
            .sum_array(self.comm, |i| [t[i] * t[i], t[i] * r[i]]);
        (tt, tr)
    }

    /// The update, then the two sums of the updated r: the terms and their order are those of
    /// `reduce::update_and_dots`, which fuses both into one pass on one rank.
    fn update_and_dots(
        &self,
        a: f64,
        y: &[f64],
        v: &[f64],
        x: &mut [f64],
        r: &mut [f64],
        w: &[f64],
    ) -> (f64, f64) {
        x.par_iter_mut()
            .zip(r.par_iter_mut())
            .zip(y.par_iter().zip(v.par_iter()))
            .with_min_len(4096)
            .for_each(|((x, r), (y, v))| {
                *x += a * y;
                *r -= a * v;
            });
        let r = &*r;
        let [rr, wr] = self
            .layout
            .sum_array(self.comm, |i| [r[i] * r[i], w[i] * r[i]]);
        (rr, wr)
    }
}

/// Scratch of one product: the input in the halo's layout, and in the system's order.
struct Work {
    halo_order: Vec<f64>,
    system_order: Vec<f64>,
}

/// The PPE of one rank as an operator on its owned rows (module doc): y = (A x)_owned, with x's
/// halo entries refreshed from their owners first. `apply` is a collective.
pub struct DistributedPpe<'a> {
    sys: &'a PpeSystem<'a>,
    halo: &'a Halo,
    comm: &'a dyn Comm,
    at: Vec<usize>,
    /// `at` is the identity: no reordering.
    identity: bool,
    work: Mutex<Work>,
}

impl<'a> DistributedPpe<'a> {
    /// The operator of `sys`, assembled over this rank's set (owned particles `0..n_owned`
    /// then the copies of `halo`), `at[k]` the row of `sys` of particle k of that set (a
    /// permutation; the identity if the system is in the set's order).
    pub fn new(
        sys: &'a PpeSystem<'a>,
        halo: &'a Halo,
        comm: &'a dyn Comm,
        at: Vec<usize>,
    ) -> DistributedPpe<'a> {
        let n = halo.n_owned() + halo.n_halo();
        assert_eq!(sys.rows.len(), n, "a system of another particle set");
        assert_eq!(at.len(), n, "one row per particle");
        let mut seen = vec![false; n];
        for &s in &at {
            assert!(s < n && !seen[s], "`at` is not a permutation");
            seen[s] = true;
        }
        let identity = at.iter().enumerate().all(|(k, &s)| k == s);
        let work = Work {
            halo_order: vec![0.0; n],
            system_order: if identity { Vec::new() } else { vec![0.0; n] },
        };
        DistributedPpe {
            sys,
            halo,
            comm,
            at,
            identity,
            work: Mutex::new(work),
        }
    }

    /// Number of owned rows (the length of every Krylov vector).
    pub fn n_owned(&self) -> usize {
        self.halo.n_owned()
    }

    /// The system row of each particle of the local set.
    pub fn at(&self) -> &[usize] {
        &self.at
    }

    /// The owned entries of `v` (one per system row), in owned order: `v[at[k]]`, k < n_owned.
    pub fn owned_of(&self, v: &[f64]) -> Vec<f64> {
        assert_eq!(v.len(), self.at.len());
        self.at[..self.n_owned()].iter().map(|&s| v[s]).collect()
    }

    /// The right-hand side of the owned rows.
    pub fn rhs(&self) -> Vec<f64> {
        self.owned_of(&self.sys.rhs)
    }
}

impl LinearOperator for DistributedPpe<'_> {
    fn n_rows(&self) -> usize {
        self.n_owned()
    }

    fn apply(&self, x: &[f64], y: &mut [f64]) {
        let n_owned = self.n_owned();
        assert_eq!((x.len(), y.len()), (n_owned, n_owned));
        let mut guard = self.work.lock().unwrap_or_else(|e| e.into_inner());
        let Work {
            halo_order,
            system_order,
        } = &mut *guard;
        halo_order[..n_owned].copy_from_slice(x);
        self.halo.refresh_f64(self.comm, halo_order);
        let input: &[f64] = if self.identity {
            halo_order
        } else {
            for (k, &s) in self.at.iter().enumerate() {
                system_order[s] = halo_order[k];
            }
            system_order
        };
        let (sys, at) = (self.sys, &self.at);
        y.par_iter_mut()
            .enumerate()
            .with_min_len(512)
            .for_each(|(k, y)| *y = sys.row_times(at[k], input));
    }

    fn diagonal(&self) -> Vec<f64> {
        self.owned_of(&self.sys.diag)
    }
}

/// A preconditioner of a rank's whole local system (e.g. the multigrid of that system with the
/// copies' rows made Dirichlet, `PpeSystem::keep_rows`) applied to the owned rows only: the
/// owned residual with zeros on the copies in, the owned entries out. Across ranks this is
/// block Jacobi (module doc); no communication.
pub struct BlockJacobi<'a> {
    inner: &'a dyn Preconditioner,
    /// The system rows of the owned particles, in owned order.
    owned: Vec<usize>,
    work: Mutex<(Vec<f64>, Vec<f64>)>,
}

impl<'a> BlockJacobi<'a> {
    /// `inner` on the rows of `op`'s system.
    pub fn new(inner: &'a dyn Preconditioner, op: &DistributedPpe) -> BlockJacobi<'a> {
        let n = op.at.len();
        BlockJacobi {
            inner,
            owned: op.at[..op.n_owned()].to_vec(),
            work: Mutex::new((vec![0.0; n], vec![0.0; n])),
        }
    }
}

impl Preconditioner for BlockJacobi<'_> {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        assert_eq!((r.len(), z.len()), (self.owned.len(), self.owned.len()));
        let mut guard = self.work.lock().unwrap_or_else(|e| e.into_inner());
        let (rs, zs) = &mut *guard;
        rs.iter_mut().for_each(|v| *v = 0.0);
        for (k, &s) in self.owned.iter().enumerate() {
            rs[s] = r[k];
        }
        self.inner.apply(rs, zs);
        z.par_iter_mut()
            .zip(self.owned.par_iter())
            .for_each(|(z, &s)| *z = zs[s]);
    }
}

#[cfg(test)]
mod tests;
