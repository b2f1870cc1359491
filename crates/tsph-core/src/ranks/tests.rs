//! `Solver::step_on` on 2 and 3 simulated ranks (`testing::ThreadComm`) against `Solver::step`
//! on one.

use super::*;
use crate::comm::SerialComm;
use crate::dim::Dim;
use crate::params::PpePreconditioner;
use crate::particles::{Kind, StateBits};
use crate::step::{Solver, StepStats};
use crate::testing::{partition, run_ranks, tank};
use crate::Vec3;
use std::collections::HashMap;

/// Steps of each run.
const STEPS: usize = 40;

/// A dam break in the 2D tank of dppe's tests (96 x 20 cells of dx = 0.02 m, three wall
/// layers): the water column is the left 36 x 16 particles, hydrostatic, with a smooth
/// velocity field (outflow towards the dry side, divergence), sorted by cell as a step
/// leaves it; the parameters with `pre` and without a fixed step.
fn dam_break(pre: PpePreconditioner) -> (Particles, SolverParams, CellGeometry, Partition3) {
    dam_break_in(Dim::Two, pre)
}

/// [`dam_break`] in 2D, or in 3D: a tank of 16 x 6 x 10 cells of dx = 0.05 m (three wall
/// layers), the column the left 8 x 6 x 8 particles.
fn dam_break_in(
    dim: Dim,
    pre: PpePreconditioner,
) -> (Particles, SolverParams, CellGeometry, Partition3) {
    let (dx, n, ntop, column) = match dim {
        Dim::Two => (0.02, [96, 1, 16], 20, 36.0),
        Dim::Three => (0.05, [16, 6, 8], 10, 8.0),
    };
    let mut prm = SolverParams::defaults(dim, dx);
    prm.ppe_preconditioner = pre;
    let support = prm.kernel().support();
    let mut parts = tank(dim, n, ntop, 3, dx);
    let (lx, h) = (column * dx, n[2] as f64 * dx);
    let keep: Vec<bool> = (0..parts.len())
        .map(|i| parts.kind[i] == Kind::Wall || parts.pos[i].x < lx)
        .collect();
    parts.retain(&keep);
    for i in 0..parts.len() {
        if parts.kind[i] == Kind::Fluid {
            let x = parts.pos[i];
            parts.p[i] = prm.rho0 * 9.81 * (h - x.z).max(0.0);
            let a = std::f64::consts::PI * x.x / lx;
            parts.vel[i] = Vec3::new(0.3 * (0.5 * a).sin(), 0.0, 0.05 * a.cos() * x.z / h);
        }
    }
    let perm = CellGrid::sort_order(&parts.pos, support, dim);
    parts.permute(&perm);
    let grid = CellGrid::build(&parts.pos, support, dim);
    let geom = CellGeometry::of_grid(&grid);
    let parts_of = [2, 3].map(|n| partition(&parts, &grid, n));
    (parts, prm, geom, Partition3(parts_of))
}

/// The partitions of the tank among 2 and 3 ranks.
struct Partition3([Partition; 2]);

/// The state of every particle by id and the statistics after each step.
struct Run {
    states: Vec<HashMap<u64, StateBits>>,
    stats: Vec<StepStats>,
}

fn one_rank(parts: &Particles, prm: &SolverParams, steps: usize) -> Run {
    let mut p = parts.clone();
    let mut solver = Solver::new(prm.clone());
    let mut run = Run {
        states: Vec::new(),
        stats: Vec::new(),
    };
    for _ in 0..steps {
        run.stats.push(solver.step(&mut p).expect("a step"));
        run.states
            .push((0..p.len()).map(|i| (p.id[i], p.state_bits(i))).collect());
    }
    run
}

/// Rank `comm.rank()` of a run on `comm.size()` ranks: its owned particles' states and the
/// statistics of each step, and the halo copies it held.
fn rank_run(
    comm: &dyn Comm,
    parts: &Particles,
    prm: &SolverParams,
    geom: CellGeometry,
    part: &Partition,
    steps: usize,
) -> (Run, Vec<usize>, usize) {
    let (run, copies, received, ..) =
        rank_run_rebalancing(comm, parts, prm, geom, part, steps, f64::INFINITY);
    (run, copies, received)
}

