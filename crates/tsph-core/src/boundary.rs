//! Virtual-marker wall boundary (Asai et al. 2013, Trans. JSCES 20130011), in the fixed-ghost
//! (mirror) form of method.md:
//!
//! 1. each active wall particle d (within the kernel support of some fluid particle) has a
//!    virtual marker mirrored into the fluid across its nearest wall-surface point x_w:
//!    x_v = 2 x_w - x_d;
//! 2. marker values are normalised SPH sums over fluid particles j,
//!    phi_v = sum_j w_dj phi_j:
//!    - velocity: Shepard weights w_dj = V_j W(x_v - x_j) / S_f, S_f = sum_k V_k W(x_v - x_k);
//!    - pressure: w_dj = V_j W(x_v - x_j) / (S_f + max(0, 1 - S_a)), S_a the same sum over
//!      fluid and wall particles. Where the marker's support is cut by walls only (S_a = 1)
//!      this is the Shepard value; where it is cut by the free surface, the missing part of the
//!      support is air at p = 0, so the marker pressure falls to 0 towards the surface instead of
//!      carrying the deeper pressures up to it (plain Shepard interpolation there pushes surface
//!      particles off the walls);
//! 3. velocity: no-slip u_d = 2 u_w - u_v; slip: u_d = u_v - 2 ((u_v - u_w) . n) n;
//! 4. pressure (non-homogeneous Neumann dp/dn = rho (g - a_w) . n):
//!    p_d = p_v + rho0 (g - a_w) . (x_d - x_v).
//!
//! "Fluid" above means every moving particle ([`Kind::moves`]): water and inflow buffer
//! particles (an inlet's buffer stands on walls too).
//!
//! Walls are fixed here (u_w = a_w = 0). At corners of step-shaped walls the nearest surface
//! point is an edge or a vertex, and the mirror through it puts the marker on the diagonal into
//! the fluid ("mirror about the nearest surface point" rule). In the PPE the wall pressures are
//! unknowns coupled to the fluid through the weights w_dj (see `ppe.rs`).

use crate::kernel::Kernel;
use crate::neighbours::{CellGrid, NeighbourList};
use crate::params::WallVelocity;
use crate::particles::{Kind, Particles};
use crate::Vec3;
use rayon::prelude::*;

/// A marker whose Shepard denominator sum_k V_k W is below this is dry: p_d = 0, u_d = 0.
pub const DRY_SHEPARD: f64 = 0.05;

/// Marker rows for every particle (empty rows for fluid and inactive walls).
#[derive(Clone, Debug, Default)]
pub struct Markers {
    /// Marker position x_v (NaN where inactive).
    pub x_v: Vec<Vec3>,
    /// Fluid neighbours of each marker (CSR rows indexed by particle).
    pub nl: NeighbourList,
    /// Pressure weights w_dj aligned with `nl.idx`.
    pub w: Vec<f64>,
    /// Velocity (Shepard) weights aligned with `nl.idx`.
    pub wu: Vec<f64>,
}

