//! The halo of a rank: which particles of other ranks it must receive so that every row it
//! owns reads the same neighbours as on one rank (domain decomposition, partition.rs; the
//! particle data is shipped and refreshed by exchange.rs's `Halo`).
//!
//! # The rule
//! The cell edge `cell` is at least the kernel support r_s (it is the support in `CellGrid`), so
//! every particle within r_s of a point x lies in the 3^d block of cells around the cell of x
//! (3 x 3 in 2D, 3 x 3 x 3 in 3D). A rank's rows read:
//! - each owned row particle i (fluid, inflow and wall: a wall particle is active if a fluid
//!   particle lies within its support) the particles within r_s of x_i: the 3^d block around
//!   the cell of x_i;
//! - each owned wall particle d the fluid particles within r_s of its virtual marker
//!   x_v = 2 x_w - x_d (boundary.rs): the 3^d block around the cell of x_v. The marker lies
//!   2 |x_w - x_d| from x_d, up to twice the depth of the wall layers (5 dx for the 3 layers of
//!   a tank, about two cells), so these cells are not all within the block of x_d; the test
//!   `the_marker_rule_is_needed` shows a split for which the blocks of the rows alone miss
//!   marker neighbours.
//!
//! The halo of rank r is the particles of the cells of this union that other ranks own
//! ([`Partition::rank_of`] of the cell key `!= r`). The PPE rows read the same neighbours, so
//! the same halo carries the pressure of each solver iteration.
//!
//! # Who decides
//! The receiver: only rank r knows its wall points and markers, so r lists the keys of the cells
//! it needs, grouped by owning rank, sorted and deduplicated ([`HaloRequest`]); one variable
//! all-to-all ([`HaloRequest::exchange`], [`Comm::all_to_all_u64`]) brings every rank the keys
//! asked of it, and the sender answers with its owned particles in those cells
//! ([`send_lists`]), no more: a rank receives only particles of the cells it asked for, so
//! nothing from a rank whose cells are beyond its reach. A request names cells, not particles,
//! so the sender need not know the receiver's walls, and a cell asked for but empty costs one
//! key.
//!
//! # The same cells on every rank
//! `CellGrid::build` puts its origin one cell below the lowest particle of the set it is given,
//! which differs between ranks. The halo uses a [`CellGeometry`] (origin, cell edge,
//! dimension) that is the same on every rank: [`CellGeometry::global`] takes the origin of
//! the whole particle set (the per-axis minimum over the ranks, minus one cell, as
//! `CellGrid::build` of all particles on one rank would), [`CellGeometry::of_grid`] that of a
//! grid of all particles; the keys of the partition must be of the same geometry.
//!
//! Cost: the cells of the owned particles and of their markers are collected and deduplicated
//! first, then expanded to their blocks (3^d keys each), so the work is per occupied cell
//! after one key per particle. If neighbour lists are kept over several steps with a skin, the
//! geometry's cell edge must be the search radius (support + skin), not the support.

use crate::boundary::marker_position;
use crate::comm::Comm;
use crate::dim::Dim;
use crate::neighbours::{morton, CellGrid};
use crate::particles::{Kind, Particles};
use crate::partition::Partition;
use crate::Vec3;

/// Cells of edge `cell` from `origin`, keyed by the Morton code of their coordinate, the same on
/// every rank (module doc).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CellGeometry {
    pub origin: Vec3,
    /// Cell edge, at least the search radius (the kernel support).
    pub cell: f64,
    pub dim: Dim,
}

impl CellGeometry {
    pub fn new(origin: Vec3, cell: f64, dim: Dim) -> CellGeometry {
        assert!(cell > 0.0 && cell.is_finite(), "cell edge {cell}");
        CellGeometry { origin, cell, dim }
    }

    /// The geometry of `grid` (its keys are this geometry's keys).
    pub fn of_grid(grid: &CellGrid) -> CellGeometry {
        let dim = grid.dim().expect("a grid built from particles");
        CellGeometry::new(grid.origin(), grid.cell(), dim)
    }