/// [`rank_run`] rebalancing whenever the imbalance passes `threshold`; also the rebalances and
/// the refreshes at which the cells' origin moved.
fn rank_run_rebalancing(
    comm: &dyn Comm,
    parts: &Particles,
    prm: &SolverParams,
    geom: CellGeometry,
    part: &Partition,
    steps: usize,
    threshold: f64,
) -> (Run, Vec<usize>, usize, usize, usize) {
    let mut local = parts.clone();
    let keep: Vec<bool> = (0..local.len())
        .map(|i| part.rank_of(geom.key(local.pos[i])) == comm.rank())
        .collect();
    local.retain(&keep);
    let mut ranks = Ranks::Many(Box::new(
        Decomposition::new(comm, geom, part.clone()).with_rebalance_threshold(threshold),
    ));
    let mut solver = Solver::new(prm.clone());
    let mut run = Run {
        states: Vec::new(),
        stats: Vec::new(),
    };
    let mut copies = Vec::new();
    for _ in 0..steps {
        run.stats
            .push(solver.step_on(&mut local, &mut ranks).expect("a step"));
        run.states.push(
            (0..local.len())
                .filter(|&i| ranks.owns(i))
                .map(|i| (local.id[i], local.state_bits(i)))
                .collect(),
        );
        if let Ranks::Many(d) = &ranks {
            copies.push(d.halo().map_or(0, Halo::n_halo));
        }
    }
    let (received, rebalances, moves) = match &ranks {
        Ranks::Many(d) => (d.received(), d.rebalances(), d.origin_moves()),
        Ranks::One => (0, 0, 0),
    };
    (run, copies, received, rebalances, moves)
}

/// The statistics that must agree, as bits: dt, u_max, volume error, theta, PPE iterations,
/// residual and convergence, fluid and surface counts.
fn stat_bits(s: &StepStats) -> (u64, u64, u64, u64, usize, u64, bool, usize, usize) {
    (
        s.dt.to_bits(),
        s.u_max.to_bits(),
        s.volume_error.to_bits(),
        s.corrected_share.to_bits(),
        s.ppe.iterations,
        s.ppe.residual.to_bits(),
        s.ppe.converged,
        s.n_fluid,
        s.n_surface,
    )
}

/// Particles of the N-rank run, by id, whose state differs in its bits from the one-rank
/// state after step `k`, and the largest differences of position and pressure (relative to
/// max |p|) and velocity; panics unless every particle is owned by exactly one rank.
fn compare(one: &Run, ranks: &[(Run, Vec<usize>, usize)], k: usize) -> (usize, f64, f64, f64) {
    let want = &one.states[k];
    let owned: usize = ranks.iter().map(|r| r.0.states[k].len()).sum();
    assert_eq!(owned, want.len(), "step {k}: every particle owned once");
    let pmax = want
        .values()
        .fold(0.0f64, |m, s| m.max(f64::from_bits(s.2).abs()));
    let (mut wrong, mut dx, mut dp, mut du) = (0, 0.0f64, 0.0f64, 0.0f64);
    for (run, ..) in ranks {
        for (id, s) in &run.states[k] {
            let w = want.get(id).expect("an id of the one-rank run");
            if s != w {
                wrong += 1;
            }
            for a in 0..3 {
                dx = dx.max((f64::from_bits(s.0[a]) - f64::from_bits(w.0[a])).abs());
                du = du.max((f64::from_bits(s.1[a]) - f64::from_bits(w.1[a])).abs());
            }
            dp = dp.max((f64::from_bits(s.2) - f64::from_bits(w.2)).abs() / pmax);
        }
    }
    (wrong, dx, dp, du)
}

