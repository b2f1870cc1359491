//! Self-test of the MPI communicator: `mpirun -np 2 tsph_mpi_selftest` runs the checks (a line
//! each on rank 0, exit code 0 only if all pass on every rank); `--panic` makes rank 1 panic
//! while the others wait in a barrier, and the job must end with a non-zero code instead of
//! hanging (scripts/test-mpi.sh runs both under `timeout`).

use std::collections::HashMap;
use tsph_core::boundary::Markers;
use tsph_core::dim::Dim;
use tsph_core::dppe::{bicgstab_in, BlockJacobi, DistributedMultigrid, DistributedPpe, GlobalSums};
use tsph_core::exchange::{migrate, pack, words_per_particle, Halo};
use tsph_core::halo::CellGeometry;
use tsph_core::kernel::Kernel;
use tsph_core::linalg::{bicgstab_with, Jacobi, SolveStats};
use tsph_core::moving_walls::WallMotion;
use tsph_core::multigrid::{Hierarchy, Multigrid, MultigridOptions};
use tsph_core::neighbours::{CellGrid, NeighbourList};
use tsph_core::operators::PairContext;
use tsph_core::params::{PpePreconditioner, SolverParams, WallVelocity};
use tsph_core::particles::{Kind, Particles};
use tsph_core::partition::{cell_weights, Partition};
use tsph_core::ppe::{surface_pressures, PpeInputs, PpeSystem, Row};
use tsph_core::ranks::Decomposition;
use tsph_core::reduce::{self, BLOCK};
use tsph_core::step::{update_density_and_surface, Neighbourhood};
use tsph_core::Vec3;
use tsph_mpi::{BlockLayout, Comm, MpiComm};

/// A deterministic pseudo-random line (xorshift64), of many magnitudes and both signs.
fn data(n: usize) -> Vec<f64> {
    let mut s: u64 = 0x9e3779b97f4a7c15;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let m = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            m * 10f64.powi((s % 13) as i32 - 6)
        })
        .collect()
}

/// Local lengths of an uneven split of n among p ranks: rank r holds the cuts
/// n r^2 / p^2 .. n (r + 1)^2 / p^2 (for p = 2: a quarter and three quarters).
fn uneven(n: usize, p: usize) -> Vec<u64> {
    let cut = |r: usize| (n as u128 * (r * r) as u128 / (p * p) as u128) as u64;
    (0..p).map(|r| cut(r + 1) - cut(r)).collect()
}

struct Checks<'a> {
    comm: &'a MpiComm,
    failed: usize,
}

impl Checks<'_> {
    /// Record a check: it passes only if it passes on every rank; rank 0 prints the line.
    fn check(&mut self, name: &str, ok_here: bool, detail: String) {
        let ok = self.comm.sum_u64(u64::from(!ok_here)) == 0;
        if !ok {
            self.failed += 1;
        }
        if self.comm.rank() == 0 {
            println!("{} {name}: {detail}", if ok { "ok  " } else { "FAIL" });
        }
    }
}

fn sums(c: &mut Checks, v: &[f64], lens: &[u64], label: &str) {
    let comm = c.comm;
    let layout = BlockLayout::new(comm, lens[comm.rank()] as usize);
    let local = &v[layout.local()];
    let serial = reduce::sum(v.len(), |i| v[i]);
    let global = layout.sum(comm, |i| local[i]);
    c.check(
        &format!("sum, {label}"),
        global.to_bits() == serial.to_bits() && layout.n_global() == v.len(),
        format!(
            "{global:e} vs serial {serial:e} (bits {:#x}), local lengths {lens:?}",
            serial.to_bits()
        ),
    );
    let f = |x: f64| [x, x * x, x.abs(), 1.0];
    let serial = reduce::sum_array(v.len(), |i| f(v[i]));
    let global = layout.sum_array(comm, |i| f(local[i]));
    c.check(
        &format!("sum_array of 4, {label}"),
        global.map(f64::to_bits) == serial.map(f64::to_bits),
        format!("{global:?}"),
    );
}