    /// The geometry `CellGrid::build` would use for the particles of all ranks together (each
    /// rank passing its owned positions): origin one cell below the per-axis minimum over the
    /// ranks (three `Comm::min`, a collective). No particle anywhere: origin 0.
    pub fn global(comm: &dyn Comm, pos: &[Vec3], cell: f64, dim: Dim) -> CellGeometry {
        let lo = pos
            .iter()
            .copied()
            .fold(Vec3::splat(f64::INFINITY), Vec3::min);
        let lo = Vec3::new(comm.min(lo.x), comm.min(lo.y), comm.min(lo.z));
        let origin = if lo.is_finite() {
            lo - Vec3::splat(cell)
        } else {
            Vec3::ZERO
        };
        CellGeometry::new(origin, cell, dim)
    }

    /// The cell coordinate of x (as `CellGrid`: floor((x - origin) / cell), clamped; 2D: y = 1).
    pub fn coord(&self, x: Vec3) -> [u32; 3] {
        CellGrid::coord(self.origin, self.cell, self.dim, x)
    }

    /// The Morton key of the cell of x.
    pub fn key(&self, x: Vec3) -> u64 {
        morton(self.coord(x))
    }

    /// Push the keys of the 3^d block of cells around cell coordinate c (c itself included;
    /// 2D: only the y layer of c). Coordinates below 0 hold no particle and are skipped.
    fn push_block(&self, c: [u32; 3], out: &mut Vec<u64>) {
        let dy: &[i64] = match self.dim {
            Dim::Two => &[0],
            Dim::Three => &[-1, 0, 1],
        };
        for oz in [-1i64, 0, 1] {
            for &oy in dy {
                for ox in [-1i64, 0, 1] {
                    let q = [c[0] as i64 + ox, c[1] as i64 + oy, c[2] as i64 + oz];
                    if q.iter().all(|&v| v >= 0) {
                        out.push(morton(q.map(|v| v as u32)));
                    }
                }
            }
        }
    }
}

/// The cell keys rank `rank` asks of each rank: `per_rank[s]` the keys of cells owned by rank s
/// that it needs (module doc), sorted and without repeats; `per_rank[rank]` is empty.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct HaloRequest {
    pub per_rank: Vec<Vec<u64>>,
}

impl HaloRequest {
    /// The request of rank `rank` for its owned particles `parts` (indices `0..n_owned`;
    /// positions, kinds and the wall points of the wall particles are read): the 3^d blocks
    /// around the cells of the owned particles and of the markers of the owned wall particles,
    /// less the cells `partition` gives to `rank`.
    pub fn build(
        parts: &Particles,
        geom: &CellGeometry,
        partition: &Partition,
        rank: usize,
    ) -> HaloRequest {
        Self::build_with(parts, geom, partition, rank, true)
    }

    /// [`Self::build`], with the marker cells only if `markers` (without them the request is
    /// too small near walls: kept for the test that shows it).
    fn build_with(
        parts: &Particles,
        geom: &CellGeometry,
        partition: &Partition,
        rank: usize,
        markers: bool,
    ) -> HaloRequest {
        assert!(
            rank < partition.n_ranks(),
            "rank {rank} of {}",
            partition.n_ranks()
        );
        // The cells read around: each owned particle's, each owned wall's marker's.
        let mut centres: Vec<(u64, [u32; 3])> = Vec::with_capacity(parts.n_owned);
        for i in 0..parts.n_owned {
            let c = geom.coord(parts.pos[i]);
            centres.push((morton(c), c));
            if markers && parts.kind[i] == Kind::Wall {
                let c = geom.coord(marker_position(parts, i));
                centres.push((morton(c), c));
            }
        }
        centres.sort_unstable();
        centres.dedup();
        let mut keys = Vec::with_capacity(centres.len() * 27);
        for &(_, c) in &centres {
            geom.push_block(c, &mut keys);
        }
        keys.sort_unstable();
        keys.dedup();
        let mut per_rank = vec![Vec::new(); partition.n_ranks()];
        for k in keys {
            let s = partition.rank_of(k);
            if s != rank {
                per_rank[s].push(k);
            }
        }
        HaloRequest { per_rank }
    }

    /// No cell is asked of any rank (one rank, or a rank whose reach stays in its own cells).
    pub fn is_empty(&self) -> bool {
        self.per_rank.iter().all(Vec::is_empty)
    }