/// With Jacobi, 40 steps of a dam break on 2 and 3 ranks (migration and halo rebuilt between
/// steps) give every particle the one-rank position, velocity, pressure, density and surface
/// flag bit for bit after every step, and every rank the one-rank statistics (dt, u_max,
/// volume error, theta, PPE iterations and residual, counts); on `SerialComm` through
/// `Ranks::Many` as well.
#[test]
fn n_ranks_step_the_one_rank_step_bit_for_bit() {
    let (parts, prm, geom, parts_of) = dam_break(PpePreconditioner::Jacobi);
    let one = one_rank(&parts, &prm, STEPS);
    assert!(
        one.stats
            .iter()
            .all(|s| s.u_max > 0.1 && s.ppe.iterations > 10),
        "a moving flow"
    );
    let serial_part = Partition::balanced(&[0], &[1.0], 1).unwrap();
    let serial = rank_run(&SerialComm, &parts, &prm, geom, &serial_part, STEPS);
    let mut runs = vec![(1, vec![serial])];
    for (n, part) in [2, 3].into_iter().zip(&parts_of.0) {
        runs.push((
            n,
            run_ranks(n, |c| rank_run(c, &parts, &prm, geom, part, STEPS)),
        ));
    }
    for (n, out) in &runs {
        let mut halo = (usize::MAX, 0);
        for k in 0..STEPS {
            let (wrong, dx, dp, _) = compare(&one, out, k);
            assert_eq!(
                wrong, 0,
                "{n} ranks, step {k}: {wrong} particles with other bits (max |dx| {dx:.1e} m, \
                 max |dp| / max |p| {dp:.1e})"
            );
            for (r, (run, ..)) in out.iter().enumerate() {
                assert_eq!(
                    stat_bits(&run.stats[k]),
                    stat_bits(&one.stats[k]),
                    "{n} ranks, rank {r}, step {k}"
                );
            }
            for r in out {
                halo = (halo.0.min(r.1[k]), halo.1.max(r.1[k]));
            }
        }
        let migrated: usize = out.iter().map(|r| r.2).sum();
        let iters: Vec<usize> = out[0].0.stats.iter().map(|s| s.ppe.iterations).collect();
        println!(
            "Jacobi, {n} ranks: {STEPS} steps bit for bit, PPE iterations {iters:?}, halo copies \
             per rank {}-{}, {migrated} particles migrated",
            halo.0, halo.1
        );
        if *n > 1 {
            assert!(halo.0 > 0, "{n} ranks: halos");
            assert!(migrated > 0, "{n} ranks: no particle changed rank");
        }
    }
}

/// Steps of the multigrid comparison.
const MG_STEPS: usize = 10;

/// The largest (position, velocity, relative pressure) differences of the runs `out` from
/// `reference` over all steps, and the most particles with other bits in one step.
fn largest(reference: &Run, out: &[(Run, Vec<usize>, usize)]) -> (f64, f64, f64, usize) {
    let (mut dx, mut du, mut dp, mut wrong) = (0.0f64, 0.0f64, 0.0f64, 0);
    for k in 0..reference.states.len() {
        let (w, x, p, u) = compare(reference, out, k);
        (dx, du, dp, wrong) = (dx.max(x), du.max(u), dp.max(p), wrong.max(w));
        for run in out {
            assert_eq!(
                stat_bits(&run.0.stats[k]),
                stat_bits(&out[0].0.stats[k]),
                "every rank the same statistics"
            );
        }
    }
    (dx, du, dp, wrong)
}

