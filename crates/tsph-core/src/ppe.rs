//! The stabilized pressure Poisson equation (Asai et al. 2012):
//!
//!   <lap p^{n+1}>_i = (rho0/dt) <div u*>_i + alpha (rho0 - rho^n_i) / dt^2
//!
//! With a sound speed c (`numerics.sound_speed`, off by default) the water is quasi-compressible:
//! the continuity equation with p = c^2 (rho - rho0), (p^{n+1} - p^n) / (rho0 c^2 dt) =
//! -div u^{n+1}, and div u^{n+1} = div u* - (dt/rho0) lap p^{n+1} give
//!
//!   <lap p^{n+1}>_i - k p^{n+1}_i = (rho0/dt) <div u*>_i + alpha (rho0 - rho^n_i) / dt^2 - k p^n_i,
//!   k = 1 / (c dt)^2,
//!
//! the compressible projection of the MPS/ISPH literature (Khayyer & Gotoh 2010, J. Hydraul.
//! Res. 48; Shakibaeinia & Jin 2010). At rest p^{n+1} = p^n and the two terms cancel; in an
//! impact the pressure rises over the acoustic time instead of within one step.
//!
//! alpha = 0 is the divergence-free form (Cummins & Rudman 1999); alpha = 1 is exactly the
//! density-invariance form of Shao & Lo (2003), since substituting
//! rho* = rho^n - dt rho0 div u* into lap p = (rho0 - rho*)/dt^2 gives the right-hand side above.
//!
//! Unknowns: the pressure of every particle. Rows:
//! - fluid, interior:  sum_j (-L_ij)(p_i - p_j) = -rhs_i   (multiplied by -1 so the diagonal is
//!   positive; L_ij from `operators.rs`; neighbours j are fluid or wall particles)
//! - fluid, free surface:  p_i = p_s,i   (Dirichlet, [`surface_pressures`])
//! - dry walls, inactive walls:  p_i = 0   (Dirichlet)
//! - wall with a wet marker:  p_d - sum_j w_dj p_j = rho0 g . (x_d - sum_j w_dj x_j)   (virtual
//!   marker with the hydrostatic shift, `boundary.rs`)
//!
//! The wall rows make the matrix non-symmetric, so it is solved with BiCGSTAB (`linalg.rs`).
//! Off-diagonal values are stored aligned with the fluid neighbour list and with the marker
//! rows, so the matrix costs one f32 per neighbour pair and no second index array.

use crate::boundary::Markers;
use crate::linalg::LinearOperator;
use crate::neighbours::NeighbourList;
use crate::operators::PairContext;
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Row {
    Dirichlet,
    Fluid,
    Wall,
}

pub struct PpeSystem<'a> {
    pub rows: Vec<Row>,
    pub diag: Vec<f64>,
    /// -(-L_ij) = L_ij, aligned with `fluid_nl.idx` (read for fluid rows only), in single
    /// precision: the
    /// SpMV of the Krylov solve is memory-bound and these values are most of its traffic. The
    /// diagonal is summed from the rounded values in f64, so a constant pressure stays in the
    /// null space of every fluid row; vectors and reductions stay f64 (docs/performance.md).
    pub fluid_vals: Vec<f32>,
    pub fluid_nl: &'a NeighbourList,
    pub markers: &'a Markers,
    pub rhs: Vec<f64>,
}

/// Inputs of the assembly.
pub struct PpeInputs<'a> {
    pub parts: &'a Particles,
    pub ctx: PairContext<'a>,
    pub markers: &'a Markers,
    /// <div u*>_i (fluid rows).
    pub div_u_star: &'a [f64],
    /// L_ij of every pair of `ctx.nl` ([`PairContext::laplacian_coefficients`]); becomes the
    /// matrix storage.
    pub laplacian: Vec<f32>,
    pub dt: f64,
    pub rho0: f64,
    pub alpha: f64,
    /// k = 1 / (c dt)^2 of the quasi-compressible form (1/m^2), 0 for incompressible water.
    pub compressibility: f64,
    pub gravity: crate::Vec3,
    /// Dirichlet values of the free-surface fluid rows ([`surface_pressures`]), one per particle
    /// (consumed by the assembly).
    pub surface_pressure: Vec<f64>,
}

