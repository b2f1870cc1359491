//! The one step skeleton (`step::Solver::step`) on one rank or on the local set of one of N
//! ranks (domain decomposition, issue 17): what the step asks of the ranks at its
//! synchronisation points.
//!
//! # One rank, N ranks
//! [`Ranks::One`] is the single-process run: every particle is owned, a sum is `reduce`'s, a
//! refresh of halo copies does nothing, the PPE is `step::solve_ppe` with its kept multigrid
//! hierarchy. [`Ranks::Many`] holds a rank's [`Decomposition`]: its communicator, the cell
//! geometry and partition of all ranks, and the halo of the current configuration. The step
//! calls the same methods in both cases; `Ranks` is an enum with generic methods (not a trait
//! object) so that the one-rank sums stay `reduce::sum` of the step's own closure, monomorphic,
//! with no call per particle through a pointer.
//!
//! # The local set of a rank
//! At the start of a step (`Solver::refresh_on`, the step's phase 1) a rank holds its owned
//! particles and takes the halo copies of the particles its rows read (exchange.rs, halo.rs),
//! then the whole local set is sorted by cell in the cells of all ranks
//! ([`CellGeometry`]: the origin `CellGrid::build` of all particles would take), as one rank
//! sorts all particles. For the local set to be a subsequence of the one-rank order, every
//! cell's particles must come in their one-rank order; a cell's particles have one owner, so:
//! 1. the owned particles of the last step, still in the last step's sorted order, are kept
//!    (the copies dropped), and [`crate::exchange::migrate`] gives every particle to the rank
//!    of its new cell, putting those received from lower ranks before the kept ones and those
//!    from higher ranks after them: the one-rank order of the last step restricted to this
//!    rank's new particles (ranks own contiguous ranges of that order); particles the run
//!    loop added since the last refresh ([`Ranks::begin_adding`]) are migrated on their own
//!    and put after all of these in id order, where one rank has the particles it appended;
//! 2. the owned particles are sorted by cell (stable: `CellGrid::sort_order_at` breaks ties by
//!    index), so that they are in the one-rank order of this step, and `Halo::build` appends
//!    the copies, each owner's in its (sorted) index order;
//! 3. the local set is sorted by cell: owned rows and copies interleave, a cell's particles
//!    stay in their one-rank order. `at[k]` is the sorted position of particle k of the halo's
//!    order (owned `0..n_owned`, then the copies); the owned rows `at[..n_owned]` are
//!    increasing (step 2), so the owned rows in sorted order are the rank's range of the
//!    one-rank order, which is what [`BlockLayout`] needs for bit-identical sums.
//!
//! Every row is evaluated on the local set (the copies too, as wasted work: a copy's
//! neighbourhood reaches beyond the halo, so its values are wrong); only the owned rows are
//! kept. Each owned row reads the neighbours it reads on one rank, in the same order (halo.rs),
//! so it equals the one-rank row bit for bit, provided that every neighbour value it reads is
//! the owner's. That is the halo refresh ([`Ranks::share`]) of every field that a row reads at
//! its neighbours and that a copy cannot compute itself:
//!
//! | field | computed in | read at neighbours by | without it (the 2-rank dam break of the tests, step 0) |
//! |---|---|---|---|
//! | rho (summation density) | phase 2 | the free-surface flags' threshold of the copies, the markers' weights V_j W, the bulk sums, every operator's V_j = m_j / rho_j | 627 particles differ, p by 6.1e-3 of max \|p\| |
//! | surface flags (density, sparse rows, sheets, inflow column tops) | phase 2 | `step::surface_zone`, the compression's lambda_j | the same bits (the flags of the copies next to owned rows came out right) |
//! | the markers' bulk input (fluid kernel sum >= `BULK_SHARE` of a marker's fluid neighbour) | step 3, `Markers::build_in_with` | the wall rows' pressure offset | the same bits |
//! | mirrored u^n | step 3 | the predictor's viscous Laplacian | 561 differ |
//! | u* (after the wall friction) | step 4 | the wall mirror of u* (the markers' interpolation) | 570 differ |
//! | mirrored u* | step 5 | <div u*> | 613 differ |
//! | the dry-wall flags (`!Markers::is_wet`) | step 6 | the corrected gradients (surface pressures, corrector) | the same bits |
//! | p after the solve | step 6 | `clamp_tension`'s wall rows | 569 differ, p by 2.5e-2 of max \|p\| |
//! | p after `clamp_tension` | step 6 | the corrector's gradients | 567 differ |
//! | the compression's lambda | step 8 | the position correction of the neighbours | 204 differ |
//!
//! The three refreshes that the test does not need are kept: their fields of a copy are wrong
//! whenever the copy's support reaches beyond the halo and the value depends on it (a sparse
//! or sheet flag, a bulk sum, a marker of a copy's wall), which this tank happens not to show.
//!
//! Not refreshed, because nothing reads them at a neighbour: the new velocities (the
//! safeguards, the shifting and the move read a particle's own), the shifts, the positions
//! after the move (the copies are dropped before the next sort), `p_rate` (a copy arrives with
//! its owner's, refreshed by the next halo build). The positions, masses, kinds, wall points,
//! normals and bodies of copies come with `Halo::build` and do not change within a step (a
//! moving wall's copies move with their body, as the owners).
//!
//! # Reductions
//! Every sum the step makes over particles (the volume error, the corrector's energy sums for
//! theta) runs over the owned rows in sorted order through [`BlockLayout`]: the bits of the
//! one-rank `reduce` sum for any split. Maxima (u_max, the CFL step) and counts are exact in
//! any order: the rank's own, then `Comm::max` / an integer sum. A decision one rank takes
//! from its own rows (a blow-up check) is made global ([`Ranks::any`]) so that all ranks take
//! the same branch and keep calling the same collectives.
//!
//! # The PPE
//! On N ranks the copies' rows are made Dirichlet (`PpeSystem::keep_rows`) and BiCGSTAB runs
//! on the owned rows ([`crate::dppe`]: `DistributedPpe`, `GlobalSums`, `bicgstab_in`) with
//! Jacobi or the multigrid across ranks (`DistributedMultigrid`, its coarse levels kept between
//! steps and rebuilt by the one-rank rule, `step::KeptHierarchy`). With Jacobi the iterates are
//! the one-rank iterates bit for bit; with the multigrid the preconditioner's coarse sums are
//! split among ranks, so the solution is the one-rank solution to the rounding of those sums
//! (on one rank of this path, bit for bit), with the one-rank iteration counts.
//!
//! # A moving origin
//! The one-rank grid puts its origin one cell below the lowest particle on each axis, so the
//! cells move whenever that particle does (water with no wall below or beside it, an inflow
//! buffer). Each refresh takes the origin of all ranks (`CellGeometry::global`, three
//! `Comm::min`) and keys the cells from it, as one rank does. The partition is a set of splits
//! of the key line, so it still gives every rank a contiguous range of the new keys, in rank
//! order: the migration keeps the one-rank order (step 1 above), and the rebalancing below
//! evens out the work if the new keys left it uneven.
//!
//! # Rebalancing
//! After the migration of each refresh the ranks compare their owned work (per occupied cell:
//! its fluid and inflow particles, plus its wall particles where the cell holds water; dry
//! walls do no work). When max / mean passes the threshold (`partition::REBALANCE_IMBALANCE`,
//! 1.10; [`Decomposition::with_rebalance_threshold`]) every rank gathers all cells and their
//! work, takes the same `Partition::balanced` of them and migrates once more. The new
//! partition again gives every rank a contiguous range of the key line in rank order, so the
//! migration keeps the one-rank order (step 1 above) and the bits do not depend on when or
//! how often the ranks rebalance (the tests rebalance at every step).
//!
//! # Limits
//! The run loop adds and removes particles between steps (inflow buffers, outlets, particles
//! that leave the domain): each rank removes its own and drops its copies ([`Ranks::retain`]),
//! adds the new particles whose cells it owns ([`Ranks::would_own`]) and refreshes (tsph-run
//! runner.rs, inflow/mod.rs).