    /// Send each rank its part of this request and receive what the others ask of this rank:
    /// `result[s]` the keys rank s asks of this rank (sorted), the input of [`send_lists`].
    /// A collective (one variable all-to-all).
    pub fn exchange(&self, comm: &dyn Comm) -> Vec<Vec<u64>> {
        assert_eq!(self.per_rank.len(), comm.size(), "a request per rank");
        comm.all_to_all_u64(&self.per_rank)
    }
}

/// The sender's answer: for each rank s, the indices (increasing) of the owned particles
/// (`0..parts.n_owned`) whose cell key is in `requested[s]`, the sorted keys rank s asked of
/// this rank ([`HaloRequest::exchange`]). Halo copies (`n_owned..`) are never sent on.
pub fn send_lists(
    parts: &Particles,
    geom: &CellGeometry,
    requested: &[Vec<u64>],
) -> Vec<Vec<usize>> {
    for keys in requested {
        assert!(
            keys.windows(2).all(|w| w[0] < w[1]),
            "requested keys must be sorted and without repeats"
        );
    }
    let mut out = vec![Vec::new(); requested.len()];
    if requested.iter().all(Vec::is_empty) {
        return out;
    }
    for i in 0..parts.n_owned {
        let k = geom.key(parts.pos[i]);
        for (s, keys) in requested.iter().enumerate() {
            if keys.binary_search(&k).is_ok() {
                out[s].push(i);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comm::SerialComm;
    use crate::testing::{cases, partition};

    /// The ids of the particles (fluid ones only if `fluid_only`) within `r` of x, sorted.
    fn near(
        pos: &[Vec3],
        kind: &[Kind],
        id: &[u64],
        x: Vec3,
        r: f64,
        fluid_only: bool,
    ) -> Vec<u64> {
        let mut out: Vec<u64> = (0..pos.len())
            .filter(|&j| (!fluid_only || kind[j].moves()) && (pos[j] - x).length() < r)
            .map(|j| id[j])
            .collect();
        out.sort_unstable();
        out
    }

    /// What one simulated rank got.
    struct RankView {
        /// Owned rows whose neighbour ids (within the support) differ from the one-rank ones.
        rows_wrong: usize,
        /// Owned wall particles whose marker's fluid neighbour ids differ.
        markers_wrong: usize,
        /// Number of particles received from each rank.
        received: Vec<usize>,
        /// The owned particles' positions (for the distance between ranks).
        owned_pos: Vec<Vec3>,
        request: HaloRequest,
    }

    /// Split `global` among the ranks of `partition`, build every rank's request, pass the
    /// requests and the particles between the ranks in-process (the two all-to-alls), and
    /// compare each rank's neighbour sets on its local set (owned + received) with those on
    /// the global set.
    fn simulate(
        global: &Particles,
        geom: &CellGeometry,
        partition: &Partition,
        support: f64,
        markers: bool,
    ) -> Vec<RankView> {
        let n_ranks = partition.n_ranks();
        let owned: Vec<Particles> = (0..n_ranks)
            .map(|r| {
                let mut p = global.clone();
                let keep: Vec<bool> = p
                    .pos
                    .iter()
                    .map(|&x| partition.rank_of(geom.key(x)) == r)
                    .collect();
                p.retain(&keep);
                p
            })
            .collect();
        assert_eq!(
            owned.iter().map(Particles::len).sum::<usize>(),
            global.len()
        );
        let requests: Vec<HaloRequest> = (0..n_ranks)
            .map(|r| HaloRequest::build_with(&owned[r], geom, partition, r, markers))
            .collect();
        // The all-to-all of the requests: rank s receives requests[r].per_rank[s] from each r.
        let sends: Vec<Vec<Vec<usize>>> = (0..n_ranks)
            .map(|s| {
                let asked: Vec<Vec<u64>> = (0..n_ranks)
                    .map(|r| requests[r].per_rank[s].clone())
                    .collect();
                send_lists(&owned[s], geom, &asked)
            })
            .collect();
        let mut views = Vec::new();
        for r in 0..n_ranks {
            let o = &owned[r];
            let (mut pos, mut kind, mut id) = (o.pos.clone(), o.kind.clone(), o.id.clone());
            let mut received = vec![0; n_ranks];
            for s in 0..n_ranks {
                for &i in &sends[s][r] {
                    // Nothing beyond the requested cells, and only cells of the sender.
                    let k = geom.key(owned[s].pos[i]);
                    assert!(requests[r].per_rank[s].binary_search(&k).is_ok());
                    assert_eq!(partition.rank_of(k), s);
                    pos.push(owned[s].pos[i]);
                    kind.push(owned[s].kind[i]);
                    id.push(owned[s].id[i]);
                    received[s] += 1;
                }
            }
            assert_eq!(received[r], 0, "a rank asks nothing of itself");
            let mut ids = id.clone();
            ids.sort_unstable();
            ids.dedup();
            assert_eq!(ids.len(), id.len(), "a particle received twice");
            let mut rows_wrong = 0;
            let mut markers_wrong = 0;
            for i in 0..o.len() {
                let x = o.pos[i];
                if near(&pos, &kind, &id, x, support, false)
                    != near(&global.pos, &global.kind, &global.id, x, support, false)
                {
                    rows_wrong += 1;
                }
                if o.kind[i] == Kind::Wall {
                    let xv = marker_position(o, i);
                    if near(&pos, &kind, &id, xv, support, true)
                        != near(&global.pos, &global.kind, &global.id, xv, support, true)
                    {
                        markers_wrong += 1;
                    }
                }
            }
            views.push(RankView {
                rows_wrong,
                markers_wrong,
                received,
                owned_pos: o.pos.clone(),
                request: requests[r].clone(),
            });
        }
        views
    }

    fn min_distance(a: &[Vec3], b: &[Vec3]) -> f64 {
        a.iter()
            .flat_map(|&x| b.iter().map(move |&y| (x - y).length()))
            .fold(f64::INFINITY, f64::min)
    }

    /// The geometry of the global grid keys every particle as the grid does.
    #[test]
    fn geometry_keys_are_the_grid_keys() {
        for (name, p, grid, _) in cases() {
            let geom = CellGeometry::of_grid(&grid);
            for c in 0..grid.keys().len() {
                for i in grid.cell_range(c) {
                    assert_eq!(geom.key(p.pos[i]), grid.keys()[c], "{name}, particle {i}");
                }
            }
            // All ranks' positions together, through the communicator: the grid's origin.
            let global =
                CellGeometry::global(&SerialComm, &p.pos, grid.cell(), grid.dim().unwrap());
            assert_eq!(global, geom, "{name}");
        }
    }

    /// (a) every owned particle reads the same neighbours on its rank's local set (owned and
    /// halo) as on the whole set, and (b) every owned wall particle's marker the same fluid
    /// neighbours, for the 2D and the 3D tank on 2, 3 and 4 ranks; and the halo is a halo:
    /// some rank receives something, none receives everything.
    #[test]
    fn the_halo_gives_every_owned_row_and_marker_its_one_rank_neighbours() {
        for (name, p, grid, support) in cases() {
            let geom = CellGeometry::of_grid(&grid);
            for n_ranks in [2, 3, 4] {
                let part = partition(&p, &grid, n_ranks);
                let views = simulate(&p, &geom, &part, support, true);
                for (r, v) in views.iter().enumerate() {
                    assert_eq!(v.rows_wrong, 0, "{name}, {n_ranks} ranks, rank {r}: rows");
                    assert_eq!(
                        v.markers_wrong, 0,
                        "{name}, {n_ranks} ranks, rank {r}: markers"
                    );
                    assert!(
                        !v.owned_pos.is_empty(),
                        "{name}, {n_ranks} ranks: empty rank {r}"
                    );
                    let halo: usize = v.received.iter().sum();
                    assert!(halo > 0, "{name}, {n_ranks} ranks, rank {r}: no halo");
                    assert!(
                        halo + v.owned_pos.len() < p.len(),
                        "{name}, {n_ranks} ranks, rank {r}: the halo is everything"
                    );
                }
            }
        }
    }

    /// (c) no over-fetch: a rank receives nothing from a rank all of whose particles are
    /// farther from all of its own than a request can reach (the 3^d block around a cell spans
    /// 2 sqrt(d) cells from a point in it, and a marker lies at most twice the deepest wall
    /// distance from its wall particle), and the 4-rank split of the long 2D tank has such a
    /// pair, so the check is not vacuous. On one rank the request and the halo are empty.
    #[test]
    fn no_particles_from_far_ranks_and_none_on_one_rank() {
        let mut far_pairs = 0;
        for (name, p, grid, support) in cases() {
            let geom = CellGeometry::of_grid(&grid);
            let d = geom.dim.as_usize() as f64;
            let deepest = (0..p.len())
                .filter(|&i| p.kind[i] == Kind::Wall)
                .map(|i| (p.wall_point[i] - p.pos[i]).length())
                .fold(0.0, f64::max);
            let reach = 2.0 * d.sqrt() * geom.cell + 2.0 * deepest;
            for n_ranks in [2, 3, 4] {
                let part = partition(&p, &grid, n_ranks);
                let views = simulate(&p, &geom, &part, support, true);
                for r in 0..n_ranks {
                    for s in 0..n_ranks {
                        if s == r {
                            continue;
                        }
                        let gap = min_distance(&views[r].owned_pos, &views[s].owned_pos);
                        if gap > reach {
                            far_pairs += usize::from(name == "2D" && n_ranks == 4);
                            assert_eq!(
                                views[r].received[s], 0,
                                "{name}, {n_ranks} ranks: rank {r} got particles from rank {s} \
                                 {gap} away"
                            );
                            assert!(views[r].request.per_rank[s].is_empty());
                        }
                    }
                }
            }
            let one = partition(&p, &grid, 1);
            let req = HaloRequest::build(&p, &geom, &one, 0);
            assert!(req.is_empty(), "{name}");
            assert_eq!(req.exchange(&SerialComm), vec![Vec::<u64>::new()]);
            assert_eq!(
                send_lists(&p, &geom, &req.per_rank),
                vec![Vec::<usize>::new()]
            );
            let views = simulate(&p, &geom, &one, support, true);
            assert_eq!(views[0].received, vec![0]);
            assert_eq!((views[0].rows_wrong, views[0].markers_wrong), (0, 0));
        }
        assert!(
            far_pairs > 0,
            "the 4-rank 2D split has no far pair of ranks"
        );
    }

    /// With the 3^d blocks of the owned particles alone (no marker cells), the rows still read
    /// all their neighbours but the markers of the deep wall layers miss fluid neighbours owned
    /// by other ranks in some split: the marker rule is needed.
    #[test]
    fn the_marker_rule_is_needed() {
        let mut missed = 0;
        for (name, p, grid, support) in cases() {
            let geom = CellGeometry::of_grid(&grid);
            for n_ranks in [2, 3, 4] {
                let part = partition(&p, &grid, n_ranks);
                for (r, v) in simulate(&p, &geom, &part, support, false)
                    .iter()
                    .enumerate()
                {
                    assert_eq!(v.rows_wrong, 0, "{name}, {n_ranks} ranks, rank {r}");
                    missed += v.markers_wrong;
                }
            }
        }
        assert!(
            missed > 0,
            "the rows' blocks alone gave every marker its neighbours"
        );
    }

    /// The sender sends exactly its owned particles in the requested cells, in index order, and
    /// never its halo copies.
    #[test]
    fn send_lists_are_the_owned_particles_of_the_requested_cells() {
        let (_, mut p, grid, _) = cases().swap_remove(0);
        let geom = CellGeometry::of_grid(&grid);
        let (k0, k1) = (grid.keys()[3], grid.keys()[7]);
        let want0: Vec<usize> = grid.cell_range(3).collect();
        let mut want1: Vec<usize> = grid.cell_range(3).chain(grid.cell_range(7)).collect();
        want1.sort_unstable();
        let asked = vec![vec![k0], vec![], vec![k0, k1]];
        assert_eq!(
            send_lists(&p, &geom, &asked),
            vec![want0.clone(), vec![], want1]
        );
        // The particles from cell 7 on are halo copies: not sent.
        p.n_owned = grid.cell_range(7).start;
        assert_eq!(
            send_lists(&p, &geom, &asked),
            vec![want0.clone(), vec![], want0]
        );
    }
}
