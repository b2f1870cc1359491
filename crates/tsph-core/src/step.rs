//! The one time-step skeleton of the stabilized ISPH method (projection method,
//! ../shared/docs/method.md):
//!
//! 1. sort particles by cell (Morton order), rebuild cells and fluid neighbour lists;
//! 2. summation density rho^n, free-surface flags from rho^n / rho0, from a sparse support
//!    (sparse rows, drops and spray, `sparse.rs`) and for films one particle thick on steep
//!    walls (`sheets.rs`), the last two at p = 0;
//! 3. virtual markers of the active walls; wall velocities mirrored from u^n;
//! 4. predictor  u*_i = u^n_i + dt (nu <lap u^n>_i + g);
//! 5. wall velocities mirrored from u* - dt g (normal part only: the slip mirror), plus dt g;
//!    <div u*>_i by gradient A;
//! 6. stabilized PPE  <lap p>_i = (rho0/dt) <div u*>_i + alpha (rho0 - rho^n_i)/dt^2, with
//!    p = (dx/2) |<grad p^n>| on the free surface (`ppe::surface_pressures`) and the
//!    virtual-marker rows for walls, BiCGSTAB started from p^n + dt dp/dt (the last step's rate);
//!    then no tension on the fluid rows, p = max(p, 0) (`ppe::without_tension`), and the wall
//!    rows beside clamped rows evaluated again from the clamped values (`PpeSystem::clamp_tension`);
//! 7. corrector  u^{n+1}_i = u*_i - (dt/rho0) <grad p^{n+1}>_i with the corrected gradient
//!    (Bonet & Lok 1999) on every fluid row, dry wall particles left out of it, blended with
//!    gradient B where the corrected one alone would add kinetic energy (projection.rs);
//! 8. no-penetration safeguard next to walls (penetration.rs);
//!    x^{n+1}_i = x^n_i + dt u^{n+1}_i + dr_i (dr: particle shifting, shifting.rs, plus the
//!    position correction of compressed water, compression.rs); moving walls
//!    move by their shift; a particle that still ended up inside a wall cell is put back
//!    (penetration.rs).
//!
//! Violent flows (docs/architecture.md, "Violent flows"): no tension, the energy-stable
//! corrector and the shifting of step 8 (only tangential to the surface in the free-surface
//! zone, [`surface_zone`]); a step whose time step has collapsed is refused
//! (`diagnostics::check_time_step`).
//!
//! Inflow buffer particles ([`Kind::Inflow`]) are the one prescribed-velocity hook: they take
//! part as fluid in the neighbour lists, the divergence and the PPE (fluid rows, rho = rho0);
//! the predictor gives them the fluid's gravity part, u*_i = u^n_i + dt g, so that the
//! projection holds the buffer up as it holds the water beside it (the walls under them and the
//! water beside them take dt g; rows without it carry no weight, the buffer's pressure next to
//! the floor falls about 5 % below hydrostatic and draws the water next to the face out along
//! the floor: docs/boundaries.md, "Absorbing inlet"), and the corrector sets the velocity the
//! caller gave back, u^{n+1}_i = u^n_i (a Dirichlet velocity condition); step 8 moves them with
//! it. Their free-surface
//! flag is geometric (the top particle of its lattice column, see
//! [`update_density_and_surface`]), because the density test would also flag the upstream end
//! of the buffer, where the support is cut by the end of the buffer and not by air.
//!
//! Still water (docs/validation/still-water.md, "Decisions"): the walls mirror u* - dt g and
//! take dt g (step 5), so that the floor holds the water through the Neumann condition of its
//! rows only and is not counted twice; the corrector uses the corrected gradient, which is exact
//! for a linear pressure on any arrangement, because gradient B turns the hydrostatic pressure
//! into a pre-stress under which the square lattice slips along its diagonals (it stays only as
//! the energy-stable fallback of step 7); wall particles with a dry marker are left out of the
//! fit (they pulled the surface-wall corner apart).
//!
//! Moving walls ([`Solver::moving_walls`], moving_walls.rs: a piston wavemaker) have their
//! velocity over the step in the mirrors of steps 3 and 5 and in the safeguards of step 8, and
//! move by their shift in step 8, after the fluid and before the put-back; the neighbour search
//! at the end of the step sees them there. Without them every wall is at rest and the step is
//! the same, operation for operation.
//!
//! The time step for step n is chosen from the state at t^n (CFL, viscous and force limits) or
//! fixed. Anything that varies (more boundary types, inflow, multi-rank halos) plugs in around
//! this skeleton; there is no second copy of it. On a rank of several ([`Solver::step_on`] with
//! `ranks::Ranks::Many`) the same skeleton runs on the rank's owned particles and halo copies:
//! the sort of step 1 is the rank's (migration, halo, the cells of all ranks), the fields its
//! rows read at copies are taken from the owners where they are computed, the sums, maxima and
//! counts are global and the PPE is distributed (ranks.rs says which field, where, and why).

