//! The distributed PPE against one rank, ranks simulated with `testing::ThreadComm`.

use super::*;
use crate::boundary::Markers;
use crate::comm::SerialComm;
use crate::dim::Dim;
use crate::halo::CellGeometry;
use crate::kernel::Kernel;
use crate::linalg::{bicgstab_with, Jacobi, SolveStats};
use crate::moving_walls::WallMotion;
use crate::multigrid::{DistributedMultigrid, Hierarchy, Multigrid, MultigridOptions};
use crate::neighbours::{CellGrid, NeighbourList};
use crate::operators::PairContext;
use crate::params::{SolverParams, WallVelocity};
use crate::particles::{Kind, Particles};
use crate::partition::Partition;
use crate::ppe::{surface_pressures, PpeInputs, Row};
use crate::step::{update_density_and_surface, Neighbourhood};
use crate::testing::{partition, run_ranks, tank};
use crate::Vec3;
use std::collections::HashMap;

const DT: f64 = 1e-3;
const TOL: f64 = 1e-8;
const MAX_ITER: usize = 5000;

/// What steps 3-6 of `Solver::step` build over one particle set before the assembly: the
/// neighbour structures (cells from `origin`), markers, <div u*>, the L_ij and the surface
/// pressures. `refresh` is called on the mirrored u^n, on u* and on the mirrored u*: on a rank it
/// overwrites the halo copies' values with their owners' (a copy's own Laplacian and marker
/// read particles beyond the halo), as a distributed step must before the rows read them.
struct Assembled {
    nb: Neighbourhood,
    markers: Markers,
    div: Vec<f64>,
    lap: Vec<f32>,
    surface: Vec<f64>,
}

fn prepare(
    parts: &Particles,
    origin: Vec3,
    prm: &SolverParams,
    refresh: &dyn Fn(&mut [Vec3]),
) -> Assembled {
    let kernel = prm.kernel();
    let support = kernel.support();
    let grid = CellGrid::build_at(origin, &parts.pos, support, prm.dim);
    let fluid = NeighbourList::build(&grid, &parts.pos, support, |i| parts.kind[i].moves());
    let markers = Markers::build(parts, &grid, &fluid, &kernel, prm.rho0);
    let motion = WallMotion::over_step(&[], 0.0, DT);
    let mut u = parts.vel.clone();
    markers.mirror_velocity(parts, prm.wall_velocity, &mut u, Vec3::ZERO, &motion);
    refresh(&mut u);
    let (div, lap, surface) = {
        let ctx = PairContext::of(parts, &fluid, &kernel);
        let lap = ctx.laplacian_coefficients();
        let mut u_star: Vec<Vec3> = (0..parts.len())
            .map(|i| {
                if parts.kind[i] == Kind::Fluid {
                    u[i] + (ctx.laplacian_vec_at(i, &lap, &u) * prm.nu + prm.gravity) * DT
                } else {
                    u[i]
                }
            })
            .collect();
        refresh(&mut u_star);
        markers.mirror_velocity(
            parts,
            WallVelocity::Slip,
            &mut u_star,
            prm.gravity * DT,
            &motion,
        );
        refresh(&mut u_star);
        let div = ctx.divergence(&lap, &u_star);
        let dry: Vec<bool> = (0..parts.len())
            .map(|j| parts.kind[j] == Kind::Wall && !markers.is_wet(j))
            .collect();
        let two_d = prm.dim == Dim::Two;
        let surface = surface_pressures(parts, &ctx, &lap, prm.dx, two_d, |j| !dry[j]);
        (div, lap, surface)
    };
    Assembled {
        nb: Neighbourhood { grid, fluid },
        markers,
        div,
        lap,
        surface,
    }
}

/// `PpeSystem::assemble` as in `Solver::step`.
fn system<'a>(
    parts: &'a Particles,
    a: &'a Assembled,
    prm: &SolverParams,
    kernel: &'a Kernel,
) -> PpeSystem<'a> {
    let ctx = PairContext::of(parts, &a.nb.fluid, kernel);
    PpeSystem::assemble(PpeInputs {
        parts,
        ctx,
        markers: &a.markers,
        div_u_star: &a.div,
        laplacian: a.lap.clone(),
        dt: DT,
        rho0: prm.rho0,
        alpha: prm.alpha,
        compressibility: 0.0,
        gravity: prm.gravity,
        surface_pressure: a.surface.clone(),
    })
}

