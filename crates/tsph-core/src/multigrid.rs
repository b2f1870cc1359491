//! Aggregation multigrid preconditioner for the PPE on a hierarchy of lattice cells (roadmap 4;
//! method.md: "multigrid on the neighbour-search cells is what the same research group moved to
//! for large models (iteration counts grow with model size)").
//!
//! Written here because no maintained Rust crate offers algebraic multigrid for a matrix that
//! changes every step and whose rows are of three kinds (see `ppe.rs`); the construction is the
//! textbook unsmoothed (plain) aggregation AMG with geometric aggregates (Braess 1995, "Towards
//! algebraic multigrid for elliptic problems of second order", Computing 55; Vanek, Mandel &
//! Brezina 1996, Computing 56), used as a fixed linear preconditioner of BiCGSTAB.
//!
//! Levels.
//! - Fine level: the PPE itself (`PpeSystem`), unknowns = all particles. Only the fluid rows
//!   are aggregated: aggregate = the particles of one cell of edge 2 dx (2^d particles on the
//!   lattice). Dirichlet rows (p = 0) are not in any aggregate: their coarse value is 0, which is
//!   how the free-surface condition reaches the coarse levels.
//! - Wall (virtual-marker) rows p_d - sum_m w_dm p_m = b_d are eliminated: their prolongation is
//!   the marker interpolation of the fluid correction, P_w = W P_f. With P = [P_f; W P_f] the
//!   wall rows of A P vanish, so the Galerkin operator is A_1 = P_f^T (A_ff + A_fw W) P_f,
//!   i.e. the fluid-fluid coupling plus, for every fluid-wall pair (i, d), A_id w_dm to the
//!   aggregates of the marker's fluid neighbours m: the coarse levels see the Neumann walls.
//! - Coarser levels: 2^d cells of the level below (cell coordinates halved), A_{k+1} = P^T A_k P
//!   with piecewise-constant P, until at most `COARSEST` rows remain (dense LU there) or the
//!   aggregation stops reducing the size (then damped Jacobi sweeps on the last level).
//!
//! Cycle (one application per BiCGSTAB preconditioner call, zero initial guess). Fine level:
//! Jacobi pre-smoothing z = omega D^-1 r, residual, restriction by aggregate sums, coarse
//! correction, prolongation (fluid rows: the aggregate's value; wall rows: W of it), no
//! post-smoothing (a post-smoothing sweep cut the iterations by only ~5 % at 100 k and 1 M
//! particles for 50 % more fine-level products per iteration, docs/performance.md). Coarse
//! levels (1/8 of the work each): a W-cycle (cycle index `gamma` = 2): one Jacobi sweep, then
//! twice a coarse-grid correction followed by a sweep. The more accurate coarse solve is what
//! the plain aggregates need: at 1 M particles 9.7 -> 6.0 BiCGSTAB iterations for ~10 % more
//! work per iteration, with the correction scaled by 1.4 instead of 1.6 (1.3: 6.7 iterations).
//!
//! Reuse. The coarse part ([`Hierarchy`]) is built on the PPE of one step and may precondition
//! the next few (the solver decides when to rebuild, `step.rs`); [`Multigrid::new`] maps each
//! step's fluid rows onto its cells and rebuilds only the wall prolongation. The build is about
//! an eighth of a 1M step (the Galerkin product A_1 two thirds of it).
//!
//! Every loop has a fixed order, so the result does not depend on the thread count.

use crate::dim::Dim;
use crate::linalg::Preconditioner;
use crate::neighbours::{morton, CellGrid};
use crate::ppe::{gather_dot, PpeSystem, Row};
use crate::Vec3;
use rayon::prelude::*;
use std::sync::Mutex;

/// Not in any aggregate.
const NONE: u32 = u32::MAX;
/// The coarsest level is solved directly when it has at most this many rows.
const COARSEST: usize = 400;
/// A level is not coarsened further when aggregation keeps more than this fraction of its rows.
const MIN_REDUCTION: f64 = 0.6;
/// Damped Jacobi sweeps on a last level too large for the dense solve.
const LAST_LEVEL_SWEEPS: usize = 20;
/// Rows per chunk of the parallel loops that build CSR rows (at least).
const CHUNK: usize = 512;

/// Rows per chunk for `n` rows: about 8 chunks per thread (each chunk of the Galerkin product
/// allocates a dense accumulator over the coarse columns, so there should not be many more),
/// and at least [`CHUNK`]. Rows are computed independently, so the result does not depend on
/// the chunking.
fn chunk_len(n: usize) -> usize {
    n.div_ceil(8 * rayon::current_num_threads()).max(CHUNK)
}

