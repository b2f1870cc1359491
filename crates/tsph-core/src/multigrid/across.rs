//! The multigrid across ranks (issue 17, `dppe.rs`): the first coarse level of the one-rank
//! hierarchy assembled from every rank's owned rows, replicated on every rank, with the fine
//! smoothing on each rank's owned rows.
//!
//! # Why the one-rank first level can be assembled across ranks
//! The first-level aggregates are the cells of edge 2 dx of a grid fixed by position (origin
//! half a spacing below the lowest particle, `mod.rs`). With the origin the minimum over all
//! ranks, every rank names the aggregate of any particle it holds, owned or halo copy, by the
//! same cell coordinate, and the global aggregates are the union of the ranks' cells, numbered in
//! Morton order of the cells as on one rank. Row I of the Galerkin operator
//!
//!   A_1 = P_f^T (A_ff + A_fw W) P_f,  (A_1)_IJ = sum_{i in I} [ A_ii d_{I J}
//!          + sum_{j fluid} A_ij [j in J] + sum_{d wall} A_id sum_{m fluid in J} w_dm ]
//!
//! is a sum over the fluid rows i of I, so it splits into the sums over each rank's owned
//! members: rank r computes, for every aggregate I with owned members, the entries
//! (J, sum over its members of I) with a sparse accumulator, the columns J of neighbour rows
//! held as halo copies included (their cell is known from their position; their row kind is
//! their owner's, refreshed once). The wall prolongation (W P_f)_d of a wall row d needs the
//! marker's fluid neighbours, which only d's owner is sure to hold (the halo covers the markers
//! of owned walls only); so each owner computes it for its walls and sends it to the ranks
//! holding copies of them (one all-to-all along the halo's send lists). Every rank then
//! all-gathers these partial rows (rank order; within a rank ascending I) and adds them per
//! (I, J) in that order, so every rank builds the same A_1. Below A_1 the one-rank code builds
//! the coarser levels and the dense LU, redundantly on every rank: the coarse levels are a
//! small fraction of the work (a few hundred rows at the bottom).
//!
//! A_1 equals the one-rank A_1 up to the rounding of the split sums (an aggregate cut by a rank
//! boundary sums its members' terms in two partial sums; on one rank there is one partial sum
//! and 0 + s = s, so the bits are the one-rank ones).
//!
//! # One application z = M^-1 r
//! On the owned rows, with z on the system's rows of the rank (copies included):
//! 1. z_i = omega r_i / A_ii (owned rows).
//! 2. Halo refresh of z (one all-to-all): the copies get their owners' z.
//! 3. t_i = r_i - (A z)_i on owned rows (reads owned and copies, as the operator).
//! 4. rc_I = sum_{i in I} t_i: each rank's partial sums over its owned members, all-gathered
//!    (one all-gather) and added in rank order.
//! 5. e_c = the one-rank coarse cycle on rc (the same on every rank).
//! 6. z_i += s e_c(I(i)) on owned fluid rows, z_d += s (W P_f e_c)_d on owned wall rows.
//!
//! Two collectives per application. M is a fixed linear operator (every step is linear in r, in
//! a fixed order), so BiCGSTAB stays exact; on N ranks M is the one-rank M up to the rounding of
//! A_1's and rc's split sums, so the iteration count is the one-rank count. On one rank every
//! step is the one-rank `Multigrid::apply`, bit for bit. Measured on the 2D tank of dppe's tests
//! (1416 fluid rows, A_1 of 3805 entries): 8 iterations on 1, 2, 3 and 4 ranks (the per-rank
//! block Jacobi: 8, 17, 22, 24), the solution within 6.1e-16 of max |p| of the one-rank
//! solution, A_1 bit-identical on 2 ranks and in all but one entry on 3 and 4 (1.0e-16 of the
//! largest diagonal); under MPI on 2 ranks (`tsph_mpi_selftest`) 8 iterations as on one rank.
//!
//! Cost. The replicated part is A_1 and below, about an eighth of the fluid rows in 3D (a
//! quarter in 2D): its build (the all-gather of the partial rows, the coarser Galerkin products,
//! the LU) and its cycle in every application are not divided among the ranks, and every rank
//! stores it. That is the "gathered where they get small" at the first coarse level; on
//! many ranks or large models the first levels would have to stay distributed (the same partial
//! rows, sent to the owner of each aggregate instead of to every rank) and only a level of a few
//! thousand rows be gathered. Not done here.
//!
//! Set up once per solve with eight collectives (the row kinds of the copies, the origin, the
//! cells, the copies' wall prolongation, the partial rows and their lengths, the coarse rows of
//! each rank and their count). The coarse levels can be kept for the next steps as `Hierarchy`
//! is on one rank ([`DistributedMultigrid::with_kept`]): the rows are then mapped onto the kept
//! aggregates by position with four of the eight collectives and no Galerkin product.