/// With the multigrid, 10 steps of the dam break on 1-3 ranks (`DistributedMultigrid` on
/// coarse levels kept between steps and rebuilt by the one-rank rule, `step::KeptHierarchy`),
/// against the one-rank step (`Multigrid` on its kept hierarchy): on one rank of this path the
/// one-rank bits (the partial sums of one rank are the sums); on 2 and 3 ranks the one-rank PPE
/// iterations at every step (6, 9, 7, 6, ...: the same rebuilds) and the state to the rounding
/// of the coarse sums split among ranks (measured 7.0e-15 / 3.1e-14 of max |p|, 1.1e-16 m,
/// 4.4e-16 / 1.3e-15 m/s; bounds 1e-12, 1e-14 m, 1e-13 m/s). The steps are those of cfl 0.2
/// and force number 0.025 (1.3 ms here): at the default step, four times as long, the same 10
/// steps cover four times the flow, which amplifies the split sums' rounding further (3 ranks:
/// 3.7e-14 m, 5.2e-14 m/s, 1.1e-13 of max |p|), so these bounds are of the shorter step.
#[test]
fn with_the_multigrid_n_ranks_step_the_one_rank_step_to_rounding() {
    let (parts, mut prm, geom, parts_of) = dam_break(PpePreconditioner::Multigrid);
    (prm.cfl, prm.force_number) = (0.2, 0.025);
    let one = one_rank(&parts, &prm, MG_STEPS);
    let serial_part = Partition::balanced(&[0], &[1.0], 1).unwrap();
    let serial = rank_run(&SerialComm, &parts, &prm, geom, &serial_part, MG_STEPS);
    let iters = |r: &Run| -> Vec<usize> { r.stats.iter().map(|s| s.ppe.iterations).collect() };
    let mut runs = vec![(1, vec![serial])];
    for (n, part) in [2, 3].into_iter().zip(&parts_of.0) {
        runs.push((
            n,
            run_ranks(n, |c| rank_run(c, &parts, &prm, geom, part, MG_STEPS)),
        ));
    }
    assert!(
        iters(&one).iter().any(|&i| i != iters(&one)[0]),
        "iterations vary"
    );
    for (n, out) in &runs {
        let (dx, du, dp, wrong) = largest(&one, out);
        println!(
            "multigrid, {n} ranks, {MG_STEPS} steps: against the one-rank step max |dx| \
             {dx:.1e} m, |du| {du:.1e} m/s, |dp| / max |p| {dp:.1e} (up to {wrong} particles \
             with other bits); PPE iterations {:?} (the one-rank step {:?})",
            iters(&out[0].0),
            iters(&one)
        );
        assert_eq!(iters(&out[0].0), iters(&one), "{n} ranks");
        if *n == 1 {
            assert_eq!(wrong, 0, "one rank of this path: the one-rank bits");
        }
        assert!(dp < 1e-12 && dx < 1e-14 && du < 1e-13, "{n} ranks");
    }
}

/// Steps of the 3D comparison.
const STEPS_3D: usize = 30;

/// The 3D dam break with Jacobi: 30 steps on 2 and 3 ranks (migration between them), every
/// particle's state and the statistics bit for bit the one-rank ones after every step.
#[test]
fn in_3d_n_ranks_step_the_one_rank_step_bit_for_bit() {
    let (parts, prm, geom, parts_of) = dam_break_in(Dim::Three, PpePreconditioner::Jacobi);
    let one = one_rank(&parts, &prm, STEPS_3D);
    assert!(one.stats.iter().all(|s| s.u_max > 0.1), "a moving flow");
    for (n, part) in [2, 3].into_iter().zip(&parts_of.0) {
        let out = run_ranks(n, |c| rank_run(c, &parts, &prm, geom, part, STEPS_3D));
        let mut halo = usize::MAX;
        for k in 0..STEPS_3D {
            let (wrong, dx, dp, _) = compare(&one, &out, k);
            assert_eq!(
                wrong, 0,
                "3D, {n} ranks, step {k}: max |dx| {dx:.1e} m, max |dp| / max |p| {dp:.1e}"
            );
            for (r, (run, ..)) in out.iter().enumerate() {
                assert_eq!(
                    stat_bits(&run.stats[k]),
                    stat_bits(&one.stats[k]),
                    "3D, {n} ranks, rank {r}, step {k}"
                );
            }
            halo = halo.min(out.iter().map(|r| r.1[k]).min().unwrap());
        }
        let migrated: usize = out.iter().map(|r| r.2).sum();
        let iters: Vec<usize> = out[0].0.stats.iter().map(|s| s.ppe.iterations).collect();
        println!(
            "3D, Jacobi, {n} ranks ({} particles): {STEPS_3D} steps bit for bit, PPE iterations \
             {iters:?}, at least {halo} halo copies per rank, {migrated} particles migrated",
            parts.len()
        );
        assert!(halo > 0, "3D, {n} ranks: halos");
        assert!(migrated > 0, "3D, {n} ranks: no particle changed rank");
    }
}