use crate::boundary::Markers;
use crate::diagnostics::{self, BlowUp};
use crate::linalg::{self, SolveStats};
use crate::moving_walls::{MovingWall, WallMotion};
use crate::multigrid::{FineMap, Hierarchy, Multigrid, MultigridOptions};
use crate::neighbours::{CellGrid, NeighbourList};
use crate::operators::PairContext;
use crate::params::{PpePreconditioner, SolverParams, WallVelocity};
use crate::particles::{Kind, Particles};
use crate::ppe::{PpeInputs, PpeSystem};
use crate::ranks::Ranks;
use crate::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The limit that set a step's dt ([`choose_dt_and_limit`]); steps.csv `dt_limit` is its code.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DtLimit {
    /// `dt_fixed`.
    #[default]
    Fixed = 0,
    /// cfl dx / u_max.
    Cfl = 1,
    /// force_number sqrt(h / |g|).
    Force = 2,
    /// visc_number h^2 / nu.
    Viscous = 3,
    /// dt_max.
    DtMax = 4,
    /// Shortened by [`land_softly`] to land on the end time.
    EndTime = 5,
}

impl DtLimit {
    /// The steps.csv code (docs/formats.md).
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// What one step did.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct StepStats {
    pub dt: f64,
    /// What set `dt`.
    #[serde(default)]
    pub dt_limit: DtLimit,
    pub ppe: SolveStatsRecord,
    pub n_fluid: usize,
    pub n_surface: usize,
    pub u_max: f64,
    /// Relative SPH volume error of the fluid (see [`fluid_volume_error`]).
    pub volume_error: f64,
    /// Wall seconds spent in each phase.
    pub timing: PhaseTiming,
    /// Share theta of the corrected gradient in the corrector (1: all of it; the rest is
    /// gradient B so that the corrector adds no kinetic energy, projection.rs).
    #[serde(default = "one")]
    pub corrected_share: f64,
    /// Whether this step built a multigrid hierarchy (false: it reused the kept one).
    #[serde(default)]
    pub ppe_hierarchy_built: bool,
    /// The same wall time, finer (for benchmarks; not written to the run's outputs).
    #[serde(skip)]
    pub detail: StepDetail,
}

fn one() -> f64 {
    1.0
}

/// Wall seconds of the sub-phases of one step ([`Solver::step`]); `refresh` is the neighbour
/// search and density at the end of the step (and at its start, when the state was not fresh).
#[derive(Clone, Copy, Debug, Default)]
pub struct StepDetail {
    pub refresh: f64,
    pub markers: f64,
    pub laplacian_coefficients: f64,
    pub predictor: f64,
    pub mirror_divergence: f64,
    pub assembly: f64,
    pub ppe: f64,
    pub corrector: f64,
    pub wall_limit: f64,
    pub move_eject: f64,
}

impl std::ops::AddAssign for StepDetail {
    fn add_assign(&mut self, o: Self) {
        self.refresh += o.refresh;
        self.markers += o.markers;
        self.laplacian_coefficients += o.laplacian_coefficients;
        self.predictor += o.predictor;
        self.mirror_divergence += o.mirror_divergence;
        self.assembly += o.assembly;
        self.ppe += o.ppe;
        self.corrector += o.corrector;
        self.wall_limit += o.wall_limit;
        self.move_eject += o.move_eject;
    }
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct SolveStatsRecord {
    pub iterations: usize,
    pub residual: f64,
    pub converged: bool,
}

impl From<SolveStats> for SolveStatsRecord {
    fn from(s: SolveStats) -> Self {
        SolveStatsRecord {
            iterations: s.iterations,
            residual: s.residual,
            converged: s.converged,
        }
    }
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct PhaseTiming {
    pub neighbours: f64,
    pub operators: f64,
    pub assembly: f64,
    pub ppe: f64,
}

impl std::ops::AddAssign for PhaseTiming {
    fn add_assign(&mut self, o: Self) {
        self.neighbours += o.neighbours;
        self.operators += o.operators;
        self.assembly += o.assembly;
        self.ppe += o.ppe;
    }
}

/// The neighbour structures of the current configuration (kept for probes and outputs).
#[derive(Default)]
pub struct Neighbourhood {
    pub grid: CellGrid,
    pub fluid: NeighbourList,
}

impl Neighbourhood {
    /// Sort `parts` by cell and rebuild cells and fluid neighbour lists.
    pub fn rebuild(parts: &mut Particles, support: f64, params: &SolverParams) -> Neighbourhood {
        let mut nb = Neighbourhood::default();
        nb.update(parts, support, params);
        nb
    }

    /// [`Self::rebuild`] in place: the neighbour-list buffers of the previous configuration are
    /// reused, so the old and the new lists never coexist.
    pub fn update(&mut self, parts: &mut Particles, support: f64, params: &SolverParams) {
        self.sort_and_bin(parts, support, params);
        let kind = &parts.kind;
        self.fluid
            .rebuild(&self.grid, &parts.pos, support, |i| kind[i].moves());
    }

    /// [`Self::update`] that also returns the summation density of every row
    /// ([`crate::operators::density_row`]), summed while each list row is built (the same values
    /// as [`PairContext::density`] afterwards, without a second pass over the lists).
    pub fn update_with_density(
        &mut self,
        parts: &mut Particles,
        params: &SolverParams,
    ) -> Vec<f64> {
        self.update_with_density_on(parts, params, &mut Ranks::One)
    }