use crate::comm::{BlockLayout, Comm};
use crate::exchange::{migrate, Halo, Wire};
use crate::halo::CellGeometry;
use crate::linalg::{Jacobi, SolveStats};
use crate::multigrid::{DistributedMultigrid, MultigridOptions};
use crate::neighbours::CellGrid;
use crate::params::{PpePreconditioner, SolverParams};
use crate::particles::Particles;
use crate::partition::Partition;
use crate::ppe::PpeSystem;
use crate::reduce;
use crate::step::KeptHierarchy;

/// Where a step runs (module doc).
pub enum Ranks<'c> {
    /// One process, every particle owned.
    One,
    /// One rank of several.
    Many(Box<Decomposition<'c>>),
}

/// A rank of a decomposed run: the communicator, the geometry and partition of all ranks, and
/// the halo and order of the current local set (module doc).
pub struct Decomposition<'c> {
    comm: &'c dyn Comm,
    geom: CellGeometry,
    partition: Partition,
    /// The halo of the current local set (None before the first refresh).
    halo: Option<Halo>,
    /// `at[k]`: sorted position of particle k of the halo's order.
    at: Vec<usize>,
    /// Per sorted position: an owned row.
    owned: Vec<bool>,
    /// The global line of the owned rows.
    layout: BlockLayout,
    /// Particles this rank received by migration, summed over the refreshes.
    received: usize,
    /// Rebalance when the imbalance of the owned work passes this (module doc, "Rebalancing").
    rebalance_threshold: f64,
    /// Rebalances so far.
    rebalances: usize,
    /// Refreshes at which the cell origin moved.
    origin_moves: usize,
    /// The owned particles from this index on were added since the last refresh
    /// ([`Ranks::begin_adding`]).
    added_from: Option<usize>,
}