/// The start of `Solver::step`'s solve: the Dirichlet values, 0 elsewhere.
fn start(sys: &PpeSystem) -> Vec<f64> {
    (0..sys.rows.len())
        .map(|i| {
            if sys.rows[i] == Row::Dirichlet {
                sys.rhs[i]
            } else {
                0.0
            }
        })
        .collect()
}

/// The 2D tank (water 96 x 16, three wall layers) in Morton order, with the state a step
/// starts from: a hydrostatic pressure of a surface tilted by 1/20 (so that p^n and its
/// gradient, hence the surface pressures, vary along the tank), a smooth velocity field with
/// divergence, and density and free-surface flags of `Solver::refresh`.
struct Global {
    parts: Particles,
    prm: SolverParams,
    geom: CellGeometry,
    grid: CellGrid,
    /// Index of each particle id in `parts`.
    index: HashMap<u64, usize>,
}

fn global() -> Global {
    let dx = 0.02;
    let prm = SolverParams::defaults(Dim::Two, dx);
    let support = prm.kernel().support();
    let mut parts = tank(Dim::Two, [96, 1, 16], 20, 3, dx);
    let perm = CellGrid::sort_order(&parts.pos, support, Dim::Two);
    parts.permute(&perm);
    let (lx, h) = (96.0 * dx, 16.0 * dx);
    for i in 0..parts.len() {
        if parts.kind[i] == Kind::Fluid {
            let x = parts.pos[i];
            let depth = (h + 0.05 * (x.x - 0.5 * lx) - x.z).max(0.0);
            parts.p[i] = prm.rho0 * 9.81 * depth;
            let a = std::f64::consts::PI * x.x / lx;
            parts.vel[i] = Vec3::new(0.05 * a.sin(), 0.0, 0.03 * a.cos() * x.z / h);
        }
    }
    let grid = CellGrid::build(&parts.pos, support, Dim::Two);
    let fluid = NeighbourList::build(&grid, &parts.pos, support, |i| parts.kind[i].moves());
    let nb = Neighbourhood { grid, fluid };
    update_density_and_surface(&mut parts, &nb, &prm);
    let geom = CellGeometry::of_grid(&nb.grid);
    let index = parts.id.iter().enumerate().map(|(i, &k)| (k, i)).collect();
    Global {
        parts,
        prm,
        geom,
        grid: nb.grid,
        index,
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Pre {
    Jacobi,
    Multigrid,
    /// `multigrid::DistributedMultigrid`: the first coarse level assembled across ranks.
    Across,
}

/// One rank's solve and what it found.
struct RankResult {
    /// Ids and solved pressures of the owned particles.
    ids: Vec<u64>,
    x: Vec<f64>,
    stats: SolveStats,
    /// Ids of the owned rows that differ from the global row of the same particle (kind,
    /// diagonal, right-hand side, off-diagonal values by neighbour id); the owned rows.
    rows_wrong: Vec<u64>,
    rows: usize,
    /// Halo copies of this rank.
    n_halo: usize,
    /// `Pre::Across`: the first coarse level by aggregate key (`Hierarchy::first_level_entries`)
    /// and the preconditioner applied to [`probe`] of the owned ids (empty otherwise).
    coarse: Vec<(u64, u64, f64)>,
    probe: Vec<f64>,
}

/// A fixed residual of particle `id`, of both signs.
fn probe(id: u64) -> f64 {
    ((id as f64 * 0.618_033_988_749_895).fract() - 0.5) * 1e3
}

/// The bits of row `i` of `sys` over `parts`: kind, diagonal, right-hand side and the
/// (neighbour id, value) pairs of its fluid or marker row.
fn row_bits(sys: &PpeSystem, parts: &Particles, i: usize) -> (Row, u64, u64, Vec<(u64, u32)>) {
    let pairs = match sys.rows[i] {
        Row::Fluid => {
            let nl = sys.fluid_nl;
            (nl.off[i]..nl.off[i + 1])
                .map(|k| (parts.id[nl.idx[k] as usize], sys.fluid_vals[k].to_bits()))
                .collect()
        }
        Row::Wall => {
            let m = &sys.markers;
            (m.nl.off[i]..m.nl.off[i + 1])
                .map(|k| (parts.id[m.nl.idx[k] as usize], m.w[k].to_bits()))
                .collect()
        }
        Row::Dirichlet => Vec::new(),
    };
    (
        sys.rows[i],
        sys.diag[i].to_bits(),
        sys.rhs[i].to_bits(),
        pairs,
    )
}

/// Rank `comm.rank()` of a split by `part`: its owned cells of the global tank, its halo
/// (`Halo::build`), the assembly over owned + copies sorted in the global cells, the owned
/// rows kept, and the distributed solve with `pre`.
fn rank_solve(
    comm: &dyn Comm,
    g: &Global,
    gsys: &PpeSystem,
    part: &Partition,
    pre: Pre,
) -> RankResult {
    let (prm, geom) = (&g.prm, &g.geom);
    let mut local = g.parts.clone();
    let keep: Vec<bool> = local
        .pos
        .iter()
        .map(|&x| part.rank_of(geom.key(x)) == comm.rank())
        .collect();
    local.retain(&keep);
    let halo = Halo::build(&mut local, geom, part, comm);
    let n_owned = halo.n_owned();
    let perm = CellGrid::sort_order_at(geom.origin, &local.pos, geom.cell, prm.dim);
    let mut sorted = local.clone();
    sorted.permute(&perm);
    let mut at = vec![0; perm.len()];
    for (s, &k) in perm.iter().enumerate() {
        at[k] = s;
    }
    let kernel = prm.kernel();
    // The halo's refresh of a field in the sorted order of `sorted`.
    let refresh = |v: &mut [Vec3]| {
        let mut h: Vec<Vec3> = at.iter().map(|&s| v[s]).collect();
        halo.refresh_vec3(comm, &mut h);
        for (k, &s) in at.iter().enumerate() {
            v[s] = h[k];
        }
    };
    let asm = prepare(&sorted, geom.origin, prm, &refresh);
    let mut sys = system(&sorted, &asm, prm, &kernel);
    let wrong: Vec<u64> = (0..n_owned)
        .map(|k| at[k])
        .filter(|&s| row_bits(&sys, &sorted, s) != row_bits(gsys, &g.parts, g.index[&sorted.id[s]]))
        .map(|s| sorted.id[s])
        .collect();
    sys.keep_rows(|s| perm[s] < n_owned);
    let op = DistributedPpe::new(&sys, &halo, comm, at);
    let red = GlobalSums::new(comm, n_owned);
    let b = op.rhs();
    let mut x = op.owned_of(&start(&sys));
    let (mut coarse, mut probed) = (Vec::new(), Vec::new());
    let stats = match pre {
        Pre::Jacobi => bicgstab_in(&op, &Jacobi::of(&op), &red, &b, &mut x, TOL, MAX_ITER),
        Pre::Multigrid => {
            let opts = MultigridOptions::default();
            let (hier, map) = Hierarchy::build_mapped(&sys, &sorted.pos, prm.dx, prm.dim, opts);
            let mg = Multigrid::with_map(&sys, &hier, map);
            let bj = BlockJacobi::new(&mg, &op);
            bicgstab_in(&op, &bj, &red, &b, &mut x, TOL, MAX_ITER)
        }
        Pre::Across => {
            let opts = MultigridOptions::default();
            let dm = DistributedMultigrid::build(
                &sys,
                &halo,
                comm,
                op.at(),
                &sorted.pos,
                prm.dx,
                prm.dim,
                opts,
            );
            coarse = dm.hierarchy().first_level_entries();
            let r: Vec<f64> = local.id[..n_owned].iter().map(|&k| probe(k)).collect();
            probed = vec![0.0; n_owned];
            dm.apply(&r, &mut probed);
            bicgstab_in(&op, &dm, &red, &b, &mut x, TOL, MAX_ITER)
        }
    };
    RankResult {
        ids: local.id[..n_owned].to_vec(),
        x,
        stats,
        rows_wrong: wrong,
        rows: n_owned,
        n_halo: halo.n_halo(),
        coarse,
        probe: probed,
    }
}

/// The one-rank solve of the global system.
fn serial_solve(g: &Global, gsys: &PpeSystem, pre: Pre) -> (Vec<f64>, SolveStats) {
    let mut x = start(gsys);
    let stats = match pre {
        Pre::Jacobi => bicgstab_with(gsys, &Jacobi::of(gsys), &gsys.rhs, &mut x, TOL, MAX_ITER),
        Pre::Multigrid | Pre::Across => {
            let opts = MultigridOptions::default();
            let (hier, map) =
                Hierarchy::build_mapped(gsys, &g.parts.pos, g.prm.dx, g.prm.dim, opts);
            let mg = Multigrid::with_map(gsys, &hier, map);
            bicgstab_with(gsys, &mg, &gsys.rhs, &mut x, TOL, MAX_ITER)
        }
    };
    assert!(stats.converged, "{pre:?}: {stats:?}");
    (x, stats)
}

/// One rank through the distributed path (`SerialComm`, no halo, `GlobalSums` of one rank)
/// gives the bits of the one-rank `bicgstab_with`, with Jacobi and with the multigrid.
#[test]
fn one_rank_distributed_solve_is_the_serial_solve_bit_for_bit() {
    let g = global();
    let kernel = g.prm.kernel();
    let asm = prepare(&g.parts, g.geom.origin, &g.prm, &|_| {});
    let gsys = system(&g.parts, &asm, &g.prm, &kernel);
    let one = partition(&g.parts, &g.grid, 1);
    for pre in [Pre::Jacobi, Pre::Multigrid] {
        let (x1, s1) = serial_solve(&g, &gsys, pre);
        let r = rank_solve(&SerialComm, &g, &gsys, &one, pre);
        assert_eq!(r.n_halo, 0);
        assert_eq!(r.ids, g.parts.id);
        assert_eq!(r.stats, s1, "{pre:?}");
        assert!(
            r.x.iter().zip(&x1).all(|(a, b)| a.to_bits() == b.to_bits()),
            "{pre:?}"
        );
    }
}

/// The tank split among 1-4 ranks (`ThreadComm`): every owned row equals the global row bit
/// for bit (d); with Jacobi the solve is the one-rank solve bit for bit, iteration count
/// included (a, b); with the per-rank multigrid the solution is the one-rank solution to the
/// tolerance (a) in at most 3.5 times the one-rank multigrid count and fewer than half of
/// Jacobi's (c).
#[test]
fn n_ranks_solve_the_one_rank_system() {
    let g = global();
    let kernel = g.prm.kernel();
    let asm = prepare(&g.parts, g.geom.origin, &g.prm, &|_| {});
    let gsys = system(&g.parts, &asm, &g.prm, &kernel);
    let walls = gsys.rows.iter().filter(|&&r| r == Row::Wall).count();
    let fluid = gsys.rows.iter().filter(|&&r| r == Row::Fluid).count();
    println!(
        "tank: {} particles, {fluid} fluid rows, {walls} wall rows",
        g.parts.len()
    );
    assert!(walls > 100 && fluid > 1000);
    let mut jacobi_iters = Vec::new();
    for pre in [Pre::Jacobi, Pre::Multigrid] {
        let (x1, s1) = serial_solve(&g, &gsys, pre);
        let pmax = x1.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(pmax > 1000.0, "{pmax}");
        for n in 1..=4 {
            let part = partition(&g.parts, &g.grid, n);
            let out = run_ranks(n, |c| rank_solve(c, &g, &gsys, &part, pre));
            let owned: usize = out.iter().map(|r| r.rows).sum();
            assert_eq!(owned, g.parts.len());
            let wrong: Vec<u64> = out.iter().flat_map(|r| r.rows_wrong.clone()).collect();
            let mut diff = 0.0f64;
            let mut same_bits = true;
            for r in &out {
                assert_eq!(r.stats, out[0].stats, "every rank the same stats");
                for (k, &id) in r.ids.iter().enumerate() {
                    let v = x1[g.index[&id]];
                    diff = diff.max((r.x[k] - v).abs());
                    same_bits &= r.x[k].to_bits() == v.to_bits();
                }
            }
            let s = out[0].stats;
            let halo: Vec<usize> = out.iter().map(|r| r.n_halo).collect();
            println!(
                "{pre:?}, {n} ranks: {} iterations (1 rank: {}), residual {:.2e}, max |p_N - p_1| / \
                 max |p_1| = {:.2e} (bit-identical: {same_bits}), rows differing from the \
                 global ones: {}, halo copies {halo:?}",
                s.iterations,
                s1.iterations,
                s.residual,
                diff / pmax,
                wrong.len(),
            );
            assert!(
                wrong.is_empty(),
                "{pre:?}, {n} ranks: owned rows unlike the global rows, ids {wrong:?}"
            );
            assert!(s.converged, "{pre:?}, {n} ranks: {s:?}");
            match pre {
                Pre::Jacobi => {
                    // The same rows, the same reductions: the one-rank iterates, bit for bit.
                    assert!(same_bits, "{n} ranks: {:e}", diff / pmax);
                    assert_eq!(s, s1, "{n} ranks");
                    jacobi_iters.push(s.iterations);
                }
                Pre::Multigrid | Pre::Across => {
                    // Another preconditioner, the same system: the one-rank solution to the
                    // tolerance (measured: at most 1.3e-8 of max |p|).
                    assert!(diff / pmax < 1e-7, "{n} ranks: {:e}", diff / pmax);
                    // Measured: 8, 17, 22, 24 on 1-4 ranks (Jacobi 62).
                    assert!(
                        2 * s.iterations <= 7 * s1.iterations,
                        "{n} ranks: {} multigrid iterations, 1 rank {}",
                        s.iterations,
                        s1.iterations
                    );
                    assert!(2 * s.iterations < jacobi_iters[n - 1], "{n} ranks");
                }
            }
        }
    }
}

/// The one-rank multigrid: its first coarse level by key, and its output on [`probe`].
fn serial_multigrid(g: &Global, gsys: &PpeSystem) -> (Vec<(u64, u64, f64)>, Vec<f64>) {
    let opts = MultigridOptions::default();
    let (hier, map) = Hierarchy::build_mapped(gsys, &g.parts.pos, g.prm.dx, g.prm.dim, opts);
    let mg = Multigrid::with_map(gsys, &hier, map);
    let r: Vec<f64> = g.parts.id.iter().map(|&k| probe(k)).collect();
    let mut z = vec![0.0; r.len()];
    mg.apply(&r, &mut z);
    (hier.first_level_entries(), z)
}

/// On one rank (`SerialComm`) the multigrid across ranks is the one-rank multigrid bit for bit
/// (c): the same first coarse level, entry by entry and in the stored order (d), the same
/// output of one application, and the same solve (stats and solution bits).
#[test]
fn across_ranks_multigrid_on_one_rank_is_the_multigrid_bit_for_bit() {
    let g = global();
    let kernel = g.prm.kernel();
    let asm = prepare(&g.parts, g.geom.origin, &g.prm, &|_| {});
    let gsys = system(&g.parts, &asm, &g.prm, &kernel);
    let (coarse1, probe1) = serial_multigrid(&g, &gsys);
    let (x1, s1) = serial_solve(&g, &gsys, Pre::Multigrid);
    let one = partition(&g.parts, &g.grid, 1);
    let r = rank_solve(&SerialComm, &g, &gsys, &one, Pre::Across);
    assert_eq!(r.ids, g.parts.id);
    let bits = |v: &[(u64, u64, f64)]| -> Vec<(u64, u64, u64)> {
        v.iter().map(|&(a, b, x)| (a, b, x.to_bits())).collect()
    };
    assert_eq!(bits(&r.coarse), bits(&coarse1));
    assert!(r
        .probe
        .iter()
        .zip(&probe1)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    assert_eq!(r.stats, s1);
    assert!(r.x.iter().zip(&x1).all(|(a, b)| a.to_bits() == b.to_bits()));
}

/// The tank split among 1-4 ranks with the multigrid across ranks: the solution is the
/// one-rank solution to the tolerance (a), in at most the one-rank multigrid count + 2
/// iterations on every N (b), every rank holds the same first coarse level, and that level is
/// the one-rank level entry by entry by aggregate key, to the rounding of the sums split among
/// ranks and of the single-precision off-diagonals (d).
#[test]
fn across_ranks_multigrid_keeps_the_one_rank_iteration_count() {
    let g = global();
    let kernel = g.prm.kernel();
    let asm = prepare(&g.parts, g.geom.origin, &g.prm, &|_| {});
    let gsys = system(&g.parts, &asm, &g.prm, &kernel);
    let (x1, s1) = serial_solve(&g, &gsys, Pre::Multigrid);
    let (coarse1, _) = serial_multigrid(&g, &gsys);
    let pmax = x1.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let dmax = coarse1
        .iter()
        .filter(|e| e.0 == e.1)
        .fold(0.0f64, |m, e| m.max(e.2.abs()));
    let mut sorted1 = coarse1.clone();
    sorted1.sort_by_key(|e| (e.0, e.1));
    for n in 1..=4 {
        let part = partition(&g.parts, &g.grid, n);
        let out = run_ranks(n, |c| rank_solve(c, &g, &gsys, &part, Pre::Across));
        let mut diff = 0.0f64;
        for r in &out {
            assert_eq!(r.stats, out[0].stats, "every rank the same stats");
            let same = r.coarse.len() == out[0].coarse.len()
                && r.coarse
                    .iter()
                    .zip(&out[0].coarse)
                    .all(|(a, b)| (a.0, a.1, a.2.to_bits()) == (b.0, b.1, b.2.to_bits()));
            assert!(same, "{n} ranks: every rank the same coarse level");
            for (k, &id) in r.ids.iter().enumerate() {
                diff = diff.max((r.x[k] - x1[g.index[&id]]).abs());
            }
        }
        let mut sorted = out[0].coarse.clone();
        sorted.sort_by_key(|e| (e.0, e.1));
        assert_eq!(
            sorted.len(),
            sorted1.len(),
            "{n} ranks: the one-rank pattern"
        );
        let (mut coarse_diff, mut same_bits) = (0.0f64, 0);
        for (a, b) in sorted.iter().zip(&sorted1) {
            assert_eq!((a.0, a.1), (b.0, b.1), "{n} ranks: the one-rank pattern");
            // Off-diagonals are stored in f32: a split sum may round to the neighbouring
            // single-precision value.
            let d = (a.2 - b.2).abs();
            assert!(
                d <= 2.4e-7 * b.2.abs() + 1e-12 * dmax,
                "{n} ranks: A_1 entry ({}, {}) {} vs one rank {}",
                a.0,
                a.1,
                a.2,
                b.2
            );
            coarse_diff = coarse_diff.max(d / dmax);
            same_bits += usize::from(a.2.to_bits() == b.2.to_bits());
        }
        let s = out[0].stats;
        println!(
            "across ranks, {n} ranks: {} iterations (1-rank multigrid: {}), residual {:.2e}, \
             max |p_N - p_1| / max |p_1| = {:.2e}, A_1: {} entries, {same_bits} bit-identical, \
             max difference {coarse_diff:.1e} of max diagonal",
            s.iterations,
            s1.iterations,
            s.residual,
            diff / pmax,
            sorted.len(),
        );
        assert!(s.converged, "{n} ranks: {s:?}");
        // The solver tolerance bounds it by about 1e-8; the iterates are the one-rank ones to
        // rounding (measured: at most 6.1e-16 of max |p|).
        assert!(diff / pmax < 1e-10, "{n} ranks: {:e}", diff / pmax);
        assert!(
            s.iterations <= s1.iterations + 2,
            "{n} ranks: {} iterations, 1 rank {}",
            s.iterations,
            s1.iterations
        );
    }
}