/// No tension: p_i = max(p_i, 0) after the solve, for every row (docs/architecture.md,
/// "Violent flows"). Water at atmospheric pressure holds no gauge tension to speak of; where the
/// PPE asks for one (a jet leaving the bulk, a splash separating, a row whose support is half
/// empty without being flagged free surface), the fluid separates, as at the free surface
/// (p = 0 there too), instead of being pulled back. Negative pressures are what made gradient B
/// pair particles (the tensile instability) and, with the corrected gradient, gave single rows
/// of -30 ... -90 kPa in a 0.3 m tank after the run-up fell back; without them the closed-tank
/// dam breaks run to t sqrt(g/H) = 25. The same rule is common in MPS and ISPH codes
/// (Koshizuka & Oka 1996; Gotoh & Khayyer 2016). Fluid rows only: a wall particle's value is
/// the ghost of the Neumann condition, p_v + rho0 g . (x_d - x_v), which is below zero where
/// the wall particle lies above its marker near the water line; clamping those moved still
/// water (mean displacement 0.30 dx in 2 s, the test limit is 0.05 dx). The wall rows are then
/// evaluated again from the clamped fluid values ([`PpeSystem::clamp_tension`]).
pub fn without_tension(p: &mut [f64], parts: &Particles) {
    p.par_iter_mut()
        .zip(parts.kind.par_iter())
        .with_min_len(4096)
        .for_each(|(v, k)| {
            if k.moves() {
                *v = v.max(0.0);
            }
        });
}

/// Dirichlet values p_s of the free-surface rows: the pressure half a spacing below the water
/// surface, carried along the previous step's pressure gradient at the particle,
///
///   p_s,i = (dx/2) |<grad p^n>_i|   (0 where the gradient cannot be fitted),
///
/// with the corrected gradient of the corrector (`include` as there: dry wall particles out).
/// A free-surface particle stands for the volume dx^d around its centre, so the water surface
/// lies about dx/2 beyond it; p = 0 at the centre puts the surface half a spacing too low and the
/// whole hydrostatic column with it (floor pressure rho0 g (H - dx/2): -2.10 % for the 2D
/// still-water tank, -4.33 % for the 3D one, docs/validation/still-water.md). In still water
/// |grad p| = rho0 g, so p_s = rho0 g dx/2; in free fall grad p = 0 and p_s = 0. The value
/// lags one step; as an iteration (p_s from a fit that contains p_s) it contracts by about 1/2
/// per step.
/// Rows that are not free-surface fluid get 0.
pub fn surface_pressures(
    parts: &Particles,
    ctx: &PairContext,
    coeffs: &[f32],
    dx: f64,
    two_d: bool,
    include: impl Fn(usize) -> bool + Sync,
) -> Vec<f64> {
    (0..parts.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            if !(parts.kind[i].moves() && parts.surface[i]) || ctx.nl.of(i).is_empty() {
                return 0.0;
            }
            ctx.corrected_gradient(i, coeffs, &parts.p, two_d, &include)
                .map_or(0.0, |g| 0.5 * dx * g.length())
        })
        .collect()
}