/// What a checkpoint of one rank keeps of its [`Decomposition`]: the cells and the partition of
/// all ranks and the counters. The halo, the order and the layout are rebuilt from the rank's
/// owned particles by the first refresh after the restart ([`Decomposition::restore`]), as they
/// were by the refresh at the end of the step the checkpoint was taken after.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DecompositionState {
    pub n_ranks: usize,
    pub rank: usize,
    geom: CellGeometry,
    partition: Partition,
    received: usize,
    rebalance_threshold: f64,
    rebalances: usize,
    origin_moves: usize,
}

impl<'c> Decomposition<'c> {
    /// A rank of `comm`, owning the particles of the cells (of `geom`) that `partition` gives
    /// it. The particle set handed to the first step holds owned particles only, any of them
    /// (the first refresh migrates them to their ranks); for the one-rank bits the ranks' sets
    /// concatenated in rank order must be the order the one-rank run starts from (e.g. each
    /// rank its cells' particles of a set sorted by cell, or rank 0 all of them). On a rank
    /// the solver is refreshed with `Solver::refresh_on` (`Solver::refresh` is the one-rank
    /// one; after a step both are no-ops).
    pub fn new(comm: &'c dyn Comm, geom: CellGeometry, partition: Partition) -> Decomposition<'c> {
        assert_eq!(
            partition.n_ranks(),
            comm.size(),
            "a partition of another comm"
        );
        Decomposition {
            comm,
            geom,
            partition,
            halo: None,
            at: Vec::new(),
            owned: Vec::new(),
            layout: BlockLayout::from_lengths(&vec![0; comm.size()], comm.rank()),
            received: 0,
            rebalance_threshold: crate::partition::REBALANCE_IMBALANCE,
            rebalances: 0,
            origin_moves: 0,
            added_from: None,
        }
    }

    /// The state a checkpoint keeps ([`DecompositionState`]).
    pub fn state(&self) -> DecompositionState {
        DecompositionState {
            n_ranks: self.comm.size(),
            rank: self.comm.rank(),
            geom: self.geom,
            partition: self.partition.clone(),
            received: self.received,
            rebalance_threshold: self.rebalance_threshold,
            rebalances: self.rebalances,
            origin_moves: self.origin_moves,
        }
    }

    /// The rank of `comm` from its checkpoint's `state`, to be refreshed (`Solver::refresh_on`)
    /// on the owned particles the same checkpoint kept ([`Self::owned_particles`]): that
    /// refresh migrates nothing, sorts them into the order they had and builds the halo they
    /// had. Refused when `state` is another rank's or of another number of ranks.
    pub fn restore(comm: &'c dyn Comm, state: DecompositionState) -> Result<Self, String> {
        if state.n_ranks != comm.size() || state.rank != comm.rank() {
            return Err(format!(
                "the checkpoint is of rank {} of {}, this is rank {} of {}",
                state.rank,
                state.n_ranks,
                comm.rank(),
                comm.size()
            ));
        }
        let mut d = Decomposition::new(comm, state.geom, state.partition);
        d.received = state.received;
        d.rebalance_threshold = state.rebalance_threshold;
        d.rebalances = state.rebalances;
        d.origin_moves = state.origin_moves;
        Ok(d)
    }

    /// The owned particles of the local set `parts` (in their order, without the halo copies):
    /// what a checkpoint of this rank keeps.
    pub fn owned_particles(&self, parts: &Particles) -> Particles {
        let mut owned = parts.clone();
        if self.halo.is_some() {
            owned.retain(&self.owned);
        }
        owned
    }

    /// Refreshes so far at which the cells' origin moved (module doc, "A moving origin").
    pub fn origin_moves(&self) -> usize {
        self.origin_moves
    }

    /// The same with another rebalancing threshold (max rank work / mean; infinite: never).
    pub fn with_rebalance_threshold(mut self, threshold: f64) -> Decomposition<'c> {
        self.rebalance_threshold = threshold;
        self
    }

