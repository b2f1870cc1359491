//! Aggregation multigrid preconditioner for the PPE on a hierarchy of lattice cells
//! (../shared/docs/roadmap.md, item 4; ../shared/docs/method.md: "multigrid on the
//! neighbour-search cells is what the same research group moved to for large models (iteration
//! counts grow with model size)").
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
//! post-smoothing (it saved few iterations for many more fine-level products). Coarse levels
//! (1/8 of the work each): a W-cycle (cycle index `gamma` = 2): one Jacobi sweep, then twice a
//! coarse-grid correction followed by a sweep, the correction scaled by 1.4. The more accurate
//! coarse solve is what the plain aggregates need. Figures of each choice:
//! docs/performance/ppe.md, "Decisions".
//!
//! Reuse. The coarse part ([`Hierarchy`]) is built on the PPE of one step and may precondition
//! the next few (the solver decides when to rebuild, `step.rs`); [`FineMap::of`] maps each
//! step's fluid rows onto its cells and rebuilds only the wall prolongation. The build is about
//! an eighth of a 1M step (the Galerkin product A_1 two thirds of it).
//!
//! Every loop has a fixed order, so the result does not depend on the thread count.

use crate::dim::Dim;
use crate::linalg::Preconditioner;
use crate::neighbours::{morton, CellGrid};
use crate::ppe::{gather_dot, PpeSystem, Row};
use crate::Vec3;
use coarse::{Csr, DenseLu};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;

mod across;
mod coarse;

pub use across::DistributedMultigrid;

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
/// Rows per task (at least) of the cycle's loops on the coarse levels: a level below this runs
/// on the calling thread. A coarse row costs ~30 ns, so a smaller task does not pay for waking
/// a second thread (the column case's levels of 3,220 and 576 rows: docs/performance/ppe.md).
/// Every row is computed alone, so the result does not depend on it. Larger levels still split
/// into len / 4096 tasks (the first level of a 1M model: ~20), enough for a node's threads.
const CYCLE_TASK: usize = 4096;

/// Rows per chunk for `n` rows: about 8 chunks per thread (each chunk of the Galerkin product
/// allocates a dense accumulator over the coarse columns, so there should not be many more),
/// and at least [`CHUNK`]. Rows are computed independently, so the result does not depend on
/// the chunking.
fn chunk_len(n: usize) -> usize {
    n.div_ceil(8 * rayon::current_num_threads()).max(CHUNK)
}

/// Tunable constants of the cycle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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
#[derive(Serialize, Deserialize)]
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

    /// The rows with a cell coordinate assigned to the aggregate of that cell in `cells` (an
    /// existing level's cells); a row whose cell is not there, or without a coordinate, is in
    /// no aggregate. Members in row order, as in [`Transfer::of`], so on the cells of the same
    /// step both give the same transfer.
    fn lookup(
        n: usize,
        coord: impl Fn(usize) -> Option<[u32; 3]> + Sync,
        cells: &CellIndex,
    ) -> Transfer {
        let agg: Vec<u32> = (0..n)
            .into_par_iter()
            .with_min_len(1024)
            .map(|i| coord(i).map_or(NONE, |c| cells.find(c)))
            .collect();
        let n_coarse = cells.keys.len();
        // Counting sort of the rows by aggregate.
        let mut off = vec![0u32; n_coarse + 1];
        for &a in &agg {
            if a != NONE {
                off[a as usize + 1] += 1;
            }
        }
        for k in 0..n_coarse {
            off[k + 1] += off[k];
        }
        let mut fill = off.clone();
        let mut members = vec![0u32; off[n_coarse] as usize];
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
        rc.par_iter_mut()
            .enumerate()
            .with_min_len(CYCLE_TASK)
            .for_each(|(c, v)| {
                let (a, b) = (self.off[c] as usize, self.off[c + 1] as usize);
                *v = self.members[a..b].iter().map(|&i| r[i as usize]).sum();
            });
    }
}

/// The aggregate of a cell coordinate among the first-level cells of a [`Hierarchy`]: a dense
/// table over the cells' bounding box, or, where that box holds more than 16 times as many
/// cells as there are aggregates (a sparse, city-scale domain), a binary search of the sorted
/// Morton keys. Both give the same aggregate (tested); the table replaces ~17 dependent loads
/// per fluid row with one.
#[derive(Serialize, Deserialize)]
struct CellIndex {
    /// Morton keys of the cells, ascending: aggregate I is the cell keys[I].
    keys: Vec<u64>,
    dense: Option<DenseIndex>,
}

#[derive(Serialize, Deserialize)]
struct DenseIndex {
    lo: [u32; 3],
    dims: [usize; 3],
    /// Aggregate of the cell at lo + (x, y, z), at x + dims[0] (y + dims[1] z); NONE if absent.
    table: Vec<u32>,
}