fn main() {
    let comm = tsph_mpi::init().unwrap_or_else(|e| {
        eprintln!("tsph_mpi_selftest: {e}");
        std::process::exit(2)
    });
    let (rank, size) = (comm.rank(), comm.size());
    if std::env::args().any(|a| a == "--panic") {
        panic_check(&comm);
    }
    let mut c = Checks {
        comm: &comm,
        failed: 0,
    };

    let ranks = comm.all_gather_u64(rank as u64);
    c.check(
        "rank/size",
        size >= 2 && ranks == (0..size as u64).collect::<Vec<_>>(),
        format!("{size} ranks, gathered ranks {ranks:?}"),
    );
    comm.barrier();
    c.check("barrier", true, "every rank passed".into());

    let n = 25 * BLOCK + 1234;
    let v = data(n);
    sums(&mut c, &v, &uneven(n, size), "uneven split");
    let mut last_only = vec![0; size];
    last_only[size - 1] = n as u64;
    sums(&mut c, &v, &last_only, "all on the last rank");
    if rank == 0 {
        // For contrast: each rank's own reduce::sum, added, changes the bits.
        let lens = uneven(n, size);
        let mut o = 0;
        let naive: f64 = lens
            .iter()
            .map(|&l| {
                let (a, b) = (o, o + l as usize);
                o = b;
                reduce::sum(b - a, |i| v[a + i])
            })
            .sum();
        let serial = reduce::sum(n, |i| v[i]);
        println!(
            "     (per-rank sums added: {naive:e}, {} bits from serial)",
            naive.to_bits().abs_diff(serial.to_bits())
        );
    }

    let x = if rank == 0 {
        f64::NAN
    } else {
        rank as f64 + 0.5
    };
    let (mx, mn) = (comm.max(x), comm.min(-(rank as f64) - 0.25));
    c.check(
        "max/min",
        (size == 1 || mx == size as f64 - 0.5) && mn == -(size as f64) + 0.75,
        format!("max {mx} (NaN on rank 0 ignored), min {mn}"),
    );
    // Element-wise max: MPI_Allreduce against the gather-and-fold of a communicator without
    // an override (the trait's default, here over the same gathers), with -inf entries (a
    // patch member that is dry on a rank) and one entry larger on each rank.
    let local: Vec<f64> = (0..1000)
        .map(|k| match k % 3 {
            0 => f64::NEG_INFINITY,
            1 => ((k * 7919 + rank * 104729) % 1000) as f64 * 1e-3 - 0.5,
            _ => {
                if k % size == rank {
                    1e3 + k as f64
                } else {
                    -1.0
                }
            }
        })
        .collect();
    let reduced = comm.max_elementwise(&local);
    let folded = tsph_core::comm::gathered_fold(&comm, &local, f64::max);
    let same = reduced
        .iter()
        .zip(&folded)
        .all(|(a, b)| a.to_bits() == b.to_bits());
    // Every third entry is 1e3 + k on rank k mod size and -1 elsewhere: its maximum is known.
    let known = (0..local.len())
        .filter(|k| k % 3 == 2)
        .all(|k| reduced[k] == 1e3 + k as f64);
    c.check(
        "max_elementwise",
        same && known,
        format!(
            "{} values, all-reduce against gather-and-fold bit for bit: {same}, the known \
             maxima: {known}",
            local.len()
        ),
    );
    let s = comm.sum_u64(rank as u64 + 1);
    c.check(
        "sum_u64",
        s == (size * (size + 1) / 2) as u64,
        format!("{s}"),
    );

    all_to_all(&mut c);
    halo(&mut c);
    ppe(&mut c);
    step(&mut c, PpePreconditioner::Jacobi);
    step(&mut c, PpePreconditioner::Multigrid);

    let failed = c.failed;
    drop(comm);
    if failed > 0 {
        if rank == 0 {
            eprintln!("tsph_mpi_selftest: {failed} check(s) failed");
        }
        std::process::exit(1);
    }
}

/// The values rank `from` sends to rank `to` in the all-to-all checks: (from + 2 to) mod 4
/// values (rank 0 sends rank 0 nothing, rank 0 sends rank 1 two, rank 1 sends rank 0 one, rank 1
/// sends itself three), each naming the pair and its place.
fn pair_values(from: usize, to: usize) -> Vec<u64> {
    let n = (from + 2 * to) % 4;
    (0..n as u64)
        .map(|k| 1_000_000 * from as u64 + 1000 * to as u64 + k)
        .collect()
}