    /// Rebalances so far (module doc, "Rebalancing").
    pub fn rebalances(&self) -> usize {
        self.rebalances
    }

    /// The communicator.
    pub fn comm(&self) -> &'c dyn Comm {
        self.comm
    }

    /// The halo of the current local set (None before the first refresh).
    pub fn halo(&self) -> Option<&Halo> {
        self.halo.as_ref()
    }

    /// Particles this rank received from other ranks by migration so far.
    pub fn received(&self) -> usize {
        self.received
    }

    /// Number of owned particles of the current local set.
    pub fn n_owned(&self) -> usize {
        self.layout.local().len()
    }

    /// Phase 1 of the step on this rank, up to the sort (module doc, steps 1-3): keep the owned
    /// particles, migrate, sort them, build the halo, sort the local set in the cells of
    /// `self.geom`. Returns that geometry's origin for the cells of the local set. Collective.
    pub(crate) fn rebuild_local_set(
        &mut self,
        parts: &mut Particles,
        support: f64,
    ) -> CellGeometry {
        assert_eq!(
            self.geom.cell.to_bits(),
            support.to_bits(),
            "the cells of the partition are not the neighbour search's"
        );
        if self.halo.take().is_some() {
            let keep = std::mem::take(&mut self.owned);
            parts.retain(&keep);
        } else {
            assert_eq!(
                parts.n_owned,
                parts.len(),
                "the first set holds owned particles"
            );
        }
        // The one-rank cells: their origin follows the lowest particle (module doc, "A moving
        // origin").
        let g = CellGeometry::global(self.comm, &parts.pos, support, self.geom.dim);
        if g != self.geom {
            self.geom = g;
            self.origin_moves += 1;
        }
        // Particles added since the last refresh come after all the others, in the order
        // (of ids) one rank appends them in: migrated on their own, then appended.
        let added = self.added_from.take().map(|k| split_off(parts, k));
        let m = migrate(parts, &self.geom, &self.partition, self.comm);
        self.received += m.received.iter().sum::<usize>();
        if let Some(mut added) = added {
            let m = migrate(&mut added, &self.geom, &self.partition, self.comm);
            self.received += m.received.iter().sum::<usize>();
            let mut by_id: Vec<usize> = (0..added.len()).collect();
            by_id.sort_by_key(|&i| added.id[i]);
            let mut buf = Vec::new();
            crate::exchange::pack(&added, &by_id, &mut buf);
            crate::exchange::unpack_append(parts, &buf);
            parts.n_owned = parts.len();
        }
        let (origin, dim) = (self.geom.origin, self.geom.dim);
        let perm = CellGrid::sort_order_at(origin, &parts.pos, support, dim);
        parts.permute(&perm);
        if let Some(partition) = self.rebalanced(parts) {
            self.partition = partition;
            self.rebalances += 1;
            let m = migrate(parts, &self.geom, &self.partition, self.comm);
            self.received += m.received.iter().sum::<usize>();
            let perm = CellGrid::sort_order_at(origin, &parts.pos, support, dim);
            parts.permute(&perm);
        }
        let halo = Halo::build(parts, &self.geom, &self.partition, self.comm);
        let n_owned = halo.n_owned();
        let perm = CellGrid::sort_order_at(origin, &parts.pos, support, dim);
        parts.permute(&perm);
        parts.n_owned = n_owned;
        self.at = vec![0; perm.len()];
        for (s, &k) in perm.iter().enumerate() {
            self.at[k] = s;
        }
        debug_assert!(self.at[..n_owned].windows(2).all(|w| w[0] < w[1]));
        self.owned = perm.iter().map(|&k| k < n_owned).collect();
        self.layout = BlockLayout::new(self.comm, n_owned);
        self.halo = Some(halo);
        self.geom
    }

    /// A new partition of the occupied cells if the owned work of the ranks (`parts`: this
    /// rank's owned particles, sorted by cell) is out of balance (module doc, "Rebalancing");
    /// None otherwise. Collective: one all-gather of the rank totals, and when rebalancing one
    /// of the cell counts and one of the cells' keys and weights.
    fn rebalanced(&self, parts: &Particles) -> Option<Partition> {
        let (keys, weights) = owned_cell_work(parts, &self.geom);
        let size = self.comm.size();
        let totals = self
            .comm
            .all_gather_f64(&[weights.iter().sum()], &vec![1; size]);
        let total: f64 = totals.iter().sum();
        let imbalance = if total > 0.0 {
            totals.iter().copied().fold(0.0, f64::max) / (total / size as f64)
        } else {
            1.0
        };
        if !crate::partition::needs_rebalance(imbalance, self.rebalance_threshold) {
            return None;
        }
        let counts: Vec<usize> = self
            .comm
            .all_gather_u64(keys.len() as u64)
            .into_iter()
            .map(|n| n as usize)
            .collect();
        let bits: Vec<f64> = keys.iter().map(|&k| f64::from_bits(k)).collect();
        // Ranks own contiguous ranges of the key line in rank order and every cell's
        // particles are on its owner, so the concatenation is sorted and has no repeats.
        let all_keys: Vec<u64> = self
            .comm
            .all_gather_f64(&bits, &counts)
            .into_iter()
            .map(f64::to_bits)
            .collect();
        let all_weights = self.comm.all_gather_f64(&weights, &counts);
        Some(
            Partition::balanced(&all_keys, &all_weights, size)
                .expect("the gathered cells are sorted, their weights counts"),
        )
    }

    /// Overwrite the copies' entries of `v` (one per particle, sorted order) with their
    /// owners'. Collective.
    fn share<T: Wire>(&self, v: &mut [T]) {
        let halo = self.halo.as_ref().expect("a refreshed local set");
        assert_eq!(v.len(), self.at.len(), "values of another set");
        let mut h: Vec<T> = self.at.iter().map(|&s| v[s]).collect();
        halo.refresh(self.comm, &mut h);
        let n_owned = halo.n_owned();
        for (k, &s) in self.at.iter().enumerate().skip(n_owned) {
            v[s] = h[k];
        }
    }

    /// The owned rows in sorted order.
    fn owned_rows(&self) -> &[usize] {
        &self.at[..self.n_owned()]
    }

    /// BiCGSTAB on the owned rows (module doc, "The PPE"), warm-started from `p` (sorted
    /// order); the copies' entries of `p` come from their owners afterwards. The multigrid's
    /// coarse levels are kept between steps in `kept` and rebuilt by the one-rank rule
    /// (`step::KeptHierarchy`; the iteration counts it reads are global, so every rank keeps
    /// and rebuilds at the same step). A multigrid solve that does not converge is continued
    /// with Jacobi and its levels dropped, as on one rank (`step::solve_ppe`).
    pub(crate) fn solve_ppe(
        &self,
        sys: &mut PpeSystem,
        p: &mut [f64],
        parts: &Particles,
        prm: &SolverParams,
        kept: &mut Option<KeptHierarchy>,
    ) -> (SolveStats, bool) {
        let halo = self.halo.as_ref().expect("a refreshed local set");
        sys.keep_rows(|s| self.owned[s]);
        let sys = &*sys;
        let op = crate::dppe::DistributedPpe::new(sys, halo, self.comm, self.at.clone());
        let red = crate::dppe::GlobalSums::new(self.comm, self.n_owned());
        let b = op.rhs();
        let mut x = op.owned_of(p);
        let (tol, max) = (prm.ppe_tolerance, prm.ppe_max_iterations);
        let bicgstab = crate::dppe::bicgstab_in;
        let (stats, built) = match prm.ppe_preconditioner {
            PpePreconditioner::Jacobi => {
                let jacobi = Jacobi::of(&op);
                (bicgstab(&op, &jacobi, &red, &b, &mut x, tol, max), false)
            }
            PpePreconditioner::Multigrid => {
                // A kept hierarchy's counters go on with it; a fresh one starts its own.
                let (mg, built, counters) = match kept.take().filter(|k| k.is_fresh_enough()) {
                    Some(k) => {
                        let counters = (k.steps, k.best_iterations, k.penalty);
                        let mg = DistributedMultigrid::with_kept(
                            sys,
                            halo,
                            self.comm,
                            op.at(),
                            &parts.pos,
                            k.hierarchy,
                        );
                        (mg, false, Some(counters))
                    }
                    None => {
                        let mg = DistributedMultigrid::build(
                            sys,
                            halo,
                            self.comm,
                            op.at(),
                            &parts.pos,
                            prm.dx,
                            prm.dim,
                            MultigridOptions::default(),
                        );
                        (mg, true, None)
                    }
                };
                let first = bicgstab(&op, &mg, &red, &b, &mut x, tol, max);
                if first.converged {
                    let mut k = KeptHierarchy::new(mg.into_hierarchy());
                    if let Some((steps, best, penalty)) = counters {
                        (k.steps, k.best_iterations, k.penalty) = (steps, best, penalty);
                    }
                    k.record(first.iterations);
                    *kept = Some(k);
                    (first, built)
                } else {
                    drop(mg);
                    if self.any(x.iter().any(|v| !v.is_finite())) {
                        x.iter_mut().for_each(|v| *v = 0.0);
                    }
                    let jacobi = Jacobi::of(&op);
                    let then = bicgstab(&op, &jacobi, &red, &b, &mut x, tol, max);
                    let stats = SolveStats {
                        iterations: first.iterations + then.iterations,
                        ..then
                    };
                    (stats, built)
                }
            }
        };
        for (&s, &v) in self.owned_rows().iter().zip(&x) {
            p[s] = v;
        }
        self.share(p);
        (stats, built)
    }

    /// Whether `local` holds on some rank. Collective.
    fn any(&self, local: bool) -> bool {
        self.comm.max(if local { 1.0 } else { 0.0 }) > 0.0
    }
}