    /// [`Self::update_with_density`] on one rank or on the local set of a rank of several
    /// (ranks.rs: the halo built and the set sorted in the cells of all ranks).
    pub fn update_with_density_on(
        &mut self,
        parts: &mut Particles,
        params: &SolverParams,
        ranks: &mut Ranks,
    ) -> Vec<f64> {
        let kernel = params.kernel();
        let support = kernel.support();
        match ranks {
            Ranks::One => self.sort_and_bin(parts, support, params),
            Ranks::Many(d) => {
                let geom = d.rebuild_local_set(parts, support);
                self.grid = CellGrid::build_at(geom.origin, &parts.pos, support, params.dim);
            }
        }
        let (pos, mass, rho, kind) = (&parts.pos, &parts.mass, &parts.rho, &parts.kind);
        self.fluid.rebuild_with_rows(
            &self.grid,
            pos,
            support,
            |i| kind[i].moves(),
            |i, nb| crate::operators::density_row(pos, mass, rho, &kernel, i, nb),
        )
    }

    /// Sort `parts` by cell and rebuild the cells.
    fn sort_and_bin(&mut self, parts: &mut Particles, support: f64, params: &SolverParams) {
        let perm = CellGrid::sort_order(&parts.pos, support, params.dim);
        parts.permute(&perm);
        drop(perm);
        self.grid = CellGrid::build(&parts.pos, support, params.dim);
    }
}

/// Density and free-surface flags of the current configuration. Fluid: summation density and
/// rho/rho0 < threshold; walls and inflow buffer particles keep rho0 (the buffer's upstream end
/// has a cut support that is not a compression); inflow buffer: the column-top rule below.
pub fn update_density_and_surface(
    parts: &mut Particles,
    nb: &Neighbourhood,
    params: &SolverParams,
) {
    let kernel = params.kernel();
    let rho = PairContext::of(parts, &nb.fluid, &kernel).density();
    set_density_and_surface(parts, nb, params, &rho, &Ranks::One);
}

/// [`update_density_and_surface`] with the summation density `rho` of every row given; on a
/// rank of several the copies' rho (before the flags) and flags (at the end) are their owners'.
fn set_density_and_surface(
    parts: &mut Particles,
    nb: &Neighbourhood,
    params: &SolverParams,
    rho: &[f64],
    ranks: &Ranks,
) -> Vec<usize> {
    let shared;
    let rho = if let Ranks::Many(_) = ranks {
        let mut r = rho.to_vec();
        ranks.share(&mut r);
        shared = r;
        &shared[..]
    } else {
        rho
    };
    let thr = params.free_surface_density * params.rho0;
    (parts.rho.par_iter_mut(), parts.surface.par_iter_mut())
        .into_par_iter()
        .zip(rho.par_iter().zip(parts.kind.par_iter()))
        .for_each(|((r, s), (&new, &k))| {
            if k == Kind::Fluid {
                *r = new;
            }
            *s = k == Kind::Fluid && *r < thr;
        });
    // Sparse rows: drops and spray, free surface at p = 0 (crate::sparse).
    let full = crate::sparse::lattice_neighbours(
        params.kernel().support() / params.dx,
        params.dim == crate::dim::Dim::Three,
    );
    let mut at_zero = crate::sparse::flag_sparse(parts, &nb.fluid, full);
    // Films one particle thick on steep walls, free surface at p = 0 (crate::sheets).
    let sheets = crate::sheets::sheets_on_steep_walls(parts, &nb.fluid, params, &at_zero);
    for &i in &sheets {
        parts.surface[i] = true;
    }
    at_zero.extend(sheets);
    // Inflow buffer: surface = no moving particle directly above in the same lattice column
    // (horizontal offset < dx/2, 0 < dz < 1.5 dx). Buffer particles move horizontally on the
    // lattice rows, so this finds the top particle of each column.
    if parts.kind.contains(&Kind::Inflow) {
        let dx = params.dx;
        let flags: Vec<(usize, bool)> = (0..parts.len())
            .into_par_iter()
            .filter(|&i| parts.kind[i] == Kind::Inflow)
            .map(|i| {
                let xi = parts.pos[i];
                let covered = nb.fluid.of(i).iter().any(|&j| {
                    let d = parts.pos[j as usize] - xi;
                    parts.kind[j as usize].moves()
                        && d.z > 0.0
                        && d.z < 1.5 * dx
                        && d.x.abs() < 0.5 * dx
                        && d.y.abs() < 0.5 * dx
                });
                (i, !covered)
            })
            .collect();
        for (i, s) in flags {
            parts.surface[i] = s;
        }
    }
    ranks.share(&mut parts.surface);
    at_zero
}

/// The free-surface zone: `zone[i]` for fluid and inflow rows that are free-surface particles
/// or have one among their neighbours.
pub fn surface_zone(parts: &Particles, nl: &NeighbourList) -> Vec<bool> {
    (0..parts.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            parts.kind[i].moves()
                && (parts.surface[i] || nl.of(i).iter().any(|&j| parts.surface[j as usize]))
        })
        .collect()
}

/// Steps a multigrid [`Hierarchy`] is kept at most before it is rebuilt (the iteration
/// penalty below usually comes first in a moving flow).
pub const HIERARCHY_STEPS: u32 = 16;
/// A kept hierarchy is rebuilt once the solves on it have taken this many BiCGSTAB iterations
/// more, summed over them, than the fewest any of them took: a rebuild costs about 1-2
/// iterations, so it is paid once the staleness has cost as much (the rent-or-buy rule). The
/// figures against earlier rules: docs/performance/ppe.md, "Decisions".
pub const HIERARCHY_PENALTY: usize = 2;

/// A multigrid hierarchy kept between steps, with what decides its rebuild. Part of a run's
/// checkpoint, so a resumed run continues with the hierarchy (and the rebuild schedule) of the
/// uninterrupted one.
#[derive(Serialize, Deserialize)]
pub struct KeptHierarchy {
    pub hierarchy: Hierarchy,
    /// Steps since the build.
    pub steps: u32,
    /// Fewest BiCGSTAB iterations of a solve on this hierarchy.
    pub best_iterations: usize,
    /// Sum over the solves on this hierarchy of their iterations above `best_iterations`
    /// (each counted against the best up to and including itself).
    pub penalty: usize,
}

impl KeptHierarchy {
    /// A hierarchy just built, with no solve on it yet.
    pub(crate) fn new(hierarchy: Hierarchy) -> KeptHierarchy {
        KeptHierarchy {
            hierarchy,
            steps: 0,
            best_iterations: usize::MAX,
            penalty: 0,
        }
    }

