//! Probes: values sampled from the particles at fixed places, every step.
//!
//! - point pressure (Pa): Shepard-normalised SPH interpolation over fluid and (virtual-marker)
//!   wall particles, p(x) = sum_j V_j W(x - x_j) p_j / sum_j V_j W(x - x_j); a point where the
//!   fluid share of the Shepard sum is below `DRY_FRACTION` is dry and reads 0;
//! - water level (m) on a vertical line from z0 to z1 at (x, y), from the fluid colour
//!   c(z) = sum_fluid (m_j / rho0) W(x - x_j) (nominal volumes: the summation density of the
//!   surface particles is low where their support is cut, and m_j / rho_j would lift the
//!   reading by ~0.3-0.4 dx) and its crossings of 1/2, read as [`LevelReading`] says;
//! - force on a solid (N): the reaction of the pairwise pressure forces between fluid particles
//!   i and the solid's wall particles d,
//!   F = sum_i sum_d m_i m_d (p_i/rho_i^2 + p_d/rho_d^2) grad_i W_id
//!   (minus the force the wall exerts on the fluid in the momentum equation; viscous forces
//!   are not included);
//! - loads on many solids at once ([`body_loads`]): the same force for every body plus the largest
//!   pressure of its wet wall particles (walls with a fluid neighbour), in one pass;
//! - fluid velocity (m/s) at a point: Shepard interpolation over the fluid particles,
//!   u(x) = sum_fluid V_j W u_j / sum_fluid V_j W; 0 where the point is dry (as for pressure).

use crate::kernel::Kernel;
use crate::neighbours::{CellGrid, NeighbourList};
use crate::particles::{Kind, Particles};
use crate::Vec3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Shepard sums at x over the particles with `keep(j)`: [sum_all V W, sum_fluid V W,
/// sum_all V W p]. On a rank of several, `keep` is its owned rows, and the ranks' sums added
/// are the sums over all particles (tsph-run probes.rs).
pub fn pressure_sums(
    parts: &Particles,
    grid: &CellGrid,
    kernel: &Kernel,
    x: Vec3,
    keep: &dyn Fn(usize) -> bool,
) -> [f64; 3] {
    let r2 = kernel.support() * kernel.support();
    let (mut all, mut fluid, mut p) = (0.0, 0.0, 0.0);
    grid.for_candidates_near(x, |j| {
        let d2 = (x - parts.pos[j]).length_squared();
        if d2 < r2 && keep(j) {
            let vw = parts.mass[j] / parts.rho[j] * kernel.w(d2.sqrt());
            all += vw;
            p += vw * parts.p[j];
            if parts.kind[j] == Kind::Fluid {
                fluid += vw;
            }
        }
    });
    [all, fluid, p]
}

/// Fluid share of the Shepard sum below which a pressure point is dry.
pub const DRY_FRACTION: f64 = 0.1;

/// Pressure at x (Pa); 0 where dry.
pub fn pressure_at(parts: &Particles, grid: &CellGrid, kernel: &Kernel, x: Vec3) -> f64 {
    pressure_of_sums(pressure_sums(parts, grid, kernel, x, &|_| true))
}

/// The pressure (Pa) of the Shepard sums of [`pressure_sums`]; 0 where dry.
pub fn pressure_of_sums([all, fluid, p]: [f64; 3]) -> f64 {
    if all <= 0.0 || fluid < DRY_FRACTION * all {
        0.0
    } else {
        p / all
    }
}

/// How a level probe turns the colour profile c(z) of its line into one level (case-file name
/// in snake_case). For a single water column standing on the line's bottom all three agree.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum LevelReading {
    /// The top of the first wet stretch (c >= 1/2) met scanning up from the bottom: the rule of
    /// DualSPHysics' free-surface gauge (GaugeSwl, "change of fluid to empty" along the line).
    /// A jet or spray above the standing water does not count; over a dry bottom the first
    /// water above it does.
    #[default]
    Column,
    /// The bottom plus the total wetted length of the line (the length where c >= 1/2): what a
    /// resistance or capacitance wire gauge measures, and the depth h = int alpha dz of a
    /// depth-averaged model. A jet above the water adds its thickness, not its height.
    Wetted,
    /// The highest crossing (scanning down from the top): spray and jets above the water count.
    Highest,
}