impl Ranks<'_> {
    /// sum_i f(i) over the owned rows of the `n` particles of the local set, on every rank the
    /// bits of `reduce::sum` over all particles on one rank. Collective.
    pub fn sum<F>(&self, n: usize, f: F) -> f64
    where
        F: Fn(usize) -> f64 + Sync,
    {
        match self {
            Ranks::One => reduce::sum(n, f),
            Ranks::Many(d) => {
                let rows = d.owned_rows();
                d.layout.sum(d.comm, |k| f(rows[k]))
            }
        }
    }

    /// [`Self::sum`] of K values at once (`reduce::sum_array`'s bits). Collective.
    pub fn sum_array<const K: usize, F>(&self, n: usize, f: F) -> [f64; K]
    where
        F: Fn(usize) -> [f64; K] + Sync,
    {
        match self {
            Ranks::One => reduce::sum_array(n, f),
            Ranks::Many(d) => {
                let rows = d.owned_rows();
                d.layout.sum_array(d.comm, |k| f(rows[k]))
            }
        }
    }

    /// max(0, max_i f(i)) over the owned rows of all ranks (`reduce::max`). Collective.
    pub fn max<F>(&self, n: usize, f: F) -> f64
    where
        F: Fn(usize) -> f64 + Sync + Send,
    {
        match self {
            Ranks::One => reduce::max(n, f),
            Ranks::Many(d) => {
                let rows = d.owned_rows();
                d.comm.max(reduce::max(rows.len(), |k| f(rows[k])))
            }
        }
    }

    /// The element-wise sum over the ranks of `local` (the same length on every rank), added
    /// in rank order; `local` itself on one rank. For sums whose terms the ranks split among
    /// them (probes: each rank's owned particles), so they equal one rank's up to the order of
    /// the additions. Collective.
    pub fn sum_vec(&self, local: &[f64]) -> Vec<f64> {
        match self {
            Ranks::One => local.to_vec(),
            Ranks::Many(d) => crate::comm::gathered_fold(d.comm, local, |s, v| s + v),
        }
    }

    /// The element-wise largest value over the ranks of `local` (the same length on every
    /// rank; [`Comm::max_elementwise`]: one all-reduce under MPI, whose NaN rule is the MPI
    /// library's; the values reduced are finite or -inf unless the step blew up, which the
    /// step's checks stop); `local` itself on one rank. Collective.
    pub fn max_vec(&self, local: &[f64]) -> Vec<f64> {
        match self {
            Ranks::One => local.to_vec(),
            Ranks::Many(d) => d.comm.max_elementwise(local),
        }
    }

    /// Remove the particles of the local set with `!keep[i]` (indexed like it). On one rank
    /// that is all; on a rank of several the halo copies go too, as at the start of the next
    /// refresh (which then builds the halo of the owned particles left): a copy's particle
    /// is removed, or kept, by its owner. Call a refresh before the next step.
    pub fn retain(&mut self, parts: &mut Particles, keep: &[bool]) {
        match self {
            Ranks::One => parts.retain(keep),
            Ranks::Many(d) => {
                // Without a halo (before the first refresh, e.g. resumed) all are owned.
                let owned_kept: Vec<bool> = match d.halo {
                    Some(_) => keep.iter().zip(&d.owned).map(|(&k, &o)| k && o).collect(),
                    None => keep.to_vec(),
                };
                parts.retain(&owned_kept);
                d.owned = vec![true; parts.len()];
                d.halo = None;
            }
        }
    }

    /// This rank (0 on one rank).
    pub fn rank(&self) -> usize {
        match self {
            Ranks::One => 0,
            Ranks::Many(d) => d.comm.rank(),
        }
    }

    /// The number of ranks (1 on one rank).
    pub fn size(&self) -> usize {
        match self {
            Ranks::One => 1,
            Ranks::Many(d) => d.comm.size(),
        }
    }

    /// Number of owned rows of all ranks with `f(i)`. Collective.
    pub fn count(&self, n: usize, f: impl Fn(usize) -> bool) -> usize {
        match self {
            Ranks::One => (0..n).filter(|&i| f(i)).count(),
            Ranks::Many(d) => {
                let c = d.owned_rows().iter().filter(|&&i| f(i)).count();
                d.comm.sum_u64(c as u64) as usize
            }
        }
    }

    /// Mark the particles appended to the owned set `parts` from now until the next refresh as
    /// added (inflow buffers): that refresh puts them after all the others, in the order of
    /// their ids, wherever they migrate, as one rank has them after its particles. Call it on
    /// every rank before the same refresh, after a [`Self::retain`] (nothing on one rank).
    pub fn begin_adding(&mut self, parts: &Particles) {
        if let Ranks::Many(d) = self {
            assert!(d.halo.is_none(), "added particles follow a retain");
            d.added_from = Some(parts.len());
        }
    }

    /// Whether a particle at `x` added to this rank's set now would be owned by this rank: its
    /// cell, in the geometry and partition of the last refresh, is this rank's (always on one
    /// rank). A particle placed on another rank would migrate there at the next refresh; placed
    /// on its owner it comes after the owner's particles of its cell, as on one rank (module
    /// doc, "The local set of a rank").
    pub fn would_own(&self, x: crate::Vec3) -> bool {
        match self {
            Ranks::One => true,
            Ranks::Many(d) => d.partition.rank_of(d.geom.key(x)) == d.comm.rank(),
        }
    }

    /// Whether particle i of the local set is owned (always on one rank, and on a rank before
    /// its first refresh, whose set holds owned particles only).
    pub fn owns(&self, i: usize) -> bool {
        match self {
            Ranks::One => true,
            Ranks::Many(d) => d.halo.is_none() || d.owned[i],
        }
    }

    /// The copies' entries of the per-particle field `v` from their owners (nothing on one
    /// rank). Collective.
    pub fn share<T: Wire>(&self, v: &mut [T]) {
        if let Ranks::Many(d) = self {
            d.share(v)
        }
    }

    /// Whether `local` holds on some rank (`local` on one rank). Collective.
    pub fn any(&self, local: bool) -> bool {
        match self {
            Ranks::One => local,
            Ranks::Many(d) => d.any(local),
        }
    }
}