    pub(crate) fn is_fresh_enough(&self) -> bool {
        self.steps < HIERARCHY_STEPS && self.penalty < HIERARCHY_PENALTY
    }

    /// Record a converged solve on this hierarchy.
    pub(crate) fn record(&mut self, iterations: usize) {
        self.best_iterations = self.best_iterations.min(iterations);
        self.penalty += iterations - self.best_iterations;
    }
}

/// BiCGSTAB on the PPE with the case's preconditioner, warm-started from `p`.
///
/// The multigrid hierarchy in `kept` is reused while it is fresh enough
/// ([`HIERARCHY_STEPS`], [`HIERARCHY_PENALTY`]) and built when `kept` is empty (the first
/// step; a resumed run gets the kept hierarchy from its checkpoint). A multigrid solve that
/// does not converge is continued with Jacobi from where it
/// stopped (from zero if it produced non-finite values), so a configuration the aggregation
/// handles badly costs iterations instead of a failed step; the reported iterations are the
/// sum, and the hierarchy is dropped, so the next step builds a fresh one. Also returns whether
/// a hierarchy was built.
fn solve_ppe(
    sys: &PpeSystem,
    p: &mut [f64],
    parts: &Particles,
    prm: &SolverParams,
    kept: &mut Option<KeptHierarchy>,
) -> (SolveStats, bool) {
    let (tol, max) = (prm.ppe_tolerance, prm.ppe_max_iterations);
    match prm.ppe_preconditioner {
        PpePreconditioner::Jacobi => (linalg::bicgstab(sys, &sys.rhs, p, tol, max), false),
        PpePreconditioner::Multigrid => {
            // A fresh build maps this step's rows itself; a kept hierarchy maps them anew.
            let mut map = None;
            if !kept.as_ref().is_some_and(|k| k.is_fresh_enough()) {
                let opts = MultigridOptions::default();
                let (hierarchy, m) =
                    Hierarchy::build_mapped(sys, &parts.pos, prm.dx, prm.dim, opts);
                map = Some(m);
                *kept = Some(KeptHierarchy::new(hierarchy));
            }
            let hier = &kept.as_ref().expect("built above").hierarchy;
            let built = map.is_some();
            let map = map.unwrap_or_else(|| FineMap::of(sys, hier, &parts.pos));
            let mg = Multigrid::with_map(sys, hier, map);
            let first = linalg::bicgstab_with(sys, &mg, &sys.rhs, p, tol, max);
            drop(mg);
            if first.converged {
                kept.as_mut().expect("built above").record(first.iterations);
                return (first, built);
            }
            *kept = None;
            if p.iter().any(|v| !v.is_finite()) {
                p.iter_mut().for_each(|v| *v = 0.0);
            }
            let then = linalg::bicgstab(sys, &sys.rhs, p, tol, max);
            let stats = SolveStats {
                iterations: first.iterations + then.iterations,
                ..then
            };
            (stats, built)
        }
    }
}

/// rate = (new - old) / dt, the pressure trend the next PPE starts along (`p^n + dt rate`,
/// linear extrapolation in time; at 1M particles 5.1 instead of 5.7 BiCGSTAB iterations over
/// 16 steps, docs/performance.md). No trend from the initial state (`first`: not a solution of
/// the PPE) nor across a change of row kind: a pressure of exactly 0 is a Dirichlet row's
/// (free surface, dry wall), never a solved value.
pub fn update_pressure_rate(rate: &mut [f64], new: &[f64], old: &[f64], dt: f64, first: bool) {
    rate.par_iter_mut()
        .zip(new.par_iter().zip(old.par_iter()))
        .for_each(|(r, (&new, &old))| {
            *r = if first || new == 0.0 || old == 0.0 {
                0.0
            } else {
                (new - old) / dt
            }
        });
}

/// Time step from the current state: min(C dx/u_max, C_v h^2/nu, C_f sqrt(h/|g|), dt_max), or
/// the fixed one.
pub fn choose_dt(parts: &Particles, params: &SolverParams) -> f64 {
    choose_dt_and_limit(parts, params).0
}

/// [`choose_dt`] and the limit that set it (on a tie the first of CFL, viscous, force).
pub fn choose_dt_and_limit(parts: &Particles, params: &SolverParams) -> (f64, DtLimit) {
    choose_dt_and_limit_on(parts, params, &Ranks::One)
}

/// [`choose_dt_and_limit`] from the owned particles of all ranks (ranks.rs). Collective.
pub fn choose_dt_and_limit_on(
    parts: &Particles,
    params: &SolverParams,
    ranks: &Ranks,
) -> (f64, DtLimit) {
    if let Some(dt) = params.dt_fixed {
        return (dt, DtLimit::Fixed);
    }
    let u_max = fluid_speed_max_on(parts, ranks);
    let h = params.h();
    let mut best = (params.dt_max, DtLimit::DtMax);
    let mut take = |dt: f64, limit| {
        if dt < best.0 {
            best = (dt, limit);
        }
    };
    if u_max > 0.0 {
        take(params.cfl * params.dx / u_max, DtLimit::Cfl);
    }
    if params.nu > 0.0 {
        take(params.visc_number * h * h / params.nu, DtLimit::Viscous);
    }
    let g = params.gravity.length();
    if g > 0.0 {
        take(params.force_number * (h / g).sqrt(), DtLimit::Force);
    }
    best
}

/// The step to take when `remaining` (s) is left to a time that must be hit exactly: the
/// natural step, or, within two natural steps of the target, half the remaining time and then the
/// rest. So the last step is never much shorter than the natural one: a tiny dt would blow up the
/// density-error term alpha (rho0 - rho)/dt^2 of the PPE.
pub fn land_softly(natural: f64, remaining: f64) -> f64 {
    if remaining >= 2.0 * natural {
        natural
    } else if remaining > natural {
        0.5 * remaining
    } else {
        remaining.max(0.0)
    }
}

pub fn fluid_speed_max(parts: &Particles) -> f64 {
    fluid_speed_max_on(parts, &Ranks::One)
}

/// The largest speed of the moving particles owned by any rank (ranks.rs). Collective.
pub fn fluid_speed_max_on(parts: &Particles, ranks: &Ranks) -> f64 {
    ranks.max(parts.len(), |i| {
        if parts.kind[i].moves() {
            parts.vel[i].length()
        } else {
            0.0
        }
    })
}

/// Relative SPH volume error of the fluid: (sum_i m_i/rho_i - sum_i m_i/rho0) / sum_i m_i/rho0,
/// with rho_i the summation density for interior particles and rho0 for free-surface particles
/// (whose kernel support is truncated, so their summation density is not a compression measure).
pub fn fluid_volume_error(parts: &Particles, rho0: f64) -> f64 {
    fluid_volume_error_on(parts, rho0, &Ranks::One)
}

/// [`fluid_volume_error`] of the owned particles of all ranks (ranks.rs). Collective.
pub fn fluid_volume_error_on(parts: &Particles, rho0: f64, ranks: &Ranks) -> f64 {
    let v = ranks.sum(parts.len(), |i| {
        if parts.kind[i] != Kind::Fluid {
            0.0
        } else if parts.surface[i] {
            parts.mass[i] / rho0
        } else {
            parts.mass[i] / parts.rho[i]
        }
    });
    let v0 = ranks.sum(parts.len(), |i| {
        if parts.kind[i] == Kind::Fluid {
            parts.mass[i] / rho0
        } else {
            0.0
        }
    });
    if v0 > 0.0 {
        v / v0 - 1.0
    } else {
        0.0
    }
}

/// The stabilized ISPH solver: parameters plus the state carried between steps.
pub struct Solver {
    pub params: SolverParams,
    pub time: f64,
    pub step: u64,
    /// Neighbour structures of the current configuration (valid when `fresh`).
    pub nb: Neighbourhood,
    /// Time left (s) to an instant the next steps must hit exactly (the end of the run); the
    /// step length approaches it with [`land_softly`]. Infinite: no such instant.
    pub dt_limit: f64,
    fresh: bool,
    /// The multigrid hierarchy kept between steps (see [`solve_ppe`]).
    hierarchy: Option<KeptHierarchy>,
    /// The storage of the Laplacian coefficients, kept for the next step.
    lap_buffer: Vec<f32>,
    /// Wall bodies moved along a prescribed displacement (empty: every wall is at rest).
    pub moving_walls: Vec<MovingWall>,
    /// Rows of the current configuration flagged free surface at p = 0 (sparse rows, crate::sparse,
    /// and sheets on steep walls, crate::sheets), valid when `fresh`.
    at_zero: Vec<usize>,
}

impl Solver {
    pub fn new(params: SolverParams) -> Solver {
        Solver {
            params,
            time: 0.0,
            step: 0,
            nb: Neighbourhood::default(),
            dt_limit: f64::INFINITY,
            fresh: false,
            hierarchy: None,
            lap_buffer: Vec::new(),
            moving_walls: Vec::new(),
            at_zero: Vec::new(),
        }
    }