/// Tunable constants of the cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultigridOptions {
    /// Jacobi damping omega (-).
    pub omega: f64,
    /// Scaling of the coarse-grid correction (-): > 1 compensates the too-stiff Galerkin
    /// operator of piecewise-constant aggregation (Braess 1995; Vanek et al. 1996).
    pub coarse_scale: f64,
    /// Cycle index on the coarse levels: coarse-grid corrections per visit (1: V-cycle, 2:
    /// W-cycle).
    pub gamma: usize,
}

impl Default for MultigridOptions {
    fn default() -> Self {
        MultigridOptions {
            omega: 1.0,
            coarse_scale: 1.4,
            gamma: 2,
        }
    }
}

/// Row -> aggregate map and its transpose (members of each aggregate, in row order).
struct Transfer {
    agg: Vec<u32>,
    off: Vec<u32>,
    members: Vec<u32>,
}

impl Transfer {
    fn n_coarse(&self) -> usize {
        self.off.len() - 1
    }

    /// Aggregates of the rows with a cell coordinate (`None`: not aggregated): the rows with
    /// equal coordinates form one aggregate. Returns the transfer and each aggregate's cell
    /// coordinate, aggregates in Morton order of the cells (so coarse rows close in space are
    /// close in memory). The caller halves the coordinates from one level to the next.
    fn of(coords: &[Option<[u32; 3]>]) -> (Transfer, Vec<[u32; 3]>) {
        let mut keyed: Vec<(u64, u32)> = coords
            .par_iter()
            .enumerate()
            .filter_map(|(i, c)| c.map(|c| (morton(c), i as u32)))
            .collect();
        keyed.par_sort_unstable();
        let mut agg = vec![NONE; coords.len()];
        let mut off = vec![0u32];
        let mut members = Vec::with_capacity(keyed.len());
        let mut ccoords = Vec::new();
        for (k, &(key, i)) in keyed.iter().enumerate() {
            if k == 0 || keyed[k - 1].0 != key {
                if k > 0 {
                    off.push(members.len() as u32);
                }
                ccoords.push(coords[i as usize].expect("aggregated rows have coordinates"));
            }
            agg[i as usize] = (off.len() - 1) as u32;
            members.push(i);
        }
        if !keyed.is_empty() {
            off.push(members.len() as u32);
        }
        (Transfer { agg, off, members }, ccoords)
    }

    /// The rows with a cell coordinate assigned to the aggregate of that cell among `keys`
    /// (the ascending Morton keys of an existing level's cells, so aggregate I is the cell
    /// `keys[I]`); a row whose cell is not there, or without a coordinate, is in no aggregate.
    /// Members in row order, as in [`Transfer::of`], so on the cells of the same step both
    /// give the same transfer.
    fn lookup(coords: &[Option<[u32; 3]>], keys: &[u64]) -> Transfer {
        let agg: Vec<u32> = coords
            .par_iter()
            .map(|c| {
                c.and_then(|c| keys.binary_search(&morton(c)).ok())
                    .map_or(NONE, |k| k as u32)
            })
            .collect();
        // Counting sort of the rows by aggregate.
        let mut off = vec![0u32; keys.len() + 1];
        for &a in &agg {
            if a != NONE {
                off[a as usize + 1] += 1;
            }
        }
        for k in 0..keys.len() {
            off[k + 1] += off[k];
        }
        let mut fill = off.clone();
        let mut members = vec![0u32; off[keys.len()] as usize];
        for (i, &a) in agg.iter().enumerate() {
            if a != NONE {
                members[fill[a as usize] as usize] = i as u32;
                fill[a as usize] += 1;
            }
        }
        Transfer { agg, off, members }
    }

    /// rc_I = sum of r over the members of I.
    fn restrict(&self, r: &[f64], rc: &mut [f64]) {
        rc.par_iter_mut().enumerate().for_each(|(c, v)| {
            let (a, b) = (self.off[c] as usize, self.off[c + 1] as usize);
            *v = self.members[a..b].iter().map(|&i| r[i as usize]).sum();
        });
    }
}

/// Rows of a chunk of a coarse matrix: off-diagonal counts, columns, values, diagonals.
type CsrChunk = (Vec<usize>, Vec<u32>, Vec<f32>, Vec<f64>);