/// sum_fluid m_j W(x - x_j) over the fluid particles with `keep(j)`: the fluid colour at x
/// with nominal volumes times rho0.
fn colour_sum(
    parts: &Particles,
    grid: &CellGrid,
    kernel: &Kernel,
    x: Vec3,
    keep: &dyn Fn(usize) -> bool,
) -> f64 {
    let r2 = kernel.support() * kernel.support();
    let mut c = 0.0;
    grid.for_candidates_near(x, |j| {
        let d2 = (x - parts.pos[j]).length_squared();
        if d2 < r2 && parts.kind[j] == Kind::Fluid && keep(j) {
            c += parts.mass[j] * kernel.w(d2.sqrt());
        }
    });
    c
}

/// A level probe: the vertical line from `bottom` up to z = `top`, sampled every `dz` (m).
#[derive(Clone, Copy, Debug)]
pub struct LevelLine {
    pub bottom: Vec3,
    pub top: f64,
    pub dz: f64,
    pub reading: LevelReading,
}

/// Water level (m, an elevation z) on `line`, from the colour samples c_k at z_k = z0 + k step
/// (k = 0..=n, n = ceil((top - z0) / dz)); crossings of c = 1/2 are interpolated linearly between
/// samples. A dry line reads z0. Water thinner than about h may not reach c = 1/2 and reads dry.
pub fn water_level(
    parts: &Particles,
    grid: &CellGrid,
    kernel: &Kernel,
    rho0: f64,
    line: &LevelLine,
) -> f64 {
    level_of_sums(
        line,
        rho0,
        &colour_sums(parts, grid, kernel, line, &|_| true),
    )
}

/// The sample points k = 0..=n of `line` ([`water_level`]): (n, step).
fn samples(line: &LevelLine) -> (usize, f64) {
    let n = ((line.top - line.bottom.z) / line.dz).ceil().max(1.0) as usize;
    (n, (line.top - line.bottom.z) / n as f64)
}

/// The colour sums (sum_fluid m_j W, over the particles with `keep(j)`) at the samples of
/// `line` ([`water_level`]); the ranks' sums added are those of all particles.
pub fn colour_sums(
    parts: &Particles,
    grid: &CellGrid,
    kernel: &Kernel,
    line: &LevelLine,
    keep: &dyn Fn(usize) -> bool,
) -> Vec<f64> {
    line_points(line)
        .into_iter()
        .map(|x| colour_sum(parts, grid, kernel, x, keep))
        .collect()
}

/// The sample points of `line` ([`water_level`]), from the bottom up.
pub fn line_points(line: &LevelLine) -> Vec<Vec3> {
    let (n, step) = samples(line);
    (0..=n)
        .map(|k| {
            Vec3::new(
                line.bottom.x,
                line.bottom.y,
                line.bottom.z + k as f64 * step,
            )
        })
        .collect()
}

/// The number of colour sums of `line` ([`colour_sums`]).
pub fn colour_sums_len(line: &LevelLine) -> usize {
    samples(line).0 + 1
}

/// The level (m) of `line` from its colour sums ([`colour_sums`]).
pub fn level_of_sums(line: &LevelLine, rho0: f64, sums: &[f64]) -> f64 {
    let (_, step) = samples(line);
    let c: Vec<f64> = sums.iter().map(|s| s / rho0).collect();
    level_of_profile(&c, line.bottom.z, step, line.reading)
}