impl<'a> PpeSystem<'a> {
    pub fn assemble(inp: PpeInputs<'a>) -> PpeSystem<'a> {
        let parts = inp.parts;
        let n = parts.len();
        let nl = inp.ctx.nl;
        let rows: Vec<Row> = (0..n)
            .into_par_iter()
            .map(|i| match parts.kind[i] {
                // Inflow buffer particles are fluid rows too, so the pressure is continuous
                // across an inlet face (their rho is rho0: no density-error term).
                Kind::Fluid | Kind::Inflow if !parts.surface[i] && !nl.of(i).is_empty() => {
                    Row::Fluid
                }
                Kind::Fluid | Kind::Inflow => Row::Dirichlet,
                Kind::Wall if inp.markers.is_wet(i) => Row::Wall,
                Kind::Wall => Row::Dirichlet,
            })
            .collect();
        // Off-diagonal values, aligned with the neighbour list: the Laplacian coefficients
        // L_ij of the step (shared with the viscous term). Only fluid rows use them.
        let fluid_vals = inp.laplacian;
        let k = inp.compressibility;
        let diag: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|i| match rows[i] {
                Row::Fluid => {
                    k - fluid_vals[nl.off[i]..nl.off[i + 1]]
                        .iter()
                        .map(|&v| v as f64)
                        .sum::<f64>()
                }
                _ => 1.0,
            })
            .collect();
        let dt = inp.dt;
        let rhs: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|i| match rows[i] {
                Row::Fluid => {
                    let b = inp.rho0 / dt * inp.div_u_star[i]
                        + inp.alpha * (inp.rho0 - parts.rho[i]) / (dt * dt)
                        - k * parts.p[i];
                    -b
                }
                Row::Wall => inp.markers.pressure_offset(parts, i, inp.rho0, inp.gravity),
                Row::Dirichlet => inp.surface_pressure[i],
            })
            .collect();
        PpeSystem {
            rows,
            diag,
            fluid_vals,
            fluid_nl: nl,
            markers: inp.markers,
            rhs,
        }
    }

    /// [`without_tension`] followed by the wet wall rows that mirror a clamped fluid value
    /// evaluated again from the clamped values, p_d = rhs_d + sum_j w_dj p_j (the wall row of
    /// the system; its neighbours j are all fluid). The solve's wall values mirror the fluid
    /// values before the clamp, so a wall beside fluid rows that asked for tension kept that
    /// tension (-10 kPa beside fluid at 0 in the closed tank A at H/dx = 150) and pulled the
    /// water into itself. The other wall rows keep the solve's values (bit for bit the same
    /// results where nothing was clamped next to a wall).
    pub fn clamp_tension(&self, p: &mut [f64], parts: &Particles) {
        let clamped: Vec<bool> = (0..p.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|i| parts.kind[i].moves() && p[i] < 0.0)
            .collect();
        without_tension(p, parts);
        let m = self.markers;
        let walls: Vec<(usize, f64)> = (0..self.rows.len())
            .into_par_iter()
            .with_min_len(4096)
            .filter(|&i| self.rows[i] == Row::Wall)
            .filter_map(|i| {
                let (a, b) = (m.nl.off[i], m.nl.off[i + 1]);
                let idx = &m.nl.idx[a..b];
                idx.iter()
                    .any(|&j| clamped[j as usize])
                    .then(|| (i, self.rhs[i] + gather_dot(&m.w[a..b], idx, p)))
            })
            .collect();
        for (i, v) in walls {
            p[i] = v;
        }
    }

    /// Make every row i with `!keep(i)` a Dirichlet row p_i = 0 (diagonal 1, right-hand side
    /// 0). A rank's system over its owned particles and halo copies keeps its owned rows: the
    /// copies' rows belong to their owners (`dppe.rs`), and as Dirichlet rows they are outside
    /// the aggregates of a multigrid built on this rank's system.
    pub fn keep_rows(&mut self, keep: impl Fn(usize) -> bool + Sync) {
        (&mut self.rows, &mut self.diag, &mut self.rhs)
            .into_par_iter()
            .enumerate()
            .filter(|(i, _)| !keep(*i))
            .for_each(|(_, (row, d, b))| {
                *row = Row::Dirichlet;
                *d = 1.0;
                *b = 0.0;
            });
    }

    /// The matrix values' storage, for the next step's [`PairContext::laplacian_coefficients_into`].
    pub fn into_buffer(self) -> Vec<f32> {
        self.fluid_vals
    }

    /// Heap bytes of the assembled system (without the shared neighbour lists).
    pub fn bytes(&self) -> usize {
        self.rows.capacity()
            + (self.diag.capacity() + self.rhs.capacity()) * 8
            + self.fluid_vals.capacity() * 4
    }
}