use super::coarse::Accumulator;
use super::*;
use crate::comm::Comm;
use crate::exchange::Halo;

/// The row kind as a wire value (f64 carries small integers exactly).
fn code(r: Row) -> f64 {
    match r {
        Row::Fluid => 0.0,
        Row::Wall => 1.0,
        Row::Dirichlet => 2.0,
    }
}

fn decode(v: f64) -> Row {
    match v as u32 {
        0 => Row::Fluid,
        1 => Row::Wall,
        _ => Row::Dirichlet,
    }
}

/// What the coarse levels of a [`DistributedMultigrid`] come from.
enum Basis {
    /// Built for this system (A_1 from the ranks' partial rows).
    Fresh {
        dx: f64,
        dim: Dim,
        opts: MultigridOptions,
    },
    /// Kept from an earlier step.
    Kept(Hierarchy),
}

/// Work vectors of one application.
struct Work {
    /// z and t on the rank's system rows; z in the halo's order for the refresh.
    z: Vec<f64>,
    t: Vec<f64>,
    halo_order: Vec<f64>,
    /// This rank's partial sums of rc over its coarse rows.
    partial: Vec<f64>,
    filled: Vec<bool>,
    coarse: Vec<[Vec<f64>; 3]>,
}

/// The multigrid preconditioner of a PPE solved across ranks (module doc), on the owned rows of
/// this rank in owned order (the vectors of `dppe::DistributedPpe`). `apply` is a collective.
pub struct DistributedMultigrid<'a> {
    sys: &'a PpeSystem<'a>,
    halo: &'a Halo,
    comm: &'a dyn Comm,
    /// System row of each particle of the local set (owned then copies).
    at: Vec<usize>,
    hier: Hierarchy,
    /// Global first-level aggregate of every fluid row of the local set (NONE otherwise).
    agg: Vec<u32>,
    /// W P_f of the wall rows of the local set: owned walls computed here, copies from their
    /// owners (empty rows elsewhere).
    wall: WallProlongation,
    /// The owned fluid rows by aggregate, aggregates numbered in this rank's list `mine`.
    local: Transfer,
    /// Global coarse row of each of this rank's aggregates, then of every rank's in rank order.
    all_rows: Vec<u32>,
    counts: Vec<usize>,
    work: Mutex<Work>,
}

