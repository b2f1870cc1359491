//! Probes: values sampled from the particles at fixed places, every step.
//!
//! - point pressure (Pa): Shepard-normalised SPH interpolation over fluid and (virtual-marker)
//!   wall particles, p(x) = sum_j V_j W(x - x_j) p_j / sum_j V_j W(x - x_j); a point where the
//!   fluid share of the Shepard sum is below `DRY_FRACTION` is dry and reads 0;
//! - water level (m) on a vertical line from z0 to z1 at (x, y): the highest z where the fluid
//!   colour c = sum_fluid V_j W(x - x_j) crosses 1/2;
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

/// Shepard sums at x: (sum_all V W, sum_fluid V W, sum_all V W p).
fn shepard(parts: &Particles, grid: &CellGrid, kernel: &Kernel, x: Vec3) -> (f64, f64, f64) {
    let r2 = kernel.support() * kernel.support();
    let (mut all, mut fluid, mut p) = (0.0, 0.0, 0.0);
    grid.for_candidates_near(x, |j| {
        let d2 = (x - parts.pos[j]).length_squared();
        if d2 < r2 {
            let vw = parts.mass[j] / parts.rho[j] * kernel.w(d2.sqrt());
            all += vw;
            p += vw * parts.p[j];
            if parts.kind[j] == Kind::Fluid {
                fluid += vw;
            }
        }
    });
    (all, fluid, p)
}

/// Fluid share of the Shepard sum below which a pressure point is dry.
pub const DRY_FRACTION: f64 = 0.1;

/// Pressure at x (Pa); 0 where dry.
pub fn pressure_at(parts: &Particles, grid: &CellGrid, kernel: &Kernel, x: Vec3) -> f64 {
    let (all, fluid, p) = shepard(parts, grid, kernel, x);
    if all <= 0.0 || fluid < DRY_FRACTION * all {
        0.0
    } else {
        p / all
    }
}

/// Water level (m) on the vertical line (x, y, z0..z1), sampled every `dz`: scanning down from
/// the top, the first height where the fluid colour c(z) = sum_fluid V_j W reaches 1/2 (linear
/// interpolation between samples); z0 where it never does. Splashes thinner than the kernel
/// (c < 1/2) do not count; a layer thinner than about h may read as dry.
pub fn water_level(
    parts: &Particles,
    grid: &CellGrid,
    kernel: &Kernel,
    x: Vec3,
    z1: f64,
    dz: f64,
) -> f64 {
    let z0 = x.z;
    let n = ((z1 - z0) / dz).ceil().max(1.0) as usize;
    let step = (z1 - z0) / n as f64;
    let colour = |z: f64| shepard(parts, grid, kernel, Vec3::new(x.x, x.y, z)).1;
    let mut above = colour(z1);
    for k in (0..n).rev() {
        let z = z0 + k as f64 * step;
        let c = colour(z);
        if c >= 0.5 {
            if above >= 0.5 {
                return z + step;
            }
            return z + step * (c - 0.5) / (c - above);
        }
        above = c;
    }
    z0
}

/// Pressure force (N) of the fluid on the wall particles of `body`.
pub fn body_force(parts: &Particles, fluid_nl: &NeighbourList, kernel: &Kernel, body: i32) -> Vec3 {
    let mut f = Vec3::ZERO;
    for i in 0..parts.len() {
        if parts.kind[i] != Kind::Fluid {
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
    let r2 = kernel.support() * kernel.support();
    let (mut all, mut fluid, mut u) = (0.0, 0.0, Vec3::ZERO);
    grid.for_candidates_near(x, |j| {
        let d2 = (x - parts.pos[j]).length_squared();
        if d2 < r2 {
            let vw = parts.mass[j] / parts.rho[j] * kernel.w(d2.sqrt());
            all += vw;
            if parts.kind[j] == Kind::Fluid {
                fluid += vw;
                u += parts.vel[j] * vw;
            }
        }
    });
    if all <= 0.0 || fluid < DRY_FRACTION * all {
        Vec3::ZERO
    } else {
        u / fluid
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
/// result is deterministic.
pub fn body_loads(
    parts: &Particles,
    fluid_nl: &NeighbourList,
    kernel: &Kernel,
    slot: &[i32],
    n_slots: usize,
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
                if parts.kind[i] != Kind::Fluid {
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