    /// Sort the particles, rebuild the neighbour structures and update density and free-surface
    /// flags for the current positions (no-op if already done). Probes and outputs call this
    /// so that they see the state the next step starts from.
    pub fn refresh(&mut self, parts: &mut Particles) {
        self.refresh_on(parts, &mut Ranks::One)
    }

    /// [`Self::refresh`] on one rank or on a rank of several: there `parts` is the rank's local
    /// set, which this migrates, completes with its halo and sorts (ranks.rs). Collective.
    pub fn refresh_on(&mut self, parts: &mut Particles, ranks: &mut Ranks) {
        if !self.fresh {
            let rho = self.nb.update_with_density_on(parts, &self.params, ranks);
            self.at_zero = set_density_and_surface(parts, &self.nb, &self.params, &rho, ranks);
            self.fresh = true;
        }
    }

    /// Mark the neighbour structures stale (after particles were added or removed).
    pub fn invalidate(&mut self) {
        self.fresh = false;
    }

    /// The multigrid hierarchy kept for the next step (None: the next step builds one), for
    /// the checkpoint.
    pub fn kept_hierarchy(&self) -> Option<&KeptHierarchy> {
        self.hierarchy.as_ref()
    }

    /// Continue with `kept` (from a checkpoint) as the kept hierarchy.
    pub fn set_kept_hierarchy(&mut self, kept: Option<KeptHierarchy>) {
        self.hierarchy = kept;
    }