impl<'a> DistributedMultigrid<'a> {
    /// The preconditioner of `sys`, assembled over this rank's set (owned particles
    /// `0..halo.n_owned()` then the copies of `halo`), `at[k]` the system row of particle k of
    /// that set, `pos` the positions by system row, `dx` the particle spacing. The copies' rows
    /// of `sys` are not used (they may be made Dirichlet, `PpeSystem::keep_rows`): the copies'
    /// kinds and wall prolongations come from their owners. A collective.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        sys: &'a PpeSystem<'a>,
        halo: &'a Halo,
        comm: &'a dyn Comm,
        at: &[usize],
        pos: &[Vec3],
        dx: f64,
        dim: Dim,
        opts: MultigridOptions,
    ) -> DistributedMultigrid<'a> {
        Self::make(sys, halo, comm, at, pos, Basis::Fresh { dx, dim, opts })
    }

    /// The preconditioner of `sys` on the coarse levels `kept` of an earlier step (the rows
    /// mapped onto its aggregates by position, as `FineMap::of` does on one rank; rows in cells
    /// it does not have get no coarse correction): four collectives (the copies' row kinds,
    /// their wall prolongations, the coarse rows of each rank and their count) instead of
    /// eight, and no Galerkin products. Every rank must pass the same `kept` (the
    /// [`Self::into_hierarchy`] of the same earlier solve). A collective.
    pub fn with_kept(
        sys: &'a PpeSystem<'a>,
        halo: &'a Halo,
        comm: &'a dyn Comm,
        at: &[usize],
        pos: &[Vec3],
        kept: Hierarchy,
    ) -> DistributedMultigrid<'a> {
        Self::make(sys, halo, comm, at, pos, Basis::Kept(kept))
    }

    /// The coarse levels, to keep for the next steps ([`Self::with_kept`]).
    pub fn into_hierarchy(self) -> Hierarchy {
        self.hier
    }

    fn make(
        sys: &'a PpeSystem<'a>,
        halo: &'a Halo,
        comm: &'a dyn Comm,
        at: &[usize],
        pos: &[Vec3],
        basis: Basis,
    ) -> DistributedMultigrid<'a> {
        let n = sys.rows.len();
        let n_owned = halo.n_owned();
        assert_eq!(at.len(), n, "one system row per particle");
        assert_eq!(pos.len(), n, "one position per system row");
        let size = comm.size();
        let mut owned = vec![false; n];
        for &s in &at[..n_owned] {
            owned[s] = true;
        }

        // The row kinds of the copies: their owners' (collective 1).
        let mut h: Vec<f64> = at.iter().map(|&s| code(sys.rows[s])).collect();
        halo.refresh_f64(comm, &mut h);
        let mut rows = vec![Row::Dirichlet; n];
        for (k, &s) in at.iter().enumerate() {
            rows[s] = if k < n_owned {
                sys.rows[s]
            } else {
                decode(h[k])
            };
        }

        let (origin, cell, dim) = match &basis {
            Basis::Kept(h) => (h.origin, h.cell, h.dim),
            Basis::Fresh { dx, dim, .. } => {
                // The origin of `Hierarchy::build`: half a spacing below the lowest particle
                // of all ranks (min is exact, so the one-rank value; collective 2).
                let mut lo = [f64::INFINITY; 3];
                for &s in &at[..n_owned] {
                    let x = pos[s];
                    lo = [lo[0].min(x.x), lo[1].min(x.y), lo[2].min(x.z)];
                }
                let all_lo = comm.all_gather_f64(&lo, &vec![3; size]);
                for c in all_lo.chunks_exact(3) {
                    for a in 0..3 {
                        lo[a] = lo[a].min(c[a]);
                    }
                }
                let lo = Vec3::new(lo[0], lo[1], lo[2]);
                let origin = if lo.is_finite() {
                    lo - Vec3::splat(0.5 * dx)
                } else {
                    Vec3::ZERO
                };
                (origin, 2.0 * dx, *dim)
            }
        };
        let coord = |s: usize| CellGrid::coord(origin, cell, dim, pos[s]);

        // This rank's aggregates of its owned fluid rows, in Morton order of the cells (on
        // kept levels only the rows of cells the levels have).
        let coords: Vec<Option<[u32; 3]>> = (0..n)
            .map(|s| {
                let c = (owned[s] && rows[s] == Row::Fluid).then(|| coord(s))?;
                match &basis {
                    Basis::Kept(h) if h.cells.find(c) == NONE => None,
                    _ => Some(c),
                }
            })
            .collect();
        let (local, lcoords) = Transfer::of(&coords);
        drop(coords);

        // Every rank's cells (collective 3): the global aggregates, in Morton order (kept:
        // the kept levels' cells).
        let fresh_cells = match &basis {
            Basis::Kept(_) => None,
            Basis::Fresh { .. } => {
                let mine: Vec<u64> = lcoords.iter().flat_map(|c| c.map(u64::from)).collect();
                let got = comm.all_to_all_u64(&vec![mine; size]);
                let mut gcoords: Vec<[u32; 3]> = got
                    .iter()
                    .flat_map(|v| {
                        v.chunks_exact(3)
                            .map(|c| [c[0], c[1], c[2]].map(|x| x as u32))
                    })
                    .collect();
                gcoords.sort_unstable_by_key(|&c| morton(c));
                gcoords.dedup();
                Some((CellIndex::of(&gcoords), gcoords))
            }
        };
        let cells = match (&basis, &fresh_cells) {
            (Basis::Kept(h), _) => &h.cells,
            (_, Some((c, _))) => c,
            _ => unreachable!("fresh cells above"),
        };
        let mine_rows: Vec<u32> = lcoords.iter().map(|&c| cells.find(c)).collect();
        let agg: Vec<u32> = (0..n)
            .map(|s| {
                if rows[s] == Row::Fluid {
                    cells.find(coord(s))
                } else {
                    NONE
                }
            })
            .collect();

        // W P_f of the owned walls (`sys`'s wall rows are owned), then the copies' rows from
        // their owners along the halo's send lists (collective 4): per particle its length, then
        // (aggregate, weight) pairs.
        let owned_wall = WallProlongation::of(
            sys,
            &Transfer {
                agg: agg.clone(),
                off: vec![0],
                members: Vec::new(),
            },
        );
        let msgs: Vec<Vec<f64>> = halo
            .send_lists()
            .iter()
            .map(|l| {
                let mut out = Vec::new();
                for &k in l {
                    let s = at[k];
                    let (a, b) = (owned_wall.off[s] as usize, owned_wall.off[s + 1] as usize);
                    out.push((b - a) as f64);
                    for q in a..b {
                        out.push(owned_wall.agg[q] as f64);
                        out.push(owned_wall.w[q]);
                    }
                }
                out
            })
            .collect();
        let got = comm.all_to_all_f64(&msgs);
        let mut copy_rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
        let mut k = n_owned;
        for (src, buf) in got.iter().enumerate() {
            let mut q = 0;
            for _ in 0..halo.recv_counts()[src] {
                let len = buf[q] as usize;
                q += 1;
                let row = &mut copy_rows[at[k]];
                for _ in 0..len {
                    row.push((buf[q] as u32, buf[q + 1]));
                    q += 2;
                }
                k += 1;
            }
            assert_eq!(q, buf.len(), "rank {src} sent another wall prolongation");
        }
        let mut wall = WallProlongation {
            off: vec![0],
            agg: Vec::new(),
            w: Vec::new(),
        };
        for s in 0..n {
            if owned[s] {
                let (a, b) = (owned_wall.off[s] as usize, owned_wall.off[s + 1] as usize);
                wall.agg.extend_from_slice(&owned_wall.agg[a..b]);
                wall.w.extend_from_slice(&owned_wall.w[a..b]);
            } else {
                for &(c, v) in &copy_rows[s] {
                    wall.agg.push(c);
                    wall.w.push(v);
                }
            }
            wall.off.push(wall.agg.len() as u32);
        }
        drop(copy_rows);
        drop(owned_wall);

        let hier = match basis {
            Basis::Kept(h) => h,
            Basis::Fresh { opts, .. } => {
                let (cells, gcoords) = fresh_cells.expect("fresh cells above");
                assemble_levels(
                    sys, comm, &rows, &agg, &wall, &local, &mine_rows, cells, gcoords, origin,
                    cell, dim, opts,
                )
            }
        };

        // The coarse rows of every rank's partial residual sums (collectives 7, 8).
        let counts: Vec<usize> = comm
            .all_gather_u64(mine_rows.len() as u64)
            .into_iter()
            .map(|l| l as usize)
            .collect();
        let mine: Vec<u64> = mine_rows.iter().map(|&r| r as u64).collect();
        let all_rows: Vec<u32> = comm
            .all_to_all_u64(&vec![mine; size])
            .concat()
            .into_iter()
            .map(|r| r as u32)
            .collect();

        let work = Work {
            z: vec![0.0; n],
            t: vec![0.0; n],
            halo_order: vec![0.0; n],
            partial: vec![0.0; local.n_coarse()],
            filled: vec![false; hier.cells.keys.len()],
            coarse: hier
                .levels
                .iter()
                .map(|l| std::array::from_fn(|_| vec![0.0; l.a.n()]))
                .collect(),
        };
        DistributedMultigrid {
            sys,
            halo,
            comm,
            at: at.to_vec(),
            hier,
            agg,
            wall,
            local,
            all_rows,
            counts,
            work: Mutex::new(work),
        }
    }

    /// The coarse levels (the same on every rank).
    pub fn hierarchy(&self) -> &Hierarchy {
        &self.hier
    }

    /// Rows per coarse level (the fine level is spread over the ranks).
    pub fn coarse_sizes(&self) -> Vec<usize> {
        self.hier.levels.iter().map(|l| l.a.n()).collect()
    }
}