/// Every particle of the `n`-rank run `out` has the one-rank bits after every step.
fn assert_every_step_bit_for_bit(one: &Run, out: &[(Run, Vec<usize>, usize)], n: usize) {
    for k in 0..one.states.len() {
        let (wrong, dx, dp, _) = compare(one, out, k);
        assert_eq!(
            wrong, 0,
            "{n} ranks, step {k}: {wrong} particles with other bits (max |dx| {dx:.1e} m, \
             max |dp| / max |p| {dp:.1e})"
        );
    }
}

/// Rebalancing keeps the bits: with Jacobi and the threshold at 1 (rebalance whenever the
/// ranks' owned work is not exactly even, i.e. at nearly every step), 40 steps of the dam break
/// on 2 and 3 ranks equal the one-rank step bit for bit, as without rebalancing.
#[test]
fn rebalancing_keeps_the_one_rank_bits() {
    let (parts, prm, geom, parts_of) = dam_break(PpePreconditioner::Jacobi);
    let one = one_rank(&parts, &prm, STEPS);
    for (n, part) in [2, 3].into_iter().zip(&parts_of.0) {
        let out = run_ranks(n, |c| {
            rank_run_rebalancing(c, &parts, &prm, geom, part, STEPS, 1.0)
        });
        let rebalances = out[0].3;
        assert!(
            out.iter().all(|r| r.3 == rebalances),
            "every rank rebalances together"
        );
        assert!(
            rebalances >= STEPS / 2,
            "{n} ranks: {rebalances} rebalances"
        );
        let out: Vec<_> = out.into_iter().map(|(a, b, c, ..)| (a, b, c)).collect();
        assert_every_step_bit_for_bit(&one, &out, n);
        let migrated: usize = out.iter().map(|r| r.2).sum();
        println!(
            "Jacobi, {n} ranks rebalancing at imbalance > 1: {rebalances} rebalances in {STEPS} \
             steps, {migrated} particles migrated, bit for bit"
        );
    }
}

/// The cells' origin follows the lowest particle: the dam break with no wall left of the water
/// (the left wall and the floor under it removed), so that the water runs off the floor's end
/// and falls, moving the one-rank origin in x and z. With Jacobi and the default rebalancing,
/// 40 steps on 2 and 3 ranks equal the one-rank step bit for bit.
#[test]
fn a_moving_origin_keeps_the_one_rank_bits() {
    let (mut parts, prm, ..) = dam_break(PpePreconditioner::Jacobi);
    let keep: Vec<bool> = (0..parts.len())
        .map(|i| parts.kind[i] != Kind::Wall || parts.pos[i].x > 0.0)
        .collect();
    parts.retain(&keep);
    let support = prm.kernel().support();
    let perm = CellGrid::sort_order(&parts.pos, support, Dim::Two);
    parts.permute(&perm);
    let grid = CellGrid::build(&parts.pos, support, Dim::Two);
    let geom = CellGeometry::of_grid(&grid);
    let one = one_rank(&parts, &prm, STEPS);
    for n in [2, 3] {
        let part = partition(&parts, &grid, n);
        let out = run_ranks(n, |c| {
            rank_run_rebalancing(
                c,
                &parts,
                &prm,
                geom,
                &part,
                STEPS,
                crate::partition::REBALANCE_IMBALANCE,
            )
        });
        let (rebalances, moves) = (out[0].3, out[0].4);
        assert!(
            moves >= STEPS / 2,
            "{n} ranks: the origin moved {moves} times"
        );
        let out: Vec<_> = out.into_iter().map(|(a, b, c, ..)| (a, b, c)).collect();
        assert_every_step_bit_for_bit(&one, &out, n);
        println!(
            "Jacobi, {n} ranks, no wall left of the water: the origin moved at {moves} of {} \
             refreshes, {rebalances} rebalances, bit for bit",
            STEPS + 1
        );
    }
}