    /// Advance one step. On a blow-up the particles are left unchanged.
    pub fn step(&mut self, parts: &mut Particles) -> Result<StepStats, BlowUp> {
        self.step_on(parts, &mut Ranks::One)
    }

    /// [`Self::step`] on one rank or on a rank of several (ranks.rs): there `parts` is the
    /// rank's local set, the rows are evaluated on it, the owned ones kept, the values its
    /// rows read at halo copies taken from their owners, and the reductions and the PPE are
    /// global; the statistics are those of all ranks. After it `parts` holds the rank's owned
    /// particles and halo copies sorted by cell (`ranks.owns`). Collective.
    pub fn step_on(
        &mut self,
        parts: &mut Particles,
        ranks: &mut Ranks,
    ) -> Result<StepStats, BlowUp> {
        let t0 = Instant::now();
        // 1-2. Neighbours, density, free surface.
        self.refresh_on(parts, ranks);
        let t_nb = t0.elapsed().as_secs_f64();
        let prm = &self.params;
        let kernel = prm.kernel();
        let (natural, limit) = choose_dt_and_limit_on(parts, prm, ranks);
        let owns = |i: usize| ranks.owns(i);
        diagnostics::check_time_step(parts, prm, natural, self.step, self.time, owns)?;
        let dt = land_softly(natural, self.dt_limit);
        let bound = if dt < natural {
            DtLimit::EndTime
        } else {
            limit
        };

        // The moving walls over this step (none: all at rest).
        let motion = WallMotion::over_step(&self.moving_walls, self.time, dt);
        // 3. Markers and wall velocities from u^n. Only rows near wall particles can have
        // wall neighbours (the same result as visiting all rows); the ranges belong to the
        // neighbour lists of the step's start, which both safeguards of step 8 use as well (a
        // moving wall moves only at the end of step 8, by well under a cell).
        let near_walls = self.nb.grid.ranges_near(|j| parts.kind[j] == Kind::Wall);
        let markers = Markers::build_in_with(
            parts,
            &self.nb.grid,
            &self.nb.fluid,
            &kernel,
            prm.rho0,
            &near_walls,
            |b| ranks.share(b),
        );
        let mut u = parts.vel.clone();
        markers.mirror_velocity(parts, prm.wall_velocity, &mut u, Vec3::ZERO, &motion);
        ranks.share(&mut u);
        let t_mk = t0.elapsed().as_secs_f64();

        let ctx = PairContext::of(parts, &self.nb.fluid, &kernel);
        // 4. Predictor (the viscous Laplacian row by row, no array of it, from the L_ij that
        // the PPE matrix reuses); u^n is not needed after it.
        let lap_coeffs = ctx.laplacian_coefficients_into(std::mem::take(&mut self.lap_buffer));
        let t_lc = t0.elapsed().as_secs_f64();
        let mut u_star: Vec<Vec3> = (0..parts.len())
            .into_par_iter()
            .with_min_len(256)
            .map(|i| {
                match parts.kind[i] {
                    Kind::Fluid => {
                        u[i] + (ctx.laplacian_vec_at(i, &lap_coeffs, &u) * prm.nu + prm.gravity)
                            * dt
                    }
                    // The buffer's weight (see the module doc); step 7 sets u^n back.
                    Kind::Inflow => u[i] + prm.gravity * dt,
                    Kind::Wall => u[i],
                }
            })
            .collect();
        drop(u);
        // 4b. Wall friction of the unresolved boundary layer (log-law wall function) on the
        // layer next to the walls, implicit in the tangential velocity (wall_friction.rs).
        if let Some(k_s) = prm.wall_roughness {
            crate::wall_friction::apply_in(
                parts,
                &self.nb.fluid,
                &mut u_star,
                dt,
                prm.dx,
                k_s,
                prm.nu,
                &near_walls,
                &motion,
            );
        }
        ranks.share(&mut u_star);
        let t_pred = t0.elapsed().as_secs_f64();
        // 5. Wall velocities from u*, divergence of u*. The walls mirror u* - dt g and then
        // take dt g like the fluid: the gravity part of the predictor is held by the Neumann
        // pressure condition of the wall rows (step 6), not by the wall velocity (see the
        // module doc). The divergence sees the no-penetration part of the wall condition only
        // (the slip mirror, whatever `wall_velocity` is): the tangential condition is the
        // viscous term's (step 4); a no-slip ghost's reversed tangential velocity turned fast
        // flow along irregular walls into divergence and spurious pressure (docs/architecture.md,
        // "Violent flows").
        markers.mirror_velocity(
            parts,
            WallVelocity::Slip,
            &mut u_star,
            prm.gravity * dt,
            &motion,
        );
        ranks.share(&mut u_star);
        let div_u = ctx.divergence(&lap_coeffs, &u_star);
        let t_ops = t0.elapsed().as_secs_f64();

        // 6. PPE, the free-surface rows at their Dirichlet values.
        let two_d = prm.dim == crate::dim::Dim::Two;
        let mut dry: Vec<bool> = (0..parts.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|j| parts.kind[j] == Kind::Wall && !markers.is_wet(j))
            .collect();
        ranks.share(&mut dry);
        let mut surface_pressure =
            crate::ppe::surface_pressures(parts, &ctx, &lap_coeffs, prm.dx, two_d, |j| !dry[j]);
        for &i in &self.at_zero {
            surface_pressure[i] = 0.0;
        }
        let mut sys = PpeSystem::assemble(PpeInputs {
            parts,
            ctx,
            markers: &markers,
            div_u_star: &div_u,
            laplacian: lap_coeffs,
            dt,
            rho0: prm.rho0,
            alpha: prm.alpha,
            compressibility: prm.sound_speed.map_or(0.0, |c| 1.0 / (c * dt).powi(2)),
            gravity: prm.gravity,
            surface_pressure,
        });
        // Start: p^n extrapolated with the last step's rate, p^n + dt (p^n - p^(n-1)) / dt_(n-1).
        let mut p: Vec<f64> = (0..parts.len())
            .into_par_iter()
            .map(|i| {
                if sys.rows[i] == crate::ppe::Row::Dirichlet {
                    sys.rhs[i]
                } else {
                    parts.p[i] + dt * parts.p_rate[i]
                }
            })
            .collect();
        let t_asm = t0.elapsed().as_secs_f64();
        let (stats, hierarchy_built) = match &*ranks {
            Ranks::One => solve_ppe(&sys, &mut p, parts, prm, &mut self.hierarchy),
            Ranks::Many(d) => d.solve_ppe(&mut sys, &mut p, parts, prm, &mut self.hierarchy),
        };
        let t_ppe = t0.elapsed().as_secs_f64();
        sys.clamp_tension(&mut p, parts);
        ranks.share(&mut p);
        let lap_coeffs = sys.into_buffer();

        // 7. Corrector with the corrected gradient on every fluid row (the wall pressures of the
        // solve as neighbour values, dry wall particles left out; see the module doc), blended
        // with gradient B where it alone would add kinetic energy. u* becomes u^{n+1} in place.
        let (grad_p, theta) = crate::projection::corrector_gradient(
            parts,
            &u_star,
            ctx.corrected_gradients(&lap_coeffs, &p, two_d, |j| !dry[j]),
            || ctx.gradient_b(&lap_coeffs, &p),
            dt,
            prm.rho0,
            ranks,
        );
        drop(dry);
        self.lap_buffer = lap_coeffs;
        let mut new_vel = u_star;
        new_vel
            .par_iter_mut()
            .zip(grad_p.par_iter())
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, (u, g))| {
                // Walls: mirrored; inflow buffer: the prescribed velocity set back (the
                // predictor gave it dt g).
                match parts.kind[i] {
                    Kind::Fluid => *u -= *g * (dt / prm.rho0),
                    Kind::Inflow => *u = parts.vel[i],
                    Kind::Wall => {}
                }
            });
        drop(grad_p);
        let t_corr = t0.elapsed().as_secs_f64();
        crate::penetration::limit_wall_approach_in(
            parts,
            &self.nb.fluid,
            &mut new_vel,
            dt,
            prm.dx,
            &near_walls,
            &motion,
        );
        let t_wall = t0.elapsed().as_secs_f64();