impl Preconditioner for DistributedMultigrid<'_> {
    fn apply(&self, r: &[f64], z_out: &mut [f64]) {
        let n_owned = self.halo.n_owned();
        assert_eq!((r.len(), z_out.len()), (n_owned, n_owned));
        let mut guard = self.work.lock().unwrap_or_else(|e| e.into_inner());
        let work = &mut *guard;
        let (sys, at) = (self.sys, &self.at);
        let omega = self.hier.opts.omega;
        // 1. Pre-smoothing from zero on the owned rows.
        let z = &mut work.z;
        for (k, &s) in at[..n_owned].iter().enumerate() {
            z[s] = omega * r[k] * inv(sys.diag[s]);
        }
        // 2. The copies' z from their owners.
        let h = &mut work.halo_order;
        for (k, &s) in at.iter().enumerate() {
            h[k] = if k < n_owned { z[s] } else { 0.0 };
        }
        self.halo.refresh_f64(self.comm, h);
        for (k, &s) in at.iter().enumerate().skip(n_owned) {
            z[s] = h[k];
        }
        // 3. The residual of the owned rows.
        let z = &work.z;
        let t = &mut work.t;
        for (k, &s) in at[..n_owned].iter().enumerate() {
            t[s] = r[k] - sys.row_times(s, z);
        }
        // 4. Restriction: this rank's partial sums, all of them added in rank order.
        self.local.restrict(t, &mut work.partial);
        let all = self.comm.all_gather_f64(&work.partial, &self.counts);
        let rc = &mut work.coarse[0][0];
        work.filled.iter_mut().for_each(|f| *f = false);
        for (&c, &v) in self.all_rows.iter().zip(&all) {
            let c = c as usize;
            if work.filled[c] {
                rc[c] += v;
            } else {
                rc[c] = v;
                work.filled[c] = true;
            }
        }
        for (c, f) in work.filled.iter().enumerate() {
            if !f {
                rc[c] = 0.0;
            }
        }
        // 5. The coarse cycle, 6. the prolongation onto the owned rows.
        self.hier.cycle(0, &mut work.coarse);
        let ec = &work.coarse[0][1];
        let sc = self.hier.opts.coarse_scale;
        let z = &mut work.z;
        for (k, &s) in at[..n_owned].iter().enumerate() {
            match sys.rows[s] {
                Row::Fluid if self.agg[s] != NONE => z[s] += sc * ec[self.agg[s] as usize],
                Row::Fluid => {}
                Row::Wall => z[s] += sc * self.wall.at(s, ec),
                Row::Dirichlet => {}
            }
            z_out[k] = z[s];
        }
    }
}