/// `Comm::all_to_all_u64` and `all_to_all_f64`: every rank sends every rank (itself included)
/// data of a length that depends on both, some of them empty, and checks what arrived from
/// each; the f64 values carry a fraction and a sign so that a conversion would show.
fn all_to_all(c: &mut Checks) {
    let comm = c.comm;
    let (rank, size) = (comm.rank(), comm.size());
    let send: Vec<Vec<u64>> = (0..size).map(|to| pair_values(rank, to)).collect();
    let got = comm.all_to_all_u64(&send);
    let want: Vec<Vec<u64>> = (0..size).map(|from| pair_values(from, rank)).collect();
    let lens: Vec<usize> = got.iter().map(Vec::len).collect();
    let empty = (0..size).any(|to| send[to].is_empty()) || got.iter().any(Vec::is_empty);
    c.check(
        "all_to_all_u64",
        got == want && comm.sum_u64(u64::from(empty)) > 0,
        format!("rank {rank} received lengths {lens:?} (an empty message among them)"),
    );
    let f = |v: &[u64]| -> Vec<f64> { v.iter().map(|&x| -(x as f64) - 0.375).collect() };
    let send_f: Vec<Vec<f64>> = send.iter().map(|v| f(v)).collect();
    let got_f = comm.all_to_all_f64(&send_f);
    let want_f: Vec<Vec<f64>> = want.iter().map(|v| f(v)).collect();
    let bits = |v: &[Vec<f64>]| -> Vec<Vec<u64>> {
        v.iter()
            .map(|w| w.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    c.check(
        "all_to_all_f64",
        bits(&got_f) == bits(&want_f),
        format!("rank {rank} received lengths {lens:?}, bit for bit"),
    );
    // Everything empty: lengths 0 everywhere.
    let none = comm.all_to_all_f64(&vec![Vec::new(); size]);
    c.check(
        "all_to_all_f64, all empty",
        none.len() == size && none.iter().all(Vec::is_empty),
        format!("{size} empty messages"),
    );
}

/// A 2D tank (x-z plane): water 40 x 10 on a lattice of spacing `dx`, three layers of wall
/// particles below the floor and beside it up to z = 14 dx, wall points the nearest points of
/// the tank's surface; in Morton order of cells of edge `cell`. The same on every rank.
fn tank(dx: f64, cell: f64) -> Particles {
    let (nx, nz, layers, ntop) = (40i32, 10i32, 3i32, 14i32);
    let mut p = Particles::default();
    for k in -layers..ntop {
        for i in -layers..nx + layers {
            let x = Vec3::new((i as f64 + 0.5) * dx, 0.0, (k as f64 + 0.5) * dx);
            if (0..nx).contains(&i) && (0..nz).contains(&k) {
                p.push_fluid(x, Vec3::ZERO, 1000.0, 1000.0 * dx * dx);
            } else if k < 0 || i < 0 || i >= nx {
                let w = Vec3::new(x.x.clamp(0.0, nx as f64 * dx), 0.0, x.z.max(0.0));
                p.push_wall(x, w, (w - x).normalize(), 0, 1000.0, 1000.0 * dx * dx);
            }
        }
    }
    let perm = CellGrid::sort_order(&p.pos, cell, Dim::Two);
    p.permute(&perm);
    p
}

/// The ids of the particles (only those that move if `fluid_only`) within `r` of x, sorted.
fn near(pos: &[Vec3], kind: &[Kind], id: &[u64], x: Vec3, r: f64, fluid_only: bool) -> Vec<u64> {
    let mut out: Vec<u64> = (0..pos.len())
        .filter(|&j| (!fluid_only || kind[j].moves()) && (pos[j] - x).length() < r)
        .map(|j| id[j])
        .collect();
    out.sort_unstable();
    out
}

/// Every particle's message record ([`pack`] of it alone) as bits: equal records are equal
/// particles in every field, bit for bit.
fn record(p: &Particles, i: usize) -> Vec<u64> {
    let mut w = Vec::new();
    pack(p, &[i], &mut w);
    w.into_iter().map(f64::to_bits).collect()
}

/// The value of p the refresh check gives particle `id`, and of vel.
fn p_of(id: u64) -> f64 {
    0.5 * id as f64 - 7.25
}
fn vel_of(id: u64) -> Vec3 {
    Vec3::new(id as f64, 0.0, -1.0 / (id as f64 + 1.0))
}

/// A displacement of particle `id` of up to one cell edge in x and z (xorshift of the id).
fn shift(id: u64, cell: f64) -> Vec3 {
    let mut s = id.wrapping_mul(0x9e3779b97f4a7c15) | 1;
    let mut u = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        ((s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * cell
    };
    Vec3::new(u(), 0.0, u())
}

/// The halo and the migration through MPI with the library (exchange.rs): every rank keeps its
/// cells of the tank and builds its halo (`Halo::build`): every owned row then reads the
/// neighbours (within the support) and every owned wall marker the fluid neighbours it has in
/// the whole tank, and every halo copy is of another rank's cell and equals the global particle
/// in every field. Then p and vel set from the ids on the owners reach every copy
/// (`refresh_f64`, `refresh_vec3`), and after a shift of every particle by up to a cell
/// `migrate` leaves each particle on the rank of its cell, once, unchanged.
fn halo(c: &mut Checks) {
    let comm = c.comm;
    let (rank, size) = (comm.rank(), comm.size());
    let (dx, support) = (0.05, 2.6 * 0.05);
    let mut global = tank(dx, support);
    for i in 0..global.len() {
        let k = global.id[i];
        global.p[i] = -(k as f64);
        global.surface[i] = k.is_multiple_of(3);
        global.vel[i] = Vec3::new(0.0, 0.0, k as f64 * 1e-3);
    }
    let grid = CellGrid::build(&global.pos, support, Dim::Two);
    let geom = CellGeometry::global(comm, &global.pos, support, Dim::Two);
    let mut keys: Vec<u64> = global.pos.iter().map(|&x| geom.key(x)).collect();
    keys.dedup();
    let w = cell_weights(&grid, &global.kind, &vec![true; global.len()]);
    let part = Partition::balanced(&keys, &w, size).expect("a partition");
    let at: HashMap<u64, usize> = global.id.iter().enumerate().map(|(i, &k)| (k, i)).collect();
    let mut local = global.clone();
    let keep: Vec<bool> = local
        .pos
        .iter()
        .map(|&x| part.rank_of(geom.key(x)) == rank)
        .collect();
    local.retain(&keep);
    let n_owned = local.len();

    let h = Halo::build(&mut local, &geom, &part, comm);
    let received = h.n_halo();
    let mut copies_exact = local.n_owned == n_owned && local.len() == n_owned + received;
    for i in n_owned..local.len() {
        copies_exact &= part.rank_of(geom.key(local.pos[i])) != rank
            && record(&local, i) == record(&global, at[&local.id[i]]);
    }
    let (pos, kind, id) = (&local.pos, &local.kind, &local.id);
    let (mut rows_wrong, mut markers_wrong, mut walls) = (0u64, 0u64, 0u64);
    for i in 0..n_owned {
        let x = local.pos[i];
        if near(pos, kind, id, x, support, false)
            != near(&global.pos, &global.kind, &global.id, x, support, false)
        {
            rows_wrong += 1;
        }
        if local.kind[i] == Kind::Wall {
            walls += 1;
            let xv = tsph_core::boundary::marker_position(&local, i);
            if near(pos, kind, id, xv, support, true)
                != near(&global.pos, &global.kind, &global.id, xv, support, true)
            {
                markers_wrong += 1;
            }
        }
    }
    let owned_all = comm.all_gather_u64(n_owned as u64);
    let received_all = comm.all_gather_u64(received as u64);
    c.check(
        "halo build",
        copies_exact
            && rows_wrong == 0
            && markers_wrong == 0
            && received > 0
            && owned_all.iter().sum::<u64>() == global.len() as u64,
        format!(
            "2D tank of {} particles, owned {owned_all:?}, halo copies {received_all:?} \
             ({} words a particle), each equal to its owner in every field; {} rows and {} \
             wall markers read their one-rank neighbours",
            global.len(),
            words_per_particle(),
            comm.sum_u64(n_owned as u64 - rows_wrong),
            comm.sum_u64(walls - markers_wrong),
        ),
    );

    for i in 0..local.len() {
        let owner = i < n_owned;
        local.p[i] = if owner { p_of(local.id[i]) } else { f64::NAN };
        local.vel[i] = if owner {
            vel_of(local.id[i])
        } else {
            Vec3::NAN
        };
    }
    h.refresh_f64(comm, &mut local.p);
    h.refresh_vec3(comm, &mut local.vel);
    let wrong = (0..local.len())
        .filter(|&i| {
            local.p[i].to_bits() != p_of(local.id[i]).to_bits()
                || local.vel[i] != vel_of(local.id[i])
        })
        .count();
    c.check(
        "halo refresh",
        wrong == 0,
        format!(
            "p and vel of the owners on {} halo copies, {} sent",
            comm.sum_u64(received as u64),
            comm.sum_u64(h.n_sent() as u64)
        ),
    );

    // The same values and the same shift on the global set, for the comparison.
    for i in 0..global.len() {
        let k = global.id[i];
        global.p[i] = p_of(k);
        global.vel[i] = vel_of(k);
        global.pos[i] += shift(k, geom.cell);
    }
    for i in 0..n_owned {
        let k = local.id[i];
        local.pos[i] += shift(k, geom.cell);
    }
    let m = migrate(&mut local, &geom, &part, comm);
    let in_cells = (0..local.len()).all(|i| part.rank_of(geom.key(local.pos[i])) == rank);
    let unchanged =
        (0..local.len()).all(|i| record(&local, i) == record(&global, at[&local.id[i]]));
    let counts: Vec<usize> = comm
        .all_gather_u64(local.len() as u64)
        .into_iter()
        .map(|n| n as usize)
        .collect();
    let ids: Vec<f64> = local.id.iter().map(|&k| k as f64).collect();
    let mut all_ids: Vec<u64> = comm
        .all_gather_f64(&ids, &counts)
        .into_iter()
        .map(|k| k as u64)
        .collect();
    all_ids.sort_unstable();
    let mut want: Vec<u64> = global.id.clone();
    want.sort_unstable();
    let sent = comm.sum_u64(m.sent.iter().sum::<usize>() as u64);
    c.check(
        "migration",
        in_cells && unchanged && local.n_owned == local.len() && all_ids == want && sent > 0,
        format!(
            "after a shift of up to a cell: {sent} particles changed rank, owned {counts:?}, \
             each particle once, on the rank of its cell, every field as shifted"
        ),
    );
}

/// What steps 3-6 of `Solver::step` build over a particle set before the PPE assembly (cells
/// from `origin`): neighbour structures, markers, <div u*>, the L_ij and the surface pressures.
/// `refresh` overwrites the halo copies' entries of the mirrored u^n, of u* and of the mirrored
/// u* with their owners' values (on one rank: nothing to do).
struct Prepared {
    nb: Neighbourhood,
    markers: Markers,
    div: Vec<f64>,
    lap: Vec<f32>,
    surface: Vec<f64>,
}

const PPE_DT: f64 = 1e-3;
const PPE_TOL: f64 = 1e-8;

fn prepare(
    parts: &Particles,
    origin: Vec3,
    prm: &SolverParams,
    refresh: &dyn Fn(&mut [Vec3]),
) -> Prepared {
    let kernel = prm.kernel();
    let support = kernel.support();
    let grid = CellGrid::build_at(origin, &parts.pos, support, prm.dim);
    let fluid = NeighbourList::build(&grid, &parts.pos, support, |i| parts.kind[i].moves());
    let markers = Markers::build(parts, &grid, &fluid, &kernel, prm.rho0);
    let motion = WallMotion::over_step(&[], 0.0, PPE_DT);
    let mut u = parts.vel.clone();
    markers.mirror_velocity(parts, prm.wall_velocity, &mut u, Vec3::ZERO, &motion);
    refresh(&mut u);
    let ctx = PairContext::of(parts, &fluid, &kernel);
    let lap = ctx.laplacian_coefficients();
    let mut u_star: Vec<Vec3> = (0..parts.len())
        .map(|i| {
            if parts.kind[i] == Kind::Fluid {
                u[i] + (ctx.laplacian_vec_at(i, &lap, &u) * prm.nu + prm.gravity) * PPE_DT
            } else {
                u[i]
            }
        })
        .collect();
    refresh(&mut u_star);
    let g_dt = prm.gravity * PPE_DT;
    markers.mirror_velocity(parts, WallVelocity::Slip, &mut u_star, g_dt, &motion);
    refresh(&mut u_star);
    let div = ctx.divergence(&lap, &u_star);
    let dry: Vec<bool> = (0..parts.len())
        .map(|j| parts.kind[j] == Kind::Wall && !markers.is_wet(j))
        .collect();
    let surface = surface_pressures(parts, &ctx, &lap, prm.dx, true, |j| !dry[j]);
    Prepared {
        nb: Neighbourhood { grid, fluid },
        markers,
        div,
        lap,
        surface,
    }
}

fn assemble<'a>(
    parts: &'a Particles,
    a: &'a Prepared,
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
        dt: PPE_DT,
        rho0: prm.rho0,
        alpha: prm.alpha,
        compressibility: 0.0,
        gravity: prm.gravity,
        surface_pressure: a.surface.clone(),
    })
}