        let checked =
            diagnostics::check_step(parts, &p, &new_vel, &stats, self.step, self.time, owns);
        if ranks.any(checked.is_err()) {
            return Err(checked
                .err()
                .unwrap_or_else(|| diagnostics::elsewhere("the step", self.step, self.time)));
        }
        // Particle shifting (none when switched off): in the free-surface zone, the rows whose
        // kernel support is cut by the surface, only its part tangential to the surface
        // (shifting.rs).
        // Both read the kernel gradients from this step's L_ij (the positions and densities of
        // the step's start, which they were computed from).
        let coeffs = &self.lap_buffer;
        let shift = (prm.shifting > 0.0).then(|| {
            let zone = surface_zone(parts, &self.nb.fluid);
            crate::shifting::shifts(&ctx, coeffs, &parts.kind, &new_vel, &zone, prm, dt)
        });
        // Position correction of compressed water (none when switched off; compression.rs).
        let shift = if prm.position_correction > 0.0 {
            let c = crate::compression::compression_shifts_with(&ctx, coeffs, parts, prm, |l| {
                ranks.share(l)
            });
            Some(match shift {
                Some(mut s) => {
                    s.iter_mut().zip(&c).for_each(|(a, b)| *a += *b);
                    s
                }
                None => c,
            })
        } else {
            shift
        };