/// The particles `k..` of `parts`, removed from it, as a set of their own.
fn split_off(parts: &mut Particles, k: usize) -> Particles {
    let tail: Vec<usize> = (k..parts.len()).collect();
    let mut buf = Vec::new();
    crate::exchange::pack(parts, &tail, &mut buf);
    let keep: Vec<bool> = (0..parts.len()).map(|i| i < k).collect();
    parts.retain(&keep);
    let mut out = Particles::default();
    crate::exchange::unpack_append(&mut out, &buf);
    out.n_owned = out.len();
    out
}

/// The start of a decomposed run: the whole particle set `global` sorted by cell (the order a
/// one-rank run starts from, `CellGrid::sort_order`), its occupied cells split among the ranks
/// of `comm` by their work (the rebalancing's weights, [`owned_cell_work`]) in Morton order, and
/// this rank's particles of them with the rank's [`Decomposition`]. Every rank passes the same
/// set (each builds the whole model); the first `Solver::refresh_on` then builds the halos.
pub fn decompose<'c>(
    comm: &'c dyn Comm,
    mut global: Particles,
    support: f64,
    dim: crate::dim::Dim,
) -> Result<(Particles, Decomposition<'c>), String> {
    let perm = CellGrid::sort_order(&global.pos, support, dim);
    global.permute(&perm);
    let geom = CellGeometry::of_grid(&CellGrid::build(&global.pos, support, dim));
    let (keys, weights) = owned_cell_work(&global, &geom);
    let partition = Partition::balanced(&keys, &weights, comm.size())
        .map_err(|e| format!("the partition of the model's cells: {e:?}"))?;
    let rank = comm.rank();
    let keep: Vec<bool> = global
        .pos
        .iter()
        .map(|&x| partition.rank_of(geom.key(x)) == rank)
        .collect();
    global.retain(&keep);
    Ok((global, Decomposition::new(comm, geom, partition)))
}

/// The occupied cells of `parts` (sorted by cell in `geom`) and their work: the moving
/// particles (fluid and inflow rows) of each cell, plus its wall particles if the cell holds a
/// moving one (walls beside water are PPE rows with markers; dry walls cost next to nothing).
fn owned_cell_work(parts: &Particles, geom: &CellGeometry) -> (Vec<u64>, Vec<f64>) {
    let grid = CellGrid::build_at(geom.origin, &parts.pos, geom.cell, geom.dim);
    let weights = (0..grid.keys().len())
        .map(|c| {
            let moving = grid
                .cell_range(c)
                .filter(|&i| parts.kind[i].moves())
                .count();
            let walls = if moving > 0 {
                grid.cell_range(c).len() - moving
            } else {
                0
            };
            (moving + walls) as f64
        })
        .collect();
    (grid.keys().to_vec(), weights)
}

#[cfg(test)]
mod tests;