impl CellIndex {
    fn of(coords: &[[u32; 3]]) -> CellIndex {
        let keys: Vec<u64> = coords.iter().map(|&c| morton(c)).collect();
        let dense = (!coords.is_empty())
            .then(|| {
                let mut lo = [u32::MAX; 3];
                let mut hi = [0u32; 3];
                for c in coords {
                    for a in 0..3 {
                        lo[a] = lo[a].min(c[a]);
                        hi[a] = hi[a].max(c[a]);
                    }
                }
                let dims = [0, 1, 2].map(|a| (hi[a] - lo[a]) as usize + 1);
                let size = dims[0] * dims[1] * dims[2];
                (size <= 16 * coords.len()).then(|| {
                    let mut table = vec![NONE; size];
                    for (k, c) in coords.iter().enumerate() {
                        let [x, y, z] = [0, 1, 2].map(|a| (c[a] - lo[a]) as usize);
                        table[x + dims[0] * (y + dims[1] * z)] = k as u32;
                    }
                    DenseIndex { lo, dims, table }
                })
            })
            .flatten();
        CellIndex { keys, dense }
    }

    /// The aggregate of cell coordinate c, NONE if it is not one of the cells.
    #[inline]
    fn find(&self, c: [u32; 3]) -> u32 {
        match &self.dense {
            Some(d) => {
                let mut at = [0usize; 3];
                for a in 0..3 {
                    let o = c[a].wrapping_sub(d.lo[a]) as usize;
                    if o >= d.dims[a] {
                        return NONE;
                    }
                    at[a] = o;
                }
                d.table[at[0] + d.dims[0] * (at[1] + d.dims[1] * at[2])]
            }
            None => self
                .keys
                .binary_search(&morton(c))
                .map_or(NONE, |k| k as u32),
        }
    }