        // 8. Move.
        update_pressure_rate(&mut parts.p_rate, &p, &parts.p, dt, self.step == 0);
        parts.p = p;
        parts.vel = new_vel;
        let kinds = &parts.kind;
        let vel = &parts.vel;
        parts.pos.par_iter_mut().enumerate().for_each(|(i, x)| {
            if kinds[i].moves() {
                *x += vel[i] * dt + shift.as_ref().map_or(Vec3::ZERO, |s| s[i]);
            }
        });
        drop(shift);
        motion.apply(parts);
        crate::penetration::eject_from_walls_in(
            parts,
            &self.nb.fluid,
            prm.dx,
            two_d,
            &near_walls,
            &motion,
        );
        let t_end = t0.elapsed().as_secs_f64();
        let rho0 = prm.rho0;

        self.time += dt;
        self.step += 1;
        self.fresh = false;
        self.refresh_on(parts, ranks);
        let t_nb2 = t0.elapsed().as_secs_f64() - t_end;
        let n_fluid = ranks.count(parts.len(), |i| parts.kind[i] == Kind::Fluid);
        let u_max = fluid_speed_max_on(parts, ranks);
        if let Some(k) = &mut self.hierarchy {
            k.steps += 1;
        }
        Ok(StepStats {
            dt,
            dt_limit: bound,
            ppe: stats.into(),
            n_fluid,
            n_surface: ranks.count(parts.len(), |i| parts.surface[i]),
            u_max,
            volume_error: fluid_volume_error_on(parts, rho0, ranks),
            corrected_share: theta,
            ppe_hierarchy_built: hierarchy_built,
            timing: PhaseTiming {
                neighbours: t_nb + t_nb2,
                operators: (t_ops - t_nb) + (t_end - t_ppe),
                assembly: t_asm - t_ops,
                ppe: t_ppe - t_asm,
            },
            detail: StepDetail {
                refresh: t_nb + t_nb2,
                markers: t_mk - t_nb,
                laplacian_coefficients: t_lc - t_mk,
                predictor: t_pred - t_lc,
                mirror_divergence: t_ops - t_pred,
                assembly: t_asm - t_ops,
                ppe: t_ppe - t_asm,
                corrector: t_corr - t_ppe,
                wall_limit: t_wall - t_corr,
                move_eject: t_end - t_wall,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::{choose_dt, choose_dt_and_limit, land_softly, update_pressure_rate, DtLimit};
    use crate::dim::Dim;
    use crate::params::SolverParams;
    use crate::particles::Particles;
    use crate::Vec3;

    #[test]
    fn the_time_step_names_the_limit_that_set_it() {
        let dx = 0.02;
        let mut prm = SolverParams::defaults(Dim::Three, dx);
        let h = prm.h();
        let force = prm.force_number * (h / 9.81).sqrt();
        let mut parts = Particles::default();
        parts.push_fluid(Vec3::ZERO, Vec3::ZERO, 1000.0, 1.0);
        let check = |parts: &Particles, prm: &SolverParams, want: DtLimit| {
            let (dt, limit) = choose_dt_and_limit(parts, prm);
            assert_eq!(limit, want);
            assert_eq!(dt, choose_dt(parts, prm));
            dt
        };
        // At rest: the force number.
        assert_eq!(check(&parts, &prm, DtLimit::Force), force);
        // Fast enough that cfl dx / u is below the force limit.
        let u = 2.0 * prm.cfl * dx / force;
        parts.vel[0] = Vec3::new(u, 0.0, 0.0);
        assert_eq!(check(&parts, &prm, DtLimit::Cfl), prm.cfl * dx / u);
        // Viscous, then dt_max, then fixed.
        prm.nu = 1.0;
        check(&parts, &prm, DtLimit::Viscous);
        prm.nu = 0.0;
        prm.gravity = Vec3::ZERO;
        parts.vel[0] = Vec3::ZERO;
        assert_eq!(check(&parts, &prm, DtLimit::DtMax), prm.dt_max);
        prm.dt_fixed = Some(1e-4);
        assert_eq!(check(&parts, &prm, DtLimit::Fixed), 1e-4);
        assert_eq!(
            [
                DtLimit::Fixed,
                DtLimit::Cfl,
                DtLimit::Force,
                DtLimit::Viscous,
                DtLimit::DtMax,
                DtLimit::EndTime
            ]
            .map(DtLimit::code),
            [0, 1, 2, 3, 4, 5]
        );
    }

    #[test]
    fn the_pressure_rate_has_no_trend_from_the_start_or_across_dirichlet_rows() {
        let old = [100.0, 0.0, 50.0, 20.0];
        let new = [110.0, 30.0, 0.0, 20.0];
        let mut rate = [7.0; 4];
        update_pressure_rate(&mut rate, &new, &old, 0.5, false);
        assert_eq!(rate, [20.0, 0.0, 0.0, 0.0]);
        update_pressure_rate(&mut rate, &new, &old, 0.5, true);
        assert_eq!(rate, [0.0; 4]);
    }

    #[test]
    fn the_last_steps_land_on_the_target_without_a_tiny_step() {
        let natural = 1e-3;
        let mut t = 0.0;
        let end = 0.01234;
        let mut steps = Vec::new();
        while t < end - 1e-15 {
            let dt = land_softly(natural, end - t);
            steps.push(dt);
            t += dt;
        }
        assert!((t - end).abs() < 1e-15);
        assert!(
            steps.iter().all(|&dt| dt >= 0.5 * natural && dt <= natural),
            "{steps:?}"
        );
        assert_eq!(land_softly(natural, f64::INFINITY), natural);
    }
}