/// The levels of a fresh build: A_1 assembled from every rank's partial rows (collectives 5
/// and 6; module doc), then the one-rank coarser levels and LU below it.
#[allow(clippy::too_many_arguments)]
fn assemble_levels(
    sys: &PpeSystem,
    comm: &dyn Comm,
    rows: &[Row],
    agg: &[u32],
    wall: &WallProlongation,
    local: &Transfer,
    mine_rows: &[u32],
    cells: CellIndex,
    gcoords: Vec<[u32; 3]>,
    origin: Vec3,
    cell: f64,
    dim: Dim,
    opts: MultigridOptions,
) -> Hierarchy {
    // This rank's partial rows of A_1 (module doc), the terms in the order of
    // `Hierarchy::build_mapped`: per aggregate, per owned member in row order, its
    // diagonal, then its neighbours in neighbour order.
    let nc = gcoords.len();
    let nl = sys.fluid_nl;
    let n_local = local.n_coarse();
    let rows_per = chunk_len(n_local);
    let chunks: Vec<Vec<f64>> = (0..n_local.div_ceil(rows_per))
        .into_par_iter()
        .map(|ch| {
            let mut acc = Accumulator::new(nc);
            let mut out = Vec::new();
            let (lo, hi) = (ch * rows_per, ((ch + 1) * rows_per).min(n_local));
            for (c, &row) in (lo..hi).zip(&mine_rows[lo..hi]) {
                let (a, b) = (local.off[c] as usize, local.off[c + 1] as usize);
                for &i in &local.members[a..b] {
                    let i = i as usize;
                    acc.push(agg[i], sys.diag[i]);
                    for k in nl.off[i]..nl.off[i + 1] {
                        let j = nl.idx[k] as usize;
                        let v = sys.fluid_vals[k] as f64;
                        match rows[j] {
                            Row::Fluid => acc.push(agg[j], v),
                            Row::Wall => {
                                for q in wall.off[j] as usize..wall.off[j + 1] as usize {
                                    acc.push(wall.agg[q], v * wall.w[q]);
                                }
                            }
                            Row::Dirichlet => {}
                        }
                    }
                }
                out.push(row as f64);
                let len_at = out.len();
                out.push(0.0);
                let mut len = 0usize;
                acc.drain(|j, v| {
                    out.push(j as f64);
                    out.push(v);
                    len += 1;
                });
                out[len_at] = len as f64;
            }
            out
        })
        .collect();
    let buf: Vec<f64> = chunks.concat();
    // Collectives 5, 6: the lengths, the partial rows.
    let lens: Vec<usize> = comm
        .all_gather_u64(buf.len() as u64)
        .into_iter()
        .map(|l| l as usize)
        .collect();
    let all = comm.all_gather_f64(&buf, &lens);
    drop(buf);
    // The segments (start of the pairs, pair count) of each global row in buffer order.
    let mut segs: Vec<(u32, usize, usize)> = Vec::new();
    let mut q = 0;
    while q < all.len() {
        let (row, len) = (all[q] as u32, all[q + 1] as usize);
        segs.push((row, q + 2, len));
        q += 2 + 2 * len;
    }
    // Rows of A_1: the segments of a row in buffer (rank) order as its "members".
    let mut off = vec![0u32; nc + 1];
    for &(r, _, _) in &segs {
        off[r as usize + 1] += 1;
    }
    for c in 0..nc {
        off[c + 1] += off[c];
    }
    let mut fill = off.clone();
    let mut members = vec![0u32; segs.len()];
    for (g, &(r, _, _)) in segs.iter().enumerate() {
        members[fill[r as usize] as usize] = g as u32;
        fill[r as usize] += 1;
    }
    let by_row = Transfer {
        agg: Vec::new(),
        off,
        members,
    };
    let a1 = Csr::galerkin(&by_row, |g, acc| {
        let (_, start, len) = segs[g];
        for p in 0..len {
            let at = start + 2 * p;
            acc.push(all[at] as u32, all[at + 1]);
        }
    });
    drop(all);
    Hierarchy::from_first_level(origin, cell, dim, cells, opts, a1, gcoords)
}