/// sum_k vals[k] x[idx[k]], the inner loop of the SpMV (about two thirds of a step's time).
///
/// Four independent partial sums: with one accumulator the loop is bound by the latency of the
/// floating-point add chain (~4 cycles per neighbour), not by memory; four chains let the
/// loads overlap (docs/performance.md). The summation order is fixed, so results do not depend
/// on the thread count.
///
/// Indexing `x` without bounds checks: every index comes from a neighbour list built over the
/// same particle set, so it is below `x.len()` (checked on entry in debug builds; `apply`
/// asserts that `x` has one entry per particle).
#[inline]
pub(crate) fn gather_dot<V: Copy + Into<f64>>(vals: &[V], idx: &[u32], x: &[f64]) -> f64 {
    debug_assert_eq!(vals.len(), idx.len());
    debug_assert!(idx.iter().all(|&j| (j as usize) < x.len()));
    // SAFETY (all `get_unchecked` below): j < x.len(), see above.
    let at = |j: u32| unsafe { *x.get_unchecked(j as usize) };
    let mut s = [0.0f64; 4];
    let (vc, vr) = vals.split_at(vals.len() & !3);
    let (ic, ir) = idx.split_at(vc.len());
    for (v, j) in vc.chunks_exact(4).zip(ic.chunks_exact(4)) {
        s[0] += v[0].into() * at(j[0]);
        s[1] += v[1].into() * at(j[1]);
        s[2] += v[2].into() * at(j[2]);
        s[3] += v[3].into() * at(j[3]);
    }
    for (&v, &j) in vr.iter().zip(ir) {
        s[0] += v.into() * at(j);
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

impl PpeSystem<'_> {
    /// (A x)_i. `x` must have one entry per particle (see [`gather_dot`]).
    #[inline]
    pub fn row_times(&self, i: usize, x: &[f64]) -> f64 {
        match self.rows[i] {
            Row::Dirichlet => x[i],
            Row::Fluid => {
                let nl = self.fluid_nl;
                let (a, b) = (nl.off[i], nl.off[i + 1]);
                self.diag[i] * x[i] + gather_dot(&self.fluid_vals[a..b], &nl.idx[a..b], x)
            }
            Row::Wall => {
                let m = self.markers;
                let (a, b) = (m.nl.off[i], m.nl.off[i + 1]);
                x[i] - gather_dot(&m.w[a..b], &m.nl.idx[a..b], x)
            }
        }
    }
}

impl LinearOperator for PpeSystem<'_> {
    fn n_rows(&self) -> usize {
        self.rows.len()
    }

    fn apply(&self, x: &[f64], y: &mut [f64]) {
        assert_eq!(x.len(), self.rows.len());
        y.par_iter_mut()
            .enumerate()
            .with_min_len(512)
            .for_each(|(i, y)| *y = self.row_times(i, x));
    }

    fn diagonal(&self) -> Vec<f64> {
        self.diag.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::{Kernel, KernelKind};
    use crate::neighbours::CellGrid;
    use crate::params::SolverParams;
    use crate::step::Neighbourhood;
    use crate::Vec3;

    /// A perturbed 2D block of fluid (no walls) with a compressive velocity field.
    fn block() -> (Particles, NeighbourList, Kernel) {
        let dx = 0.1;
        let kernel = Kernel::new(KernelKind::CubicSpline, 1.3 * dx, crate::dim::Dim::Two);
        let mut p = Particles::default();
        for k in 0..12 {
            for i in 0..12 {
                let jitter = 0.05 * dx * (((i * 7 + k * 13) % 11) as f64 / 11.0 - 0.5);
                let x = Vec3::new(i as f64 * dx + jitter, 0.0, k as f64 * dx - jitter);
                p.push_fluid(x, -0.3 * x, 1000.0, 1000.0 * dx * dx);
            }
        }
        let perm = CellGrid::sort_order(&p.pos, kernel.support(), crate::dim::Dim::Two);
        p.permute(&perm);
        let grid = CellGrid::build(&p.pos, kernel.support(), crate::dim::Dim::Two);
        let nl = NeighbourList::build(&grid, &p.pos, kernel.support(), |_| true);
        let rho = PairContext::of(&p, &nl, &kernel).density();
        p.rho = rho;
        (p, nl, kernel)
    }

    /// The system of the wall-less `block` (no markers, free-surface rows at 0, no gravity,
    /// rho0 = 1000) with the divergence `div` of its u*.
    fn block_system<'a>(
        p: &'a Particles,
        ctx: PairContext<'a>,
        markers: &'a Markers,
        div: &'a [f64],
        (dt, alpha, compressibility): (f64, f64, f64),
    ) -> PpeSystem<'a> {
        PpeSystem::assemble(PpeInputs {
            parts: p,
            ctx,
            laplacian: ctx.laplacian_coefficients(),
            markers,
            div_u_star: div,
            dt,
            rho0: 1000.0,
            alpha,
            compressibility,
            gravity: Vec3::ZERO,
            surface_pressure: vec![0.0; p.len()],
        })
    }

    #[test]
    fn alpha_zero_and_one_give_the_two_classical_forms() {
        let (p, nl, kernel) = block();
        let markers = Markers::default();
        let ctx = PairContext::of(&p, &nl, &kernel);
        let div = ctx.divergence(&ctx.laplacian_coefficients(), &p.vel);
        let (dt, rho0) = (1e-3, 1000.0);
        let rhs = |alpha: f64| block_system(&p, ctx, &markers, &div, (dt, alpha, 0.0)).rhs;
        let (r0, r1) = (rhs(0.0), rhs(1.0));
        let mut checked = 0;
        for i in 0..p.len() {
            if nl.of(i).is_empty() {
                continue;
            }
            // alpha = 0: Cummins & Rudman, lap p = (rho0/dt) div u*  (rows store -rhs).
            assert!(
                (-r0[i] - rho0 / dt * div[i]).abs() <= 1e-9 * (rho0 / dt * div[i]).abs().max(1.0)
            );
            // alpha = 1: Shao & Lo, lap p = (rho0 - rho*)/dt^2 with rho* = rho - dt rho0 div u*.
            let rho_star = p.rho[i] - dt * rho0 * div[i];
            let shao_lo = (rho0 - rho_star) / (dt * dt);
            assert!(
                (-r1[i] - shao_lo).abs() <= 1e-9 * shao_lo.abs().max(1.0),
                "{} vs {}",
                -r1[i],
                shao_lo
            );
            checked += 1;
        }
        assert!(checked > 100);
    }

    /// The quasi-compressible rows (k = 1 / (c dt)^2) differ from the incompressible ones by
    /// k (p_i - p^n_i): the pressure of the last step satisfies both alike (at rest the sound
    /// speed changes nothing), and any other pressure is pulled towards it.
    #[test]
    fn the_compressibility_term_vanishes_at_the_last_steps_pressure() {
        let (mut p, nl, kernel) = block();
        for (i, v) in p.p.iter_mut().enumerate() {
            *v = 100.0 + (i % 7) as f64 * 30.0;
        }
        let markers = Markers::default();
        let ctx = PairContext::of(&p, &nl, &kernel);
        let div = ctx.divergence(&ctx.laplacian_coefficients(), &p.vel);
        let (dt, c) = (1e-3, 20.0);
        let k = 1.0 / (c * dt * c * dt);
        let sys = |k: f64| block_system(&p, ctx, &markers, &div, (dt, 0.05, k));
        let (a, b) = (sys(0.0), sys(k));
        let residual = |s: &PpeSystem, x: &[f64]| {
            let mut y = vec![0.0; x.len()];
            s.apply(x, &mut y);
            y.iter().zip(&s.rhs).map(|(y, r)| y - r).collect::<Vec<_>>()
        };
        let (ra, rb) = (residual(&a, &p.p), residual(&b, &p.p));
        let other: Vec<f64> = p.p.iter().map(|v| v + 50.0).collect();
        let (oa, ob) = (residual(&a, &other), residual(&b, &other));
        let mut fluid = 0;
        for i in 0..p.len() {
            if a.rows[i] != Row::Fluid {
                continue;
            }
            fluid += 1;
            assert!((ra[i] - rb[i]).abs() <= 1e-9 * k * 100.0, "row {i}");
            assert!(
                (ob[i] - oa[i] - 50.0 * k).abs() <= 1e-6 * k * 50.0,
                "row {i}"
            );
        }
        assert!(fluid > 100);
    }

    #[test]
    fn fluid_rows_have_a_positive_diagonal_equal_to_minus_the_offdiagonal_sum() {
        let (p, nl, kernel) = block();
        let markers = Markers::default();
        let ctx = PairContext::of(&p, &nl, &kernel);
        let div = ctx.divergence(&ctx.laplacian_coefficients(), &p.vel);
        let sys = block_system(&p, ctx, &markers, &div, (1e-3, 0.01, 0.0));
        // A constant pressure is in the null space of every fluid row (the Laplacian of a constant).
        let ones = vec![1.0; p.len()];
        let mut y = vec![0.0; p.len()];
        sys.apply(&ones, &mut y);
        for (i, &yi) in y.iter().enumerate() {
            if sys.rows[i] == Row::Fluid {
                assert!(sys.diag[i] > 0.0);
                assert!(yi.abs() < 1e-9 * sys.diag[i]);
            }
        }
    }

    /// Water on a floor of three wall layers, with fluid pressures that ask for tension in one
    /// half: after the clamp, the wall rows restored from the clamped fluid values satisfy
    /// their rows again (before the restore the walls under the clamped half still mirror the
    /// negative values).
    #[test]
    fn wall_rows_follow_the_fluid_values_after_the_clamp() {
        let dx = 0.01;
        let dim = crate::dim::Dim::Two;
        let kernel = Kernel::new(KernelKind::CubicSpline, 1.3 * dx, dim);
        let mut p = Particles::default();
        let m = 1000.0 * dx * dx;
        for i in 0..16 {
            let x = (i as f64 + 0.5) * dx;
            for k in 0..3 {
                let z = -(k as f64 + 0.5) * dx;
                p.push_wall(
                    Vec3::new(x, 0.0, z),
                    Vec3::new(x, 0.0, 0.0),
                    Vec3::Z,
                    0,
                    1000.0,
                    m,
                );
            }
            for k in 0..6 {
                p.push_fluid(
                    Vec3::new(x, 0.0, (k as f64 + 0.5) * dx),
                    Vec3::ZERO,
                    1000.0,
                    m,
                );
            }
        }
        let nb = Neighbourhood::rebuild(&mut p, kernel.support(), &SolverParams::defaults(dim, dx));
        let (grid, nl) = (&nb.grid, &nb.fluid);
        let markers = Markers::build(&p, grid, nl, &kernel, 1000.0);
        let ctx = PairContext::of(&p, nl, &kernel);
        let div = vec![0.0; p.len()];
        let sys = PpeSystem::assemble(PpeInputs {
            parts: &p,
            ctx,
            laplacian: ctx.laplacian_coefficients(),
            markers: &markers,
            div_u_star: &div,
            dt: 1e-3,
            rho0: 1000.0,
            alpha: 0.05,
            compressibility: 0.0,
            gravity: Vec3::new(0.0, 0.0, -9.81),
            surface_pressure: vec![0.0; p.len()],
        });
        // Fluid: 100 Pa at x > 8 dx, -500 Pa (tension) at x < 8 dx; walls: their rows exactly.
        let mut pr: Vec<f64> = (0..p.len())
            .map(|i| match p.kind[i] {
                Kind::Fluid if p.pos[i].x > 8.0 * dx => 100.0,
                Kind::Fluid => -500.0,
                _ => 0.0,
            })
            .collect();
        let residual = |pr: &[f64]| {
            let mut y = vec![0.0; pr.len()];
            sys.apply(pr, &mut y);
            (0..pr.len())
                .filter(|&i| sys.rows[i] == Row::Wall)
                .map(|i| (y[i] - sys.rhs[i]).abs())
                .fold(0.0, f64::max)
        };
        // Walls from the unclamped values (as the solve leaves them).
        for i in 0..p.len() {
            if sys.rows[i] == Row::Wall {
                let mut y = vec![0.0; p.len()];
                sys.apply(&pr, &mut y);
                pr[i] += sys.rhs[i] - y[i];
            }
        }
        assert!(residual(&pr) < 1e-9);
        let mut clamped_only = pr.clone();
        without_tension(&mut clamped_only, &p);
        assert!(
            residual(&clamped_only) > 100.0,
            "the clamp alone leaves the walls behind"
        );
        let before = pr.clone();
        sys.clamp_tension(&mut pr, &p);
        assert!(residual(&pr) < 1e-9);
        // The walls under the half that was never clamped keep their values bit for bit.
        assert!((0..p.len())
            .filter(|&i| sys.rows[i] == Row::Wall && p.pos[i].x > 12.0 * dx)
            .all(|i| pr[i] == before[i]));
        let walls = (0..p.len()).filter(|&i| sys.rows[i] == Row::Wall).count();
        assert!(walls >= 16, "{walls} wet wall rows");
        assert!((0..p.len())
            .filter(|&i| sys.rows[i] == Row::Wall)
            .all(|i| pr[i] > -1.0));
    }
}