    fn bytes(&self) -> usize {
        self.keys.len() * 8 + self.dense.as_ref().map_or(0, |d| d.table.len() * 4)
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
                // The row's aggregates with their weight sums, in the order first met; a
                // marker's ~50 fluid neighbours fall into ~15 aggregates, so a linear search
                // beats sorting the entries. Each sum runs in marker order, and the row is then
                // sorted by aggregate: the same values, bit for bit, as summing the runs of a
                // stable sort by aggregate.
                let mut row: Vec<(u32, f64)> = Vec::new();
                for d in ch * rows_per..((ch + 1) * rows_per).min(n) {
                    row.clear();
                    if sys.rows[d] == Row::Wall {
                        for q in m.nl.off[d]..m.nl.off[d + 1] {
                            let c = fine.agg[m.nl.idx[q] as usize];
                            if c == NONE {
                                continue;
                            }
                            let v = m.w[q] as f64;
                            match row.iter_mut().find(|e| e.0 == c) {
                                Some(e) => e.1 += v,
                                None => row.push((c, v)),
                            }
                        }
                        row.sort_unstable_by_key(|e| e.0);
                    }
                    let before = agg.len();
                    for &(c, v) in &row {
                        agg.push(c);
                        w.push(v);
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
#[derive(Serialize, Deserialize)]
struct Level {
    a: Csr,
    down: Option<Transfer>,
}

#[derive(Serialize, Deserialize)]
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
#[derive(Serialize, Deserialize)]
pub struct Hierarchy {
    origin: Vec3,
    cell: f64,
    dim: Dim,
    /// The first-level aggregate cells (their Morton keys ascending = the coarse row order).
    cells: CellIndex,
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
        Self::build_mapped(sys, pos, dx, dim, opts).0
    }

    /// [`Self::build`] and the map of `sys`'s rows onto it, which the build computes anyway
    /// (the same as [`FineMap::of`] on this configuration).
    pub fn build_mapped(
        sys: &PpeSystem,
        pos: &[Vec3],
        dx: f64,
        dim: Dim,
        opts: MultigridOptions,
    ) -> (Hierarchy, FineMap) {
        let rows = &sys.rows;
        // Aggregates: cells of edge 2 dx, the grid starting half a spacing below the lowest
        // particle (the neighbour grid's origin and coordinates, on this cell size). The walls
        // are the lowest particles and, unless they move (moving_walls.rs), keep the grid put
        // between rebuilds; a kept hierarchy maps the rows with its own origin either way.
        let cell = 2.0 * dx;
        let origin = CellGrid::origin_of(pos, 0.5 * dx);
        let coords = fluid_coords(sys, pos, origin, cell, dim);
        let (fine, ccoords) = Transfer::of(&coords);
        drop(coords);
        let cells = CellIndex::of(&ccoords);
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
        let hier = Hierarchy::from_first_level(origin, cell, dim, cells, opts, a1, ccoords);
        (hier, FineMap { fine, wall })
    }

    /// The hierarchy whose first level is `a1` over the aggregate `cells` (cells of edge `cell`
    /// from `origin`; `ccoords` their cell coordinates in the coarse row order), with the levels
    /// below it ([`coarse_levels`]). The one-rank build and the build across ranks
    /// (across.rs) both end here.
    fn from_first_level(
        origin: Vec3,
        cell: f64,
        dim: Dim,
        cells: CellIndex,
        opts: MultigridOptions,
        a1: Csr,
        ccoords: Vec<[u32; 3]>,
    ) -> Hierarchy {
        let (levels, last) = coarse_levels(a1, ccoords);
        Hierarchy {
            origin,
            cell,
            dim,
            cells,
            opts,
            levels,
            last,
        }
    }

    /// The first coarse level by aggregate: (row cell's Morton key, column cell's key, value),
    /// row by row in the coarse order, the diagonal first, then the off-diagonals in stored
    /// order.
    pub fn first_level_entries(&self) -> Vec<(u64, u64, f64)> {
        let a = &self.levels[0].a;
        let keys = &self.cells.keys;
        let mut out = Vec::with_capacity(a.n() + a.idx.len());
        for i in 0..a.n() {
            out.push((keys[i], keys[i], a.diag[i]));
            for k in a.off[i]..a.off[i + 1] {
                out.push((keys[i], keys[a.idx[k] as usize], a.val[k] as f64));
            }
        }
        out
    }

    /// x ~ A_k^-1 b on coarse level k (a cycle of index `gamma` from a zero guess: one Jacobi
    /// sweep, then `gamma` times a coarse-grid correction followed by a Jacobi sweep); `work`
    /// starts at level k.
    fn cycle(&self, k: usize, work: &mut [[Vec<f64>; 3]]) {
        let (here, below) = work.split_at_mut(1);
        let [b, x, t] = &mut here[0];
        let lvl = &self.levels[k];
        let a = &lvl.a;
        let omega = self.opts.omega;
        let Some(down) = &lvl.down else {
            match &self.last {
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
            .with_min_len(CYCLE_TASK)
            .for_each(|(x, (b, d))| *x = omega * b * inv(*d));
        for _ in 0..self.opts.gamma.max(1) {
            residual(a, b, x, t);
            down.restrict(t, &mut below[0][0]);
            self.cycle(k + 1, below);
            let xc = &below[0][1];
            let s = self.opts.coarse_scale;
            x.par_iter_mut()
                .zip(down.agg.par_iter())
                .with_min_len(CYCLE_TASK)
                .for_each(|(x, &c)| *x += s * xc[c as usize]);
            jacobi_sweep(a, b, x, t, omega);
        }
    }

    /// Heap bytes of the coarse levels.
    pub fn bytes(&self) -> usize {
        let t = |t: &Transfer| (t.agg.len() + t.off.len() + t.members.len()) * 4;
        let mut b = self.cells.bytes();
        for l in &self.levels {
            b += l.a.off.len() * 8 + l.a.idx.len() * 8 + l.a.diag.len() * 8 * 4;
            b += l.down.as_ref().map_or(0, t);
        }
        b
    }
}

/// The levels below the first, from the first level's matrix `a1` and its aggregates' cell
/// coordinates (Morton order): 2^d cells of the level below per aggregate, A_{k+1} = P^T A_k P,
/// until at most [`COARSEST`] rows remain or the aggregation stops reducing the size; and the
/// solve of the last level.
fn coarse_levels(a1: Csr, mut ccoords: Vec<[u32; 3]>) -> (Vec<Level>, LastSolve) {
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
    (levels, last)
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
        .map(|i| fluid_coord(sys, pos, origin, cell, dim, i))
        .collect()
}

/// The cell coordinate of row i if it is a fluid row.
#[inline]
fn fluid_coord(
    sys: &PpeSystem,
    pos: &[Vec3],
    origin: Vec3,
    cell: f64,
    dim: Dim,
    i: usize,
) -> Option<[u32; 3]> {
    (sys.rows[i] == Row::Fluid).then(|| CellGrid::coord(origin, cell, dim, pos[i]))
}

/// The rows of one PPE system mapped onto a [`Hierarchy`]: the fine aggregates (by cell
/// coordinate) and the wall prolongation from that system's markers.
pub struct FineMap {
    fine: Transfer,
    wall: WallProlongation,
}

impl FineMap {
    /// The map of `sys` (particles at `pos`) onto `hier`.
    pub fn of(sys: &PpeSystem, hier: &Hierarchy, pos: &[Vec3]) -> FineMap {
        let (origin, cell, dim) = (hier.origin, hier.cell, hier.dim);
        let fine = Transfer::lookup(
            pos.len(),
            |i| fluid_coord(sys, pos, origin, cell, dim, i),
            &hier.cells,
        );
        let wall = WallProlongation::of(sys, &fine);
        FineMap { fine, wall }
    }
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
        Self::with_map(sys, hier, FineMap::of(sys, hier, pos))
    }

    /// The preconditioner of `sys` on `hier` with the rows already mapped.
    pub fn with_map(sys: &'a PpeSystem<'a>, hier: &'a Hierarchy, map: FineMap) -> Multigrid<'a> {
        let FineMap { fine, wall } = map;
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
        .with_min_len(CYCLE_TASK)
        .for_each(|(i, t)| *t = b[i] - a.row(i, x));
}

/// x += omega D^-1 (b - A x), using t as scratch.
fn jacobi_sweep(a: &Csr, b: &[f64], x: &mut [f64], t: &mut [f64], omega: f64) {
    residual(a, b, x, t);
    x.par_iter_mut()
        .zip(t.par_iter().zip(a.diag.par_iter()))
        .with_min_len(CYCLE_TASK)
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
        self.hier.cycle(0, &mut work.coarse);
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
mod tests;