/// The level of a colour profile `c` sampled at z0 + k step ([`water_level`]).
fn level_of_profile(c: &[f64], z0: f64, step: f64, reading: LevelReading) -> f64 {
    const WET: f64 = 0.5;
    let z = |k: usize| z0 + k as f64 * step;
    // Where c crosses 1/2 between samples k and k + 1 (one of them wet, the other dry).
    let crossing = |k: usize| z(k) + step * (c[k] - WET) / (c[k] - c[k + 1]);
    let wet = |k: usize| c[k] >= WET;
    let last = c.len() - 1;
    match reading {
        LevelReading::Column => {
            let Some(first) = (0..=last).find(|&k| wet(k)) else {
                return z0;
            };
            match (first..last).find(|&k| !wet(k + 1)) {
                Some(k) => crossing(k),
                None => z(last),
            }
        }
        LevelReading::Highest => match (0..=last).rev().find(|&k| wet(k)) {
            None => z0,
            Some(k) if k == last => z(last),
            Some(k) => crossing(k),
        },
        LevelReading::Wetted => {
            let mut len = 0.0;
            for k in 0..last {
                len += match (wet(k), wet(k + 1)) {
                    (true, true) => step,
                    (false, false) => 0.0,
                    // The wet part of the interval: from the crossing to the wet end.
                    (true, false) => crossing(k) - z(k),
                    (false, true) => z(k + 1) - crossing(k),
                };
            }
            z0 + len
        }
    }
}

/// Pressure force (N) of the fluid on the wall particles of `body`.
pub fn body_force(parts: &Particles, fluid_nl: &NeighbourList, kernel: &Kernel, body: i32) -> Vec3 {
    body_force_of(parts, fluid_nl, kernel, body, &|_| true)
}

/// [`body_force`] of the fluid particles i with `keep(i)` (on a rank of several its owned
/// rows: the ranks' forces added are the whole force).
pub fn body_force_of(
    parts: &Particles,
    fluid_nl: &NeighbourList,
    kernel: &Kernel,
    body: i32,
    keep: &dyn Fn(usize) -> bool,
) -> Vec3 {
    let mut f = Vec3::ZERO;
    for i in 0..parts.len() {
        if parts.kind[i] != Kind::Fluid || !keep(i) {
            continue;
        }
        let ai = parts.p[i] / (parts.rho[i] * parts.rho[i]);
        for &d in fluid_nl.of(i) {
            let d = d as usize;
            if parts.kind[d] == Kind::Wall && parts.body[d] == body {
                let ad = parts.p[d] / (parts.rho[d] * parts.rho[d]);
                f += kernel.grad_w(parts.pos[i] - parts.pos[d])
                    * (parts.mass[i] * parts.mass[d] * (ai + ad));
            }
        }
    }
    f
}

/// Fluid velocity at x (m/s), Shepard-normalised over the fluid particles; zero where dry (the
/// fluid share of the Shepard sum over all particles is below [`DRY_FRACTION`]).
pub fn velocity_at(parts: &Particles, grid: &CellGrid, kernel: &Kernel, x: Vec3) -> Vec3 {
    velocity_of_sums(velocity_sums(parts, grid, kernel, x, &|_| true))
}

/// Shepard sums at x over the particles with `keep(j)`: [sum_all V W, sum_fluid V W,
/// sum_fluid V W u (3)].
pub fn velocity_sums(
    parts: &Particles,
    grid: &CellGrid,
    kernel: &Kernel,
    x: Vec3,
    keep: &dyn Fn(usize) -> bool,
) -> [f64; 5] {
    let r2 = kernel.support() * kernel.support();
    let (mut all, mut fluid, mut u) = (0.0, 0.0, Vec3::ZERO);
    grid.for_candidates_near(x, |j| {
        let d2 = (x - parts.pos[j]).length_squared();
        if d2 < r2 && keep(j) {
            let vw = parts.mass[j] / parts.rho[j] * kernel.w(d2.sqrt());
            all += vw;
            if parts.kind[j] == Kind::Fluid {
                fluid += vw;
                u += parts.vel[j] * vw;
            }
        }
    });
    [all, fluid, u.x, u.y, u.z]
}