/// The solve's start: the Dirichlet values, 0 elsewhere.
fn ppe_start(sys: &PpeSystem) -> Vec<f64> {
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

/// The distributed PPE (tsph_core::dppe) on 2 ranks against the one-rank solve on rank 0: the
/// 2D tank with a hydrostatic pressure under a surface tilted by 1/20 and a smooth velocity
/// field (the state of a step's start), split by cells; each rank builds its halo, assembles
/// the PPE over its owned particles and copies (sorted in the global cells) as `Solver::step`
/// does, keeps its owned rows and solves with BiCGSTAB (global reductions, halo refresh of the
/// product's input). Jacobi: the one-rank solve bit for bit, iterations included; the
/// multigrid per rank (block Jacobi across ranks): the one-rank solution to the tolerance, in
/// fewer iterations than Jacobi.
fn ppe(c: &mut Checks) {
    let comm = c.comm;
    let rank = comm.rank();
    let dx = 0.02;
    let prm = SolverParams::defaults(Dim::Two, dx);
    let support = prm.kernel().support();
    let mut global = tank(dx, support);
    let (lx, h) = (40.0 * dx, 10.0 * dx);
    for i in 0..global.len() {
        if global.kind[i] == Kind::Fluid {
            let x = global.pos[i];
            let depth = (h + 0.05 * (x.x - 0.5 * lx) - x.z).max(0.0);
            global.p[i] = prm.rho0 * 9.81 * depth;
            let a = std::f64::consts::PI * x.x / lx;
            global.vel[i] = Vec3::new(0.05 * a.sin(), 0.0, 0.03 * a.cos() * x.z / h);
        }
    }
    let grid = CellGrid::build(&global.pos, support, Dim::Two);
    let nb = Neighbourhood {
        grid: CellGrid::build(&global.pos, support, Dim::Two),
        fluid: NeighbourList::build(&grid, &global.pos, support, |i| global.kind[i].moves()),
    };
    update_density_and_surface(&mut global, &nb, &prm);
    let geom = CellGeometry::of_grid(&grid);
    let w = cell_weights(&grid, &global.kind, &vec![true; global.len()]);
    let mut keys: Vec<u64> = global.pos.iter().map(|&x| geom.key(x)).collect();
    keys.dedup();
    let part = Partition::balanced(&keys, &w, comm.size()).expect("a partition");
    let kernel = prm.kernel();

    // This rank's set: owned cells, halo, sorted in the global cells.
    let mut local = global.clone();
    let keep: Vec<bool> = local
        .pos
        .iter()
        .map(|&x| part.rank_of(geom.key(x)) == rank)
        .collect();
    local.retain(&keep);
    let halo = Halo::build(&mut local, &geom, &part, comm);
    let n_owned = halo.n_owned();
    let perm = CellGrid::sort_order_at(geom.origin, &local.pos, geom.cell, Dim::Two);
    let mut sorted = local.clone();
    sorted.permute(&perm);
    let mut at = vec![0; perm.len()];
    for (s, &k) in perm.iter().enumerate() {
        at[k] = s;
    }
    let refresh = |v: &mut [Vec3]| {
        let mut hv: Vec<Vec3> = at.iter().map(|&s| v[s]).collect();
        halo.refresh_vec3(comm, &mut hv);
        for (k, &s) in at.iter().enumerate() {
            v[s] = hv[k];
        }
    };
    let prep = prepare(&sorted, geom.origin, &prm, &refresh);
    let mut sys = assemble(&sorted, &prep, &prm, &kernel);
    sys.keep_rows(|s| perm[s] < n_owned);
    let op = DistributedPpe::new(&sys, &halo, comm, at.clone());
    let red = GlobalSums::new(comm, n_owned);
    let b = op.rhs();
    let opts = MultigridOptions::default();

    // The one-rank system and solves, on rank 0.
    let serial = (rank == 0).then(|| {
        let gprep = prepare(&global, geom.origin, &prm, &|_| {});
        let gsys = assemble(&global, &gprep, &prm, &kernel);
        let mut xj = ppe_start(&gsys);
        let sj = bicgstab_with(&gsys, &Jacobi::of(&gsys), &gsys.rhs, &mut xj, PPE_TOL, 5000);
        let (hier, map) = Hierarchy::build_mapped(&gsys, &global.pos, dx, Dim::Two, opts);
        let mg = Multigrid::with_map(&gsys, &hier, map);
        let mut xm = ppe_start(&gsys);
        let sm = bicgstab_with(&gsys, &mg, &gsys.rhs, &mut xm, PPE_TOL, 5000);
        (xj, sj, xm, sm)
    });

    // The distributed solution by particle id on rank 0.
    let gathered = |x: &[f64]| -> HashMap<u64, f64> {
        let counts: Vec<usize> = comm
            .all_gather_u64(n_owned as u64)
            .into_iter()
            .map(|n| n as usize)
            .collect();
        let ids: Vec<f64> = local.id[..n_owned].iter().map(|&k| k as f64).collect();
        let all_ids = comm.all_gather_f64(&ids, &counts);
        let all_x = comm.all_gather_f64(x, &counts);
        all_ids.iter().map(|&k| k as u64).zip(all_x).collect()
    };
    // max |x_N - x_1| / max |x_1|, whether all bits agree, and the one-rank stats.
    let compare = |x: &[f64], one: &[f64]| -> (f64, bool) {
        let got = gathered(x);
        let pmax = one.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut diff = 0.0f64;
        let mut bits = got.len() == one.len();
        for (i, &v) in one.iter().enumerate() {
            let d = got.get(&global.id[i]).copied().unwrap_or(f64::NAN);
            diff = diff.max((d - v).abs());
            bits &= d.to_bits() == v.to_bits();
        }
        (diff / pmax, bits)
    };

    let mut xj = op.owned_of(&ppe_start(&sys));
    let sj = bicgstab_in(&op, &Jacobi::of(&op), &red, &b, &mut xj, PPE_TOL, 5000);
    let (diff_j, bits_j) = compare(&xj, serial.as_ref().map_or(&[][..], |s| &s.0));
    let one_j = serial.as_ref().map_or(SolveStats::default(), |s| s.1);
    c.check(
        "distributed PPE, Jacobi",
        rank != 0 || (bits_j && sj == one_j && sj.converged),
        format!(
            "{} ranks: {} iterations (1 rank: {}), solution bit-identical to the one-rank \
             solve: {bits_j} (max difference {diff_j:.1e} of max |p|), halo copies {:?}",
            comm.size(),
            sj.iterations,
            one_j.iterations,
            comm.all_gather_u64(halo.n_halo() as u64),
        ),
    );

    let (hier, map) = Hierarchy::build_mapped(&sys, &sorted.pos, dx, Dim::Two, opts);
    let mg = Multigrid::with_map(&sys, &hier, map);
    let bj = BlockJacobi::new(&mg, &op);
    let mut xm = op.owned_of(&ppe_start(&sys));
    let sm = bicgstab_in(&op, &bj, &red, &b, &mut xm, PPE_TOL, 5000);
    let (diff_m, _) = compare(&xm, serial.as_ref().map_or(&[][..], |s| &s.2));
    let one_m = serial.as_ref().map_or(SolveStats::default(), |s| s.3);
    c.check(
        "distributed PPE, multigrid per rank",
        rank != 0
            || (sm.converged
                && diff_m < 1e-7
                && 2 * sm.iterations <= 7 * one_m.iterations
                && 2 * sm.iterations < sj.iterations),
        format!(
            "{} ranks: {} iterations (1 rank: {}, Jacobi {}), max difference from the \
             one-rank solution {diff_m:.1e} of max |p|",
            comm.size(),
            sm.iterations,
            one_m.iterations,
            sj.iterations,
        ),
    );

    let dm = DistributedMultigrid::build(&sys, &halo, comm, &at, &sorted.pos, dx, Dim::Two, opts);
    let mut xa = op.owned_of(&ppe_start(&sys));
    let sa = bicgstab_in(&op, &dm, &red, &b, &mut xa, PPE_TOL, 5000);
    let (diff_a, _) = compare(&xa, serial.as_ref().map_or(&[][..], |s| &s.2));
    c.check(
        "distributed PPE, multigrid across ranks",
        rank != 0 || (sa.converged && diff_a < 1e-7 && sa.iterations <= one_m.iterations + 2),
        format!(
            "{} ranks: {} iterations (1 rank: {}, multigrid per rank {}), max difference from \
             the one-rank solution {diff_a:.1e} of max |p|, coarse levels {:?}",
            comm.size(),
            sa.iterations,
            one_m.iterations,
            sm.iterations,
            dm.coarse_sizes(),
        ),
    );
}

/// Rank 1 panics; the others wait in a barrier that it never reaches. Without init's panic hook
/// the job would hang there.
fn panic_check(comm: &MpiComm) -> ! {
    comm.barrier();
    if comm.rank() == 0 {
        println!("panic check: rank 1 panics, the other ranks wait in a barrier");
    }
    if comm.rank() == 1 {
        panic!("deliberate panic on rank 1 (tsph_mpi_selftest --panic)");
    }
    comm.barrier();
    comm.abort(
        3,
        "panic check: the barrier returned, so no rank panicked (run it on 2 ranks)",
    )
}

/// Steps of the distributed-step check.
const STEPS: usize = 30;

/// The distributed step through MPI (`Solver::step_on` with a `Decomposition` on `MpiComm`,
/// tsph-core ranks.rs) against `Solver::step` on the whole set, which every rank runs for
/// itself (`tsph_mpi::compare`): a dam break in the tank of [`tank`] (the left 16 of its 40 water columns, with a
/// smooth velocity field), 30 steps with migration, rebalancing (the default threshold) and the
/// halo rebuilt at every step. With Jacobi
/// every owned particle's position, velocity, pressure, density and surface flag equal the
/// one-rank bits after every step, and so do dt, u_max, the volume error, theta and the PPE
/// iterations on every rank. With the multigrid across ranks (its coarse levels kept between
/// steps, as the one-rank step keeps its hierarchy) the state agrees to the rounding of the
/// coarse sums split among the ranks: max |dp| / max |p| below 1e-10 (the simulated ranks of
/// ranks/tests.rs: 3.1e-14 over 10 steps). The steps are those of cfl 0.2 and force number
/// 0.025, as in ranks/tests.rs: at the default step, four times as long, the 2-rank step
/// statistics differ from one rank's and the state by 2.8e-8 of max |p|, the order of the
/// solve's tolerance (as from a solve stopping one iteration apart).
fn step(c: &mut Checks, pre: PpePreconditioner) {
    let comm = c.comm;
    let size = comm.size();
    let dx = 0.05;
    let mut prm = SolverParams::defaults(Dim::Two, dx);
    prm.ppe_preconditioner = pre;
    (prm.cfl, prm.force_number) = (0.2, 0.025);
    let support = prm.kernel().support();
    let mut global = tank(dx, support);
    let (lx, h) = (16.0 * dx, 10.0 * dx);
    let keep: Vec<bool> = (0..global.len())
        .map(|i| global.kind[i] == Kind::Wall || global.pos[i].x < lx)
        .collect();
    global.retain(&keep);
    for i in 0..global.len() {
        if global.kind[i] == Kind::Fluid {
            let x = global.pos[i];
            global.p[i] = prm.rho0 * 9.81 * (h - x.z).max(0.0);
            let a = std::f64::consts::PI * x.x / lx;
            global.vel[i] = Vec3::new(0.3 * (0.5 * a).sin(), 0.0, 0.05 * a.cos() * x.z / h);
        }
    }
    // Its own first partition (every cell weighted by all its particles), not the run's, so
    // that the first refreshes migrate and rebalance.
    let perm = CellGrid::sort_order(&global.pos, support, Dim::Two);
    global.permute(&perm);
    let grid = CellGrid::build(&global.pos, support, Dim::Two);
    let geom = CellGeometry::of_grid(&grid);
    let mut keys: Vec<u64> = global.pos.iter().map(|&x| geom.key(x)).collect();
    keys.dedup();
    let w = cell_weights(&grid, &global.kind, &vec![true; global.len()]);
    let part = Partition::balanced(&keys, &w, size).expect("a partition");
    let mut local = global.clone();
    let keep: Vec<bool> = (0..local.len())
        .map(|i| part.rank_of(geom.key(local.pos[i])) == comm.rank())
        .collect();
    local.retain(&keep);
    let d = Decomposition::new(comm, geom, part);
    let cmp = tsph_mpi::compare::against_one_rank_from(comm, global, local, d, &prm, STEPS)
        .unwrap_or_else(|e| panic!("the distributed-step check: {e}"));
    let (wrong, dp, stats_equal, migrated) = (
        cmp.differing,
        cmp.max_dp_rel,
        cmp.statistics_equal,
        cmp.migrated,
    );
    let iters = &cmp.iterations_ranks;
    let (name, ok) = match pre {
        PpePreconditioner::Jacobi => ("distributed step, Jacobi", wrong == 0 && stats_equal),
        PpePreconditioner::Multigrid => ("distributed step, multigrid across ranks", dp < 1e-10),
    };
    c.check(
        name,
        ok && cmp.every_particle_owned_once && (size == 1 || migrated > 0),
        format!(
            "{size} ranks, {STEPS} dam-break steps: {wrong} particle-steps with other bits than \
             one rank's, max |dp| / max |p| {dp:.1e}, statistics equal: {stats_equal}, every \
             particle owned once: {}, {migrated} particles migrated, {} rebalances (imbalance \
             above 1.10), up to {} halo copies on a rank, PPE iterations {}-{}",
            cmp.every_particle_owned_once,
            cmp.rebalances,
            cmp.halo_copies_max,
            iters.iter().min().unwrap_or(&0),
            iters.iter().max().unwrap_or(&0)
        ),
    );
}