/// Sparse accumulator (Gilbert, Moler & Schreiber 1992) of one coarse row: dense sums over the
/// coarse columns, the columns touched in the order first met.
struct Accumulator {
    sum: Vec<f64>,
    seen: Vec<bool>,
    touched: Vec<u32>,
}

impl Accumulator {
    fn new(n: usize) -> Accumulator {
        Accumulator {
            sum: vec![0.0; n],
            seen: vec![false; n],
            touched: Vec::new(),
        }
    }

    /// Add v to column j of the current row.
    #[inline]
    fn push(&mut self, j: u32, v: f64) {
        let ju = j as usize;
        if !self.seen[ju] {
            self.seen[ju] = true;
            self.touched.push(j);
        }
        self.sum[ju] += v;
    }
}

/// A coarse matrix: off-diagonal entries in CSR (single precision, as on the fine level: the
/// preconditioner only has to be close) and the diagonal in f64.
struct Csr {
    off: Vec<usize>,
    idx: Vec<u32>,
    val: Vec<f32>,
    diag: Vec<f64>,
}

impl Csr {
    fn n(&self) -> usize {
        self.diag.len()
    }

    fn row(&self, i: usize, x: &[f64]) -> f64 {
        let (a, b) = (self.off[i], self.off[i + 1]);
        self.diag[i] * x[i] + gather_dot(&self.val[a..b], &self.idx[a..b], x)
    }