/// The velocity (m/s) of the sums of [`velocity_sums`]; zero where dry.
pub fn velocity_of_sums([all, fluid, ux, uy, uz]: [f64; 5]) -> Vec3 {
    if all <= 0.0 || fluid < DRY_FRACTION * all {
        Vec3::ZERO
    } else {
        Vec3::new(ux, uy, uz) / fluid
    }
}

/// The load on one body this step (see [`body_loads`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyLoad {
    /// Pressure force of the fluid on the body's wall particles (N), as [`body_force`].
    pub force: Vec3,
    /// Largest pressure (Pa) of the body's wall particles that have a fluid neighbour; None
    /// when the body is dry.
    pub max_wall_pressure: Option<f64>,
}

/// Fluid particles per chunk of [`body_loads`]: fixed, so the sums do not depend on the thread
/// count.
const LOAD_CHUNK: usize = 2048;

/// Loads on `n_slots` bodies in one pass over the fluid neighbour lists: wall particle d of body
/// b counts for slot `slot[b]` (bodies with no slot, or slot -1, are skipped). The force is
/// F = sum_i sum_d m_i m_d (p_i/rho_i^2 + p_d/rho_d^2) grad_i W_id as in [`body_force`]; the
/// particles are split into fixed chunks whose partial sums are added in chunk order, so the
/// result is deterministic. Only fluid rows i with `keep(i)` count (a rank's owned rows: every
/// fluid-wall pair is then counted on exactly one rank).
pub fn body_loads(
    parts: &Particles,
    fluid_nl: &NeighbourList,
    kernel: &Kernel,
    slot: &[i32],
    n_slots: usize,
    keep: impl Fn(usize) -> bool + Sync,
) -> Vec<BodyLoad> {
    use rayon::prelude::*;
    use std::collections::BTreeMap;
    let slot_of = |d: usize| -> Option<usize> {
        let b = parts.body[d];
        if b < 0 {
            return None;
        }
        slot.get(b as usize)
            .copied()
            .filter(|&s| s >= 0)
            .map(|s| s as usize)
    };
    let n = parts.len();
    let partial: Vec<BTreeMap<usize, BodyLoad>> = (0..n.div_ceil(LOAD_CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut m: BTreeMap<usize, BodyLoad> = BTreeMap::new();
            for i in c * LOAD_CHUNK..((c + 1) * LOAD_CHUNK).min(n) {
                if parts.kind[i] != Kind::Fluid || !keep(i) {
                    continue;
                }
                let ai = parts.p[i] / (parts.rho[i] * parts.rho[i]);
                for &d in fluid_nl.of(i) {
                    let d = d as usize;
                    if parts.kind[d] != Kind::Wall {
                        continue;
                    }
                    let Some(s) = slot_of(d) else { continue };
                    let ad = parts.p[d] / (parts.rho[d] * parts.rho[d]);
                    let e = m.entry(s).or_default();
                    e.force += kernel.grad_w(parts.pos[i] - parts.pos[d])
                        * (parts.mass[i] * parts.mass[d] * (ai + ad));
                    let pd = parts.p[d];
                    e.max_wall_pressure = Some(e.max_wall_pressure.map_or(pd, |q| q.max(pd)));
                }
            }
            m
        })
        .collect();
    let mut out = vec![BodyLoad::default(); n_slots];
    for m in partial {
        for (s, l) in m {
            if s < n_slots {
                out[s].force += l.force;
                if let Some(p) = l.max_wall_pressure {
                    out[s].max_wall_pressure =
                        Some(out[s].max_wall_pressure.map_or(p, |q| q.max(p)));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dim::Dim;
    use crate::kernel::KernelKind;

    const DX: f64 = 0.02;
    const RHO0: f64 = 1000.0;

    /// 2D particles on the lattice (i + 1/2, k + 1/2) dx for i < 40 and the rows k0 <= k < k1 of
    /// `rows` = [(k0, k1), ...], sorted by cell, with their grid and kernel (h = 1.3 dx).
    fn lattice(rows: &[(usize, usize)]) -> (Particles, CellGrid, Kernel) {
        let kernel = Kernel::new(KernelKind::CubicSpline, 1.3 * DX, Dim::Two);
        let mut p = Particles::default();
        for &(k0, k1) in rows {
            for k in k0..k1 {
                for i in 0..40 {
                    let x = Vec3::new((i as f64 + 0.5) * DX, 0.0, (k as f64 + 0.5) * DX);
                    p.push_fluid(x, Vec3::ZERO, RHO0, RHO0 * DX * DX);
                }
            }
        }
        let perm = CellGrid::sort_order(&p.pos, kernel.support(), Dim::Two);
        p.permute(&perm);
        let grid = CellGrid::build(&p.pos, kernel.support(), Dim::Two);
        (p, grid, kernel)
    }

    fn read(rows: &[(usize, usize)], reading: LevelReading) -> f64 {
        let (p, grid, kernel) = lattice(rows);
        let line = LevelLine {
            bottom: Vec3::new(20.0 * DX, 0.0, 0.0),
            top: 50.0 * DX,
            dz: 0.25 * DX,
            reading,
        };
        water_level(&p, &grid, &kernel, RHO0, &line)
    }

    #[test]
    fn a_standing_column_reads_its_depth_in_every_reading() {
        // 20 rows: the water's surface is at z = 20 dx (the particles' volumes end there).
        for reading in [
            LevelReading::Column,
            LevelReading::Wetted,
            LevelReading::Highest,
        ] {
            let z = read(&[(0, 20)], reading);
            assert!(
                (z - 20.0 * DX).abs() < 0.1 * DX,
                "{reading:?}: {} dx",
                z / DX
            );
        }
    }

    #[test]
    fn a_sheet_above_the_water_counts_only_where_the_reading_says() {
        // 20 rows of water, a gap of 10 dx, a sheet of 4 rows (z = 30..34 dx).
        let rows = [(0, 20), (30, 34)];
        let column = read(&rows, LevelReading::Column) / DX;
        let wetted = read(&rows, LevelReading::Wetted) / DX;
        let highest = read(&rows, LevelReading::Highest) / DX;
        assert!((column - 20.0).abs() < 0.1, "column {column} dx");
        assert!((highest - 34.0).abs() < 0.2, "highest {highest} dx");
        assert!((wetted - 24.0).abs() < 0.3, "wetted {wetted} dx");
        // Over a dry bottom the first water met is the sheet (the GaugeSwl rule).
        let sheet_only = read(&[(30, 34)], LevelReading::Column) / DX;
        assert!(
            (sheet_only - 34.0).abs() < 0.2,
            "sheet only {sheet_only} dx"
        );
        assert_eq!(read(&[], LevelReading::Column), 0.0);
    }

    #[test]
    fn profiles_are_read_with_interpolated_crossings() {
        // Wet 0-2 (crossing at 2.5 between 1.0 and 0.0), dry, wet at 5-6 (crossings 4.5, 6.5).
        let c = [1.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0];
        let at = |r| level_of_profile(&c, 10.0, 1.0, r);
        assert_eq!(at(LevelReading::Column), 12.5);
        assert_eq!(at(LevelReading::Highest), 16.5);
        assert_eq!(at(LevelReading::Wetted), 10.0 + 2.5 + 2.0);
        // Wet up to the top sample: the line's top.
        let full = [1.0, 1.0];
        for r in [
            LevelReading::Column,
            LevelReading::Wetted,
            LevelReading::Highest,
        ] {
            assert_eq!(level_of_profile(&full, 0.0, 1.0, r), 1.0);
        }
    }
}