impl Markers {
    /// Markers of the wall particles that appear in some fluid neighbour list.
    pub fn build(
        parts: &Particles,
        grid: &CellGrid,
        fluid_nl: &NeighbourList,
        kernel: &Kernel,
    ) -> Markers {
        let n = parts.len();
        let mut active = vec![false; n];
        for i in 0..n {
            if parts.kind[i].moves() {
                for &j in fluid_nl.of(i) {
                    if parts.kind[j as usize] == Kind::Wall {
                        active[j as usize] = true;
                    }
                }
            }
        }
        let x_v: Vec<Vec3> = (0..n)
            .into_par_iter()
            .map(|d| {
                if active[d] {
                    2.0 * parts.wall_point[d] - parts.pos[d]
                } else {
                    Vec3::NAN
                }
            })
            .collect();
        let nl = NeighbourList::build_for_points(grid, &parts.pos, &x_v, kernel.support(), |j| {
            parts.kind[j].moves()
        });
        let support2 = kernel.support() * kernel.support();
        let vw = |j: usize, x: Vec3| {
            parts.mass[j] / parts.rho[j] * kernel.w((x - parts.pos[j]).length())
        };
        let rows: Vec<(Vec<f64>, Vec<f64>)> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map(|d| {
                let nb = nl.of(d);
                if nb.is_empty() {
                    return (Vec::new(), Vec::new());
                }
                let x = x_v[d];
                let raw: Vec<f64> = nb.iter().map(|&j| vw(j as usize, x)).collect();
                let s_f: f64 = raw.iter().sum();
                if s_f < DRY_SHEPARD {
                    return (vec![0.0; raw.len()], vec![0.0; raw.len()]);
                }
                let mut s_w = 0.0;
                grid.for_candidates_near(x, |j| {
                    if parts.kind[j] == Kind::Wall && (x - parts.pos[j]).length_squared() < support2
                    {
                        s_w += vw(j, x);
                    }
                });
                let air = (1.0 - s_f - s_w).max(0.0);
                let wp = raw.iter().map(|v| v / (s_f + air)).collect();
                let wu = raw.iter().map(|v| v / s_f).collect();
                (wp, wu)
            })
            .collect();
        let mut w = Vec::with_capacity(nl.idx.len());
        let mut wu = Vec::with_capacity(nl.idx.len());
        for (a, b) in rows {
            w.extend(a);
            wu.extend(b);
        }
        Markers { x_v, nl, w, wu }
    }

    /// Marker velocity u_v of wall row d (Shepard weights).
    #[inline]
    pub fn marker_velocity(&self, d: usize, u: &[Vec3]) -> Vec3 {
        let mut s = Vec3::ZERO;
        for k in self.nl.off[d]..self.nl.off[d + 1] {
            s += u[self.nl.idx[k] as usize] * self.wu[k];
        }
        s
    }

    /// Marker pressure p_v of wall row d (pressure weights).
    #[inline]
    pub fn marker_pressure(&self, d: usize, p: &[f64]) -> f64 {
        let mut s = 0.0;
        for k in self.nl.off[d]..self.nl.off[d + 1] {
            s += p[self.nl.idx[k] as usize] * self.w[k];
        }
        s
    }

    /// Whether wall row d has a wet marker.
    pub fn is_wet(&self, d: usize) -> bool {
        let (a, b) = (self.nl.off[d], self.nl.off[d + 1]);
        (a..b).any(|k| self.w[k] != 0.0)
    }

    /// Wall velocities from the fluid velocities `u` (fluid rows of `u` are left as they are).
    pub fn mirror_velocity(&self, parts: &Particles, mode: WallVelocity, u: &mut [Vec3]) {
        let wall: Vec<(usize, Vec3)> = (0..parts.len())
            .into_par_iter()
            .filter(|&d| parts.kind[d] == Kind::Wall)
            .map(|d| {
                let uv = self.marker_velocity(d, u);
                let n = parts.normal[d];
                let ud = match mode {
                    WallVelocity::NoSlip => -uv,
                    WallVelocity::Slip => uv - 2.0 * uv.dot(n) * n,
                };
                (d, ud)
            })
            .collect();
        for (d, ud) in wall {
            u[d] = ud;
        }
    }

    /// Neumann offset rho0 (g - a_w) . (x_d - x_v) of wall row d (a_w = 0: fixed walls).
    pub fn pressure_offset(&self, parts: &Particles, d: usize, rho0: f64, gravity: Vec3) -> f64 {
        if !self.is_wet(d) {
            return 0.0;
        }
        rho0 * gravity.dot(parts.pos[d] - self.x_v[d])
    }

    pub fn bytes(&self) -> usize {
        self.x_v.capacity() * 24 + self.nl.bytes() + (self.w.capacity() + self.wu.capacity()) * 8
    }
}