    /// The Galerkin operator P^T A P for aggregates `t`, where `row_entries(i, push)` lists the
    /// entries (aggregate of the column, value) of fine row i, its diagonal included.
    fn galerkin(t: &Transfer, row_entries: impl Fn(usize, &mut Accumulator) + Sync) -> Csr {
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
    fn coarsen(&self, t: &Transfer) -> Csr {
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
struct DenseLu {
    n: usize,
    lu: Vec<f64>,
    piv: Vec<usize>,
}

impl DenseLu {
    fn of(a: &Csr) -> DenseLu {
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

    fn solve(&self, b: &[f64], x: &mut [f64]) {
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

/// The prolongation of the wall rows, W P_f: for wall row d and aggregate I, the sum of the
/// marker weights w_dm over the fluid rows m in I. CSR indexed by particle (empty rows for
/// fluid and Dirichlet rows); a marker's ~40 fluid neighbours fall into ~10 aggregates, so this
/// is also what makes the Galerkin product near walls cheap.
struct WallProlongation {
    off: Vec<u32>,
    agg: Vec<u32>,
    w: Vec<f64>,
}

impl WallProlongation {
    fn of(sys: &PpeSystem, fine: &Transfer) -> WallProlongation {
        let n = sys.rows.len();
        let m = sys.markers;
        let rows_per = chunk_len(n);
        let chunks: Vec<(Vec<u32>, Vec<u32>, Vec<f64>)> = (0..n.div_ceil(rows_per))
            .into_par_iter()
            .map(|ch| {
                let (mut len, mut agg, mut w) = (vec![], vec![], vec![]);
                let mut row: Vec<(u32, f64)> = Vec::new();
                for d in ch * rows_per..((ch + 1) * rows_per).min(n) {
                    row.clear();
                    if sys.rows[d] == Row::Wall {
                        for q in m.nl.off[d]..m.nl.off[d + 1] {
                            let c = fine.agg[m.nl.idx[q] as usize];
                            if c != NONE {
                                row.push((c, m.w[q]));
                            }
                        }
                        // Stable sort: equal aggregates keep their marker order, so the sums
                        // below are in a fixed order.
                        row.sort_by_key(|e| e.0);
                    }
                    let before = agg.len();
                    for &(c, v) in &row {
                        if agg.len() > before && agg.last() == Some(&c) {
                            *w.last_mut().expect("pushed with agg") += v;
                        } else {
                            agg.push(c);
                            w.push(v);
                        }
                    }
                    len.push((agg.len() - before) as u32);
                }
                (len, agg, w)
            })
            .collect();
        let mut off = Vec::with_capacity(n + 1);
        off.push(0u32);
        let (mut agg, mut w) = (vec![], vec![]);
        for (len, a, v) in chunks {
            for l in len {
                off.push(off.last().copied().unwrap_or(0) + l);
            }
            agg.extend(a);
            w.extend(v);
        }
        WallProlongation { off, agg, w }
    }

    /// (W P_f e)_d.
    fn at(&self, d: usize, e: &[f64]) -> f64 {
        let (a, b) = (self.off[d] as usize, self.off[d + 1] as usize);
        gather_dot(&self.w[a..b], &self.agg[a..b], e)
    }
}

/// One coarse level: its matrix and, unless it is the last, the aggregation to the next.
struct Level {
    a: Csr,
    down: Option<Transfer>,
}

enum LastSolve {
    Lu(DenseLu),
    Jacobi,
}

/// Work vectors of one cycle (per coarse level: right-hand side, solution, residual).
struct Work {
    fine_t: Vec<f64>,
    coarse: Vec<[Vec<f64>; 3]>,
}

/// The part of the multigrid that is kept for several steps: the aggregate cells of the first
/// coarse level (on a fixed grid), every coarse matrix and the coarsest solve. Each step's
/// fluid rows are assigned to the kept cells by their cell coordinate (a row in a cell the
/// hierarchy does not have gets no coarse correction, only the smoother) and the wall
/// prolongation is redone from that step's markers ([`Multigrid::new`]); the coarse matrices
/// stay those of the step of the build. A preconditioner only has to stay close to the
/// operator: particles move a fraction of a cell per step (docs/performance.md has the
/// iteration counts against the rebuild interval).
pub struct Hierarchy {
    origin: Vec3,
    cell: f64,
    dim: Dim,
    /// Morton keys of the first-level aggregate cells, ascending (= the coarse row order).
    keys: Vec<u64>,
    opts: MultigridOptions,
    levels: Vec<Level>,
    last: LastSolve,
}

impl Hierarchy {
    /// The hierarchy of `sys` for particles at `pos` with spacing `dx`.
    pub fn build(
        sys: &PpeSystem,
        pos: &[Vec3],
        dx: f64,
        dim: Dim,
        opts: MultigridOptions,
    ) -> Hierarchy {
        let rows = &sys.rows;
        // Aggregates: cells of edge 2 dx, the grid starting half a spacing below the lowest
        // particle (the neighbour grid's origin and coordinates, on this cell size). The walls
        // are the lowest particles and do not move, so the grid stays put between rebuilds.
        let cell = 2.0 * dx;
        let origin = CellGrid::origin_of(pos, 0.5 * dx);
        let coords = fluid_coords(sys, pos, origin, cell, dim);
        let (fine, mut ccoords) = Transfer::of(&coords);
        drop(coords);
        let keys: Vec<u64> = ccoords.iter().map(|&c| morton(c)).collect();
        let nl = sys.fluid_nl;
        let wall = WallProlongation::of(sys, &fine);
        // A_1 = P_f^T (A_ff + A_fw W) P_f (module comment).
        let a1 = Csr::galerkin(&fine, |i, acc| {
            acc.push(fine.agg[i], sys.diag[i]);
            for k in nl.off[i]..nl.off[i + 1] {
                let j = nl.idx[k] as usize;
                let v = sys.fluid_vals[k] as f64;
                match rows[j] {
                    Row::Fluid => acc.push(fine.agg[j], v),
                    Row::Wall => {
                        for q in wall.off[j] as usize..wall.off[j + 1] as usize {
                            acc.push(wall.agg[q], v * wall.w[q]);
                        }
                    }
                    Row::Dirichlet => {}
                }
            }
        });
        drop((fine, wall));
        let mut levels = vec![Level { a: a1, down: None }];
        loop {
            let cur = levels.last_mut().expect("one level at least");
            let n = cur.a.n();
            if n <= COARSEST {
                break;
            }
            let halved: Vec<Option<[u32; 3]>> = ccoords
                .iter()
                .map(|c| Some([c[0] >> 1, c[1] >> 1, c[2] >> 1]))
                .collect();
            let (t, next_coords) = Transfer::of(&halved);
            if t.n_coarse() as f64 > MIN_REDUCTION * n as f64 {
                break;
            }
            let a = cur.a.coarsen(&t);
            cur.down = Some(t);
            ccoords = next_coords;
            levels.push(Level { a, down: None });
        }
        let bottom = &levels.last().expect("one level at least").a;
        let last = if bottom.n() <= COARSEST {
            LastSolve::Lu(DenseLu::of(bottom))
        } else {
            LastSolve::Jacobi
        };
        Hierarchy {
            origin,
            cell,
            dim,
            keys,
            opts,
            levels,
            last,
        }
    }

    /// Heap bytes of the coarse levels.
    pub fn bytes(&self) -> usize {
        let t = |t: &Transfer| (t.agg.len() + t.off.len() + t.members.len()) * 4;
        let mut b = self.keys.len() * 8;
        for l in &self.levels {
            b += l.a.off.len() * 8 + l.a.idx.len() * 8 + l.a.diag.len() * 8 * 4;
            b += l.down.as_ref().map_or(0, t);
        }
        b
    }
}

/// The cell coordinate of every fluid row (None for the other rows).
fn fluid_coords(
    sys: &PpeSystem,
    pos: &[Vec3],
    origin: Vec3,
    cell: f64,
    dim: Dim,
) -> Vec<Option<[u32; 3]>> {
    (0..pos.len())
        .into_par_iter()
        .map(|i| (sys.rows[i] == Row::Fluid).then(|| CellGrid::coord(origin, cell, dim, pos[i])))
        .collect()
}

/// The multigrid preconditioner of one PPE system, on a (possibly older) [`Hierarchy`].
pub struct Multigrid<'a> {
    sys: &'a PpeSystem<'a>,
    hier: &'a Hierarchy,
    fine: Transfer,
    wall: WallProlongation,
    work: Mutex<Work>,
}

impl<'a> Multigrid<'a> {
    /// The preconditioner of `sys` (particles at `pos`) on `hier`.
    pub fn new(sys: &'a PpeSystem<'a>, hier: &'a Hierarchy, pos: &[Vec3]) -> Multigrid<'a> {
        let coords = fluid_coords(sys, pos, hier.origin, hier.cell, hier.dim);
        let fine = Transfer::lookup(&coords, &hier.keys);
        drop(coords);
        let wall = WallProlongation::of(sys, &fine);
        let work = Work {
            fine_t: vec![0.0; sys.rows.len()],
            coarse: hier
                .levels
                .iter()
                .map(|l| std::array::from_fn(|_| vec![0.0; l.a.n()]))
                .collect(),
        };
        Multigrid {
            sys,
            hier,
            fine,
            wall,
            work: Mutex::new(work),
        }
    }

    /// Rows per level, fine first (for diagnostics and tests).
    pub fn level_sizes(&self) -> Vec<usize> {
        std::iter::once(self.sys.rows.len())
            .chain(self.hier.levels.iter().map(|l| l.a.n()))
            .collect()
    }

    /// Heap bytes of the preconditioner, the hierarchy included.
    pub fn bytes(&self) -> usize {
        let t = &self.fine;
        let w = &self.wall;
        let mut b = (t.agg.len() + t.off.len() + t.members.len()) * 4;
        b += w.off.len() * 4 + w.agg.len() * 12;
        b + self.hier.bytes() + self.sys.rows.len() * 8
    }

    /// x ~ A_k^-1 b on coarse level k (a cycle of index `gamma` from a zero guess: one Jacobi
    /// sweep, then `gamma` times a coarse-grid correction followed by a Jacobi sweep); `work`
    /// starts at level k.
    fn cycle(&self, k: usize, work: &mut [[Vec<f64>; 3]]) {
        let (here, below) = work.split_at_mut(1);
        let [b, x, t] = &mut here[0];
        let lvl = &self.hier.levels[k];
        let a = &lvl.a;
        let omega = self.hier.opts.omega;
        let Some(down) = &lvl.down else {
            match &self.hier.last {
                LastSolve::Lu(lu) => lu.solve(b, x),
                LastSolve::Jacobi => {
                    x.iter_mut().for_each(|v| *v = 0.0);
                    for _ in 0..LAST_LEVEL_SWEEPS {
                        jacobi_sweep(a, b, x, t, omega);
                    }
                }
            }
            return;
        };
        x.par_iter_mut()
            .zip(b.par_iter().zip(a.diag.par_iter()))
            .for_each(|(x, (b, d))| *x = omega * b * inv(*d));
        for _ in 0..self.hier.opts.gamma.max(1) {
            residual(a, b, x, t);
            down.restrict(t, &mut below[0][0]);
            self.cycle(k + 1, below);
            let xc = &below[0][1];
            let s = self.hier.opts.coarse_scale;
            x.par_iter_mut()
                .zip(down.agg.par_iter())
                .for_each(|(x, &c)| *x += s * xc[c as usize]);
            jacobi_sweep(a, b, x, t, omega);
        }
    }
}

/// 1/d for the Jacobi smoother; 0 (the row is not smoothed) where the diagonal is not positive:
/// an aggregate cut off from every Dirichlet row (a fluid pocket without a free surface) has a
/// singular coarse row, and a zero diagonal must not turn the preconditioner into inf/NaN.
#[inline]
fn inv(d: f64) -> f64 {
    if d > 0.0 && d.is_finite() {
        1.0 / d
    } else {
        0.0
    }
}

/// t = b - A x.
fn residual(a: &Csr, b: &[f64], x: &[f64], t: &mut [f64]) {
    t.par_iter_mut()
        .enumerate()
        .with_min_len(256)
        .for_each(|(i, t)| *t = b[i] - a.row(i, x));
}

/// x += omega D^-1 (b - A x), using t as scratch.
fn jacobi_sweep(a: &Csr, b: &[f64], x: &mut [f64], t: &mut [f64], omega: f64) {
    residual(a, b, x, t);
    x.par_iter_mut()
        .zip(t.par_iter().zip(a.diag.par_iter()))
        .for_each(|(x, (t, d))| *x += omega * t * inv(*d));
}

impl Preconditioner for Multigrid<'_> {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        let mut guard = self.work.lock().unwrap_or_else(|e| e.into_inner());
        let work = &mut *guard;
        let sys = self.sys;
        let omega = self.hier.opts.omega;
        // Pre-smoothing from zero.
        z.par_iter_mut()
            .zip(r.par_iter().zip(sys.diag.par_iter()))
            .for_each(|(z, (r, d))| *z = omega * r * inv(*d));
        let t = &mut work.fine_t;
        assert_eq!(z.len(), sys.rows.len());
        t.par_iter_mut()
            .enumerate()
            .with_min_len(512)
            .for_each(|(i, t)| *t = r[i] - sys.row_times(i, z));
        // Coarse correction.
        self.fine.restrict(t, &mut work.coarse[0][0]);
        self.cycle(0, &mut work.coarse);
        let ec = &work.coarse[0][1];
        let s = self.hier.opts.coarse_scale;
        let (agg, wall) = (&self.fine.agg, &self.wall);
        z.par_iter_mut()
            .enumerate()
            .with_min_len(512)
            .for_each(|(i, z)| match sys.rows[i] {
                // A row in a cell the kept hierarchy does not have gets no correction.
                Row::Fluid if agg[i] != NONE => *z += s * ec[agg[i] as usize],
                Row::Fluid => {}
                Row::Wall => *z += s * wall.at(i, ec),
                Row::Dirichlet => {}
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::Markers;
    use crate::dim::Dim;
    use crate::linalg::{bicgstab, bicgstab_with, LinearOperator};
    use crate::operators::PairContext;
    use crate::params::SolverParams;
    use crate::particles::Particles;
    use crate::ppe::PpeInputs;
    use crate::step::{update_density_and_surface, Neighbourhood};

    /// A 2D tank (floor and two side walls, 3 layers) with a jittered water block 24 x 16, and
    /// what the PPE assembly needs.
    struct Tank {
        parts: Particles,
        nb: Neighbourhood,
        markers: Markers,
        div: Vec<f64>,
        params: SolverParams,
    }

    fn tank() -> Tank {
        tank_moved(0.0, 0.0)
    }

    /// The tank with every fluid particle displaced by up to `shift` spacings (a smooth
    /// pattern, as after a few steps of flow) and the water lifted by `lift` spacings.
    fn tank_moved(shift: f64, lift: f64) -> Tank {
        let dx = 0.01;
        let params = SolverParams::defaults(Dim::Two, dx);
        let rho0 = params.rho0;
        let mass = rho0 * dx * dx;
        let (nx, nz) = (24, 16);
        let width = nx as f64 * dx;
        let mut parts = Particles::default();
        for k in 0..nz {
            for i in 0..nx {
                let jitter = 0.05 * dx * (((i * 7 + k * 13) % 11) as f64 / 11.0 - 0.5);
                let x = Vec3::new((i as f64 + 0.5) * dx + jitter, 0.0, (k as f64 + 0.5) * dx);
                let (a, b) = (0.4 * i as f64, 0.3 * k as f64);
                let x = x
                    + Vec3::new(a.sin() * b.cos(), 0.0, 0.5 * a.cos() * b.sin()) * (shift * dx)
                    + Vec3::new(0.0, 0.0, lift * dx);
                parts.push_fluid(x, Vec3::new(0.0, 0.0, -0.1 * x.x), rho0, mass);
            }
        }
        for layer in 0..3 {
            let depth = (layer as f64 + 0.5) * dx;
            for i in -3..nx + 3 {
                let x = Vec3::new((i as f64 + 0.5) * dx, 0.0, -depth);
                let wp = Vec3::new(x.x.clamp(0.0, width), 0.0, 0.0);
                parts.push_wall(x, wp, Vec3::Z, 0, rho0, mass);
            }
            for k in 0..nz + 4 {
                let z = (k as f64 + 0.5) * dx;
                let xl = Vec3::new(-depth, 0.0, z);
                parts.push_wall(xl, Vec3::new(0.0, 0.0, z), Vec3::X, 0, rho0, mass);
                let xr = Vec3::new(width + depth, 0.0, z);
                parts.push_wall(xr, Vec3::new(width, 0.0, z), -Vec3::X, 0, rho0, mass);
            }
        }
        let support = params.kernel().support();
        let nb = Neighbourhood::rebuild(&mut parts, support, &params);
        update_density_and_surface(&mut parts, &nb, &params);
        let kernel = params.kernel();
        let markers = Markers::build(&parts, &nb.grid, &nb.fluid, &kernel);
        let div = PairContext::of(&parts, &nb.fluid, &kernel).divergence(&parts.vel);
        Tank {
            parts,
            nb,
            markers,
            div,
            params,
        }
    }

    fn system<'a>(t: &'a Tank, kernel: &'a crate::kernel::Kernel) -> PpeSystem<'a> {
        let ctx = PairContext::of(&t.parts, &t.nb.fluid, kernel);
        PpeSystem::assemble(PpeInputs {
            parts: &t.parts,
            ctx,
            laplacian: ctx.laplacian_coefficients(),
            markers: &t.markers,
            div_u_star: &t.div,
            dt: 1e-3,
            rho0: t.params.rho0,
            alpha: t.params.alpha,
            gravity: t.params.gravity,
        })
    }

    #[test]
    fn the_first_coarse_operator_is_p_transpose_a_p_with_walls_eliminated() {
        let t = tank();
        let kernel = t.params.kernel();
        let sys = system(&t, &kernel);
        let h = Hierarchy::build(
            &sys,
            &t.parts.pos,
            t.params.dx,
            Dim::Two,
            Default::default(),
        );
        let mg = Multigrid::new(&sys, &h, &t.parts.pos);
        let n = sys.rows.len();
        let nc = mg.fine.n_coarse();
        assert!(nc > 40 && nc < n / 3, "{nc} aggregates of {n} rows");
        let v: Vec<f64> = (0..nc)
            .map(|c| ((c * 37 % 101) as f64 / 50.0).sin())
            .collect();
        // P v: fluid rows the aggregate's value, wall rows W P_f v, Dirichlet rows 0.
        let pv: Vec<f64> = (0..n)
            .map(|i| match sys.rows[i] {
                Row::Fluid => v[mg.fine.agg[i] as usize],
                Row::Wall => mg.wall.at(i, &v),
                Row::Dirichlet => 0.0,
            })
            .collect();
        let mut apv = vec![0.0; n];
        sys.apply(&pv, &mut apv);
        let scale = sys.diag.iter().fold(0.0f64, |m, d| m.max(*d));
        let mut walls = 0;
        for (i, y) in apv.iter().enumerate() {
            if sys.rows[i] == Row::Wall {
                assert!(y.abs() < 1e-12, "wall row {i}: {y}");
                walls += 1;
            }
        }
        assert!(walls > 50);
        let mut ptapv = vec![0.0; nc];
        mg.fine.restrict(&apv, &mut ptapv);
        let a1 = &mg.hier.levels[0].a;
        for (c, y) in ptapv.iter().enumerate() {
            let direct = a1.row(c, &v);
            assert!(
                (direct - y).abs() < 1e-5 * scale,
                "row {c}: {direct} vs {y}"
            );
        }
    }

    #[test]
    fn multigrid_solves_the_same_system_in_far_fewer_iterations() {
        let t = tank();
        let kernel = t.params.kernel();
        let sys = system(&t, &kernel);
        let n = sys.rows.len();
        let mut p_jacobi = vec![0.0; n];
        let sj = bicgstab(&sys, &sys.rhs, &mut p_jacobi, 1e-9, 2000);
        let h = Hierarchy::build(
            &sys,
            &t.parts.pos,
            t.params.dx,
            Dim::Two,
            Default::default(),
        );
        let mg = Multigrid::new(&sys, &h, &t.parts.pos);
        let mut p_mg = vec![0.0; n];
        let sm = bicgstab_with(&sys, &mg, &sys.rhs, &mut p_mg, 1e-9, 2000);
        assert!(sj.converged && sm.converged, "{sj:?} {sm:?}");
        assert!(
            3 * sm.iterations < sj.iterations,
            "multigrid {} vs Jacobi {} iterations",
            sm.iterations,
            sj.iterations
        );
        let pmax = p_jacobi.iter().fold(0.0f64, |m, p| m.max(p.abs()));
        assert!(pmax > 10.0);
        for i in 0..n {
            assert!((p_mg[i] - p_jacobi[i]).abs() < 1e-6 * pmax);
        }
    }

    #[test]
    fn the_preconditioner_does_not_depend_on_the_thread_count() {
        let t = tank();
        let kernel = t.params.kernel();
        let sys = system(&t, &kernel);
        let r: Vec<f64> = (0..sys.rows.len())
            .map(|i| (i as f64 * 0.37).cos())
            .collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            pool.install(|| {
                let h = Hierarchy::build(
                    &sys,
                    &t.parts.pos,
                    t.params.dx,
                    Dim::Two,
                    Default::default(),
                );
                let mg = Multigrid::new(&sys, &h, &t.parts.pos);
                let mut z = vec![0.0; r.len()];
                mg.apply(&r, &mut z);
                z
            })
        };
        let (z1, z2) = (run(1), run(2));
        assert!(z1.iter().zip(&z2).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(z1.iter().any(|&v| v != 0.0));
    }

    #[test]
    fn a_kept_hierarchy_still_preconditions_after_the_particles_moved() {
        // Moved by the travel at which the step rebuilds a kept hierarchy.
        let (t0, t1) = (tank(), tank_moved(crate::step::HIERARCHY_TRAVEL, 0.0));
        let kernel = t0.params.kernel();
        let (sys0, sys1) = (system(&t0, &kernel), system(&t1, &kernel));
        let build = |sys: &PpeSystem, t: &Tank| {
            Hierarchy::build(sys, &t.parts.pos, t.params.dx, Dim::Two, Default::default())
        };
        let (kept, fresh) = (build(&sys0, &t0), build(&sys1, &t1));
        // On the configuration of its own build the cell look-up gives the aggregates of the
        // build (the same transfer as Transfer::of).
        let coords = fluid_coords(&sys0, &t0.parts.pos, kept.origin, kept.cell, Dim::Two);
        let (of, _) = Transfer::of(&coords);
        let looked = Transfer::lookup(&coords, &kept.keys);
        assert_eq!(
            (of.agg, of.off, of.members),
            (looked.agg, looked.off, looked.members)
        );
        // After the particles moved: the kept hierarchy still converges to the same pressure,
        // with at most one iteration more than a fresh one and far fewer than Jacobi.
        let n = sys1.rows.len();
        let solve = |h: &Hierarchy| {
            let mg = Multigrid::new(&sys1, h, &t1.parts.pos);
            let mut p = vec![0.0; n];
            let s = bicgstab_with(&sys1, &mg, &sys1.rhs, &mut p, 1e-9, 2000);
            (s, p)
        };
        let ((sk, pk), (sf, pf)) = (solve(&kept), solve(&fresh));
        let mut pj = vec![0.0; n];
        let sj = bicgstab(&sys1, &sys1.rhs, &mut pj, 1e-9, 2000);
        assert!(
            sk.converged && sf.converged && sj.converged,
            "{sk:?} {sf:?} {sj:?}"
        );
        assert!(
            sk.iterations <= sf.iterations + 1 && 3 * sk.iterations < sj.iterations,
            "kept {} fresh {} Jacobi {}",
            sk.iterations,
            sf.iterations,
            sj.iterations
        );
        let pmax = pf.iter().fold(0.0f64, |m, p| m.max(p.abs()));
        assert!(pk.iter().zip(&pf).all(|(a, b)| (a - b).abs() < 1e-6 * pmax));
        // Far beyond the rebuild travel (the water lifted by 4 dx) some fluid rows sit in
        // cells the hierarchy does not have (no coarse correction for them): still a valid
        // preconditioner.
        let t2 = tank_moved(0.0, 4.0);
        let sys2 = system(&t2, &kernel);
        let mg2 = Multigrid::new(&sys2, &kept, &t2.parts.pos);
        let unmapped = (0..sys2.rows.len())
            .filter(|&i| sys2.rows[i] == Row::Fluid && mg2.fine.agg[i] == NONE)
            .count();
        assert!(unmapped > 0, "no fluid row left the kept cells");
        let mut p2 = vec![0.0; sys2.rows.len()];
        let s2 = bicgstab_with(&sys2, &mg2, &sys2.rhs, &mut p2, 1e-9, 2000);
        assert!(s2.converged, "{s2:?}");
        // The displacement was real: the system differs from the one of the build.
        assert!(sys0.rhs.len() == sys1.rhs.len() && sys0.rhs != sys1.rhs);
    }
}
