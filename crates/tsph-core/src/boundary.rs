//! Virtual-marker wall boundary (Asai et al. 2013, Trans. JSCES 20130011), in the fixed-ghost
//! (mirror) form of method.md:
//!
//! 1. each active wall particle d (within the kernel support of some fluid particle) has a
//!    virtual marker mirrored into the fluid across its nearest wall-surface point x_w:
//!    x_v = 2 x_w - x_d;
//! 2. marker values are Shepard-normalised SPH sums over fluid particles j with the weights
//!    w_dj = V_j W(x_v - x_j) / S_f, S_f = sum_k V_k W(x_v - x_k):
//!    - velocity: u_v = sum_j w_dj u_j;
//!    - pressure, with each neighbour's pressure carried hydrostatically to the marker
//!      (Adami, Hu & Adams 2012, J. Comput. Phys. 231, eq. 27, with the wall acceleration 0):
//!      p_v = sum_j w_dj (p_j + rho0 g . (x_v - x_j)).
//!      The plain Shepard value sum_j w_dj p_j is the pressure at the weighted centroid of the
//!      neighbours, not at x_v; over a support cut by the floor that is off by about
//!      grad p . (x_centroid - x_v) (~ -0.7 rho0 g dx), and at the free surface it cannot go
//!      below 0 where the hydrostatic line does. Both put the still-water equilibrium off the
//!      lattice (docs/validation/still-water.md); with the shift the wall pressures of still
//!      water are the hydrostatic line itself (unit test below).
//!      The shift along the wall (the part of g tangential to it) is the pressure gradient of
//!      water standing around the marker; it is applied only where the marker reaches the bulk
//!      of the water ([`BULK_SHARE`]). Water one or two particles thick (a drop, a film, a
//!      splash sheet) has no such gradient, and with the shift its wall pressures would grow
//!      hydrostatically along the wall and hold it up against gravity: a lone particle on a
//!      slope did not slide, a drop beside a wall fell at 0.86 g (tests/lone_water.rs). The
//!      normal part, the Neumann condition's, stays everywhere;
//! 3. velocity: no-slip u_d = 2 u_w - u_v; slip: u_d = u_v - 2 ((u_v - u_w) . n) n;
//! 4. pressure (non-homogeneous Neumann dp/dn = rho (g - a_w) . n):
//!    p_d = p_v + rho0 (g - a_w) . (x_d - x_v) (x_d - x_v is along n).
//!
//! "Fluid" above means every moving particle ([`Kind::moves`]): water and inflow buffer
//! particles (an inlet's buffer stands on walls too).
//!
//! Walls are fixed here (u_w = a_w = 0) unless their body moves (moving_walls.rs: u_w enters
//! the mirrored velocity, a_w is carried by it). At corners of step-shaped walls the nearest surface
//! point is an edge or a vertex, and the mirror through it puts the marker on the diagonal into
//! the fluid ("mirror about the nearest surface point" rule). In the PPE the wall pressures are
//! unknowns coupled to the fluid through the weights w_dj (see `ppe.rs`).

use crate::kernel::Kernel;
use crate::moving_walls::WallMotion;
use crate::neighbours::{CellGrid, NeighbourList};
use crate::params::WallVelocity;
use crate::particles::{Kind, Particles};
use crate::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

/// A marker whose Shepard denominator sum_k V_k W is below this is dry: p_d = 0, u_d = 0.
pub const DRY_SHEPARD: f64 = 0.05;

/// Marker rows for every particle (empty rows for fluid and inactive walls). The marker
/// position x_v = 2 x_w - x_d is recomputed where needed (not stored); velocity and pressure
/// use the same Shepard weights.
#[derive(Clone, Debug, Default)]
pub struct Markers {
    /// Fluid neighbours of each marker (CSR rows indexed by particle).
    pub nl: NeighbourList,
    /// Shepard weights w_dj aligned with `nl.idx` (all 0 in a dry row), computed in f64 and
    /// stored in single precision (relative rounding 6e-8, far below the PPE tolerance; 14 B
    /// per particle less at 1M, docs/performance.md).
    pub w: Vec<f32>,
    /// Per wall row: its marker reaches the bulk of the water (some fluid neighbour j of the
    /// marker has a fluid kernel sum sum_k V_k W_jk of at least [`BULK_SHARE`]); only then
    /// does the marker pressure carry gravity along the wall ([`Markers::pressure_offset`]).
    pub bulk: Vec<bool>,
}

/// Fluid kernel sum sum_k V_k W_jk (fluid neighbours and j itself, walls not counted) at which
/// a fluid particle is in the bulk of the water: 1 inside, about 0.76 next to a wall or in the
/// top row of the water, 0.56 in a blob of 2 x 2 particles, 0.96 at the centre of a 3 x 3 blob
/// (cubic spline, h = 1.3 dx, 2D lattice). Water one or two particles thick (a drop, a film, a
/// splash sheet) has none. The volumes are the nominal V_k = m_k / rho0, so that the sum counts
/// the water around j: with the summation density (0.57-0.80 rho0 in a 2 x 2 blob beside a
/// wall) the blob's sums reached about 0.81, a slight squeeze of the blob crossed the
/// threshold, and then its wall pressures held it up (at dt = 5 ms the blob of
/// tests/lone_water.rs fell at 0.85 g).
pub const BULK_SHARE: f64 = 0.9;

/// Marker position x_v = 2 x_w - x_d of wall particle d.
#[inline]
pub fn marker_position(parts: &Particles, d: usize) -> Vec3 {
    2.0 * parts.wall_point[d] - parts.pos[d]
}

/// [`Markers::bulk`] of every row of the marker lists `nl` (weights `w`): the fluid kernel sum
/// of each fluid particle that some marker reads, then whether a wet marker reads one with at
/// least [`BULK_SHARE`].
///
/// `share` is called on the per-particle flags "fluid kernel sum >= BULK_SHARE" before the
/// rows read them: on a rank of several it takes the halo copies' flags from their owners
/// (ranks.rs; a copy's own sum misses neighbours beyond the halo).
fn bulk_rows(
    parts: &Particles,
    fluid_nl: &NeighbourList,
    kernel: &Kernel,
    nl: &NeighbourList,
    w: &[f32],
    rho0: f64,
    share: impl FnOnce(&mut [bool]),
) -> Vec<bool> {
    let n = parts.len();
    let read: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
    nl.idx
        .par_iter()
        .for_each(|&j| read[j as usize].store(true, Ordering::Relaxed));
    let mut in_bulk: Vec<bool> = (0..n)
        .into_par_iter()
        .with_min_len(1024)
        .map(|j| {
            if !read[j].load(Ordering::Relaxed) {
                return false;
            }
            let xj = parts.pos[j];
            let mut s = parts.mass[j] / rho0 * kernel.w(0.0);
            for &k in fluid_nl.of(j) {
                let k = k as usize;
                if parts.kind[k].moves() {
                    s += parts.mass[k] / rho0 * kernel.w((xj - parts.pos[k]).length());
                }
            }
            s >= BULK_SHARE
        })
        .collect();
    share(&mut in_bulk);
    (0..n)
        .into_par_iter()
        .with_min_len(1024)
        .map(|d| (nl.off[d]..nl.off[d + 1]).any(|k| w[k] != 0.0 && in_bulk[nl.idx[k] as usize]))
        .collect()
}

impl Markers {
    /// Markers of the wall particles that appear in some fluid neighbour list.
    pub fn build(
        parts: &Particles,
        grid: &CellGrid,
        fluid_nl: &NeighbourList,
        kernel: &Kernel,
        rho0: f64,
    ) -> Markers {
        let all = std::iter::once(0..parts.len()).collect::<Vec<_>>();
        Self::build_in(parts, grid, fluid_nl, kernel, rho0, &all)
    }

    /// [`Self::build`] looking for wall neighbours only in the fluid rows of `rows`
    /// (increasing, disjoint ranges that hold every row with a wall neighbour, e.g.
    /// [`CellGrid::ranges_near`] of the wall particles): the same markers without a scan of
    /// all the lists.
    pub fn build_in(
        parts: &Particles,
        grid: &CellGrid,
        fluid_nl: &NeighbourList,
        kernel: &Kernel,
        rho0: f64,
        rows: &[std::ops::Range<usize>],
    ) -> Markers {
        Self::build_in_with(parts, grid, fluid_nl, kernel, rho0, rows, |_| {})
    }

    /// [`Self::build_in`] with `share` called on the bulk flags of the marker neighbours
    /// before the wall rows read them ([`bulk_rows`]; a halo refresh on a rank of several).
    pub fn build_in_with(
        parts: &Particles,
        grid: &CellGrid,
        fluid_nl: &NeighbourList,
        kernel: &Kernel,
        rho0: f64,
        rows: &[std::ops::Range<usize>],
        share: impl FnOnce(&mut [bool]),
    ) -> Markers {
        let n = parts.len();
        // Active walls. Setting a flag does not depend on the order, so the fluid rows mark
        // their wall neighbours in parallel.
        let active: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
        rows.par_iter()
            .flat_map_iter(|r| r.clone())
            .filter(|&i| parts.kind[i].moves())
            .for_each(|i| {
                for &j in fluid_nl.of(i) {
                    if parts.kind[j as usize] == Kind::Wall {
                        active[j as usize].store(true, Ordering::Relaxed);
                    }
                }
            });
        let support2 = kernel.support() * kernel.support();
        let mut nl = NeighbourList::default();
        // One scan of the marker's candidate cells gives the fluid neighbours with their raw
        // weights V_j W(x_v - x_j); they are then divided by their sum S_f.
        let w = nl.build_rows(n, |d, idx, w: &mut Vec<f64>| {
            if !active[d].load(Ordering::Relaxed) {
                return;
            }
            let x = marker_position(parts, d);
            let start = w.len();
            grid.for_cells_near(x, support2, |range| {
                for j in range {
                    // The kind first: most candidates beside a wall are walls, and the kind
                    // array is an eighth of the positions' bytes.
                    if !parts.kind[j].moves() {
                        continue;
                    }
                    let d2 = (x - parts.pos[j]).length_squared();
                    if d2 < support2 {
                        idx.push(j as u32);
                        w.push(parts.mass[j] / parts.rho[j] * kernel.w(d2.sqrt()));
                    }
                }
            });
            let raw = &mut w[start..];
            let s_f: f64 = raw.iter().sum();
            if s_f < DRY_SHEPARD {
                raw.fill(0.0);
                return;
            }
            raw.iter_mut().for_each(|v| *v /= s_f);
        });
        let w: Vec<f32> = w.into_par_iter().map(|v| v as f32).collect();
        let bulk = bulk_rows(parts, fluid_nl, kernel, &nl, &w, rho0, share);
        Markers { nl, w, bulk }
    }

    /// Marker velocity u_v = sum_j w_dj u_j of wall row d (0 for a dry marker).
    #[inline]
    pub fn marker_velocity(&self, d: usize, u: &[Vec3]) -> Vec3 {
        let mut s = Vec3::ZERO;
        for k in self.nl.off[d]..self.nl.off[d + 1] {
            s += u[self.nl.idx[k] as usize] * self.w[k] as f64;
        }
        s
    }

    /// Whether wall row d has a wet marker.
    pub fn is_wet(&self, d: usize) -> bool {
        let (a, b) = (self.nl.off[d], self.nl.off[d + 1]);
        (a..b).any(|k| self.w[k] != 0.0)
    }

    /// Wall velocities from the fluid velocities `u` (fluid rows of `u` are left as they are).
    /// `shared` is a part of the fluid velocity that the walls take over instead of reflecting
    /// (step.rs: dt g in u*, held by the wall pressure condition): with u_v the marker value,
    /// u_d = mirror(u_v - shared) + shared (a dry marker: u_d = shared). A wall of a moving body
    /// (`motion`, velocity u_w over the step, moving_walls.rs) mirrors the velocity relative to
    /// it: u_d = mirror(u_v - shared - u_w) + u_w + shared, i.e. no-slip 2 u_w - u_v and slip
    /// u_v - 2 ((u_v - u_w) . n) n for the part not shared (a dry marker: u_w + shared).
    pub fn mirror_velocity(
        &self,
        parts: &Particles,
        mode: WallVelocity,
        u: &mut [Vec3],
        shared: Vec3,
        motion: &WallMotion,
    ) {
        let mirror = |v: Vec3, n: Vec3| match mode {
            WallVelocity::NoSlip => -v,
            WallVelocity::Slip => v - 2.0 * v.dot(n) * n,
        };
        let wall: Vec<(usize, Vec3)> = (0..parts.len())
            .into_par_iter()
            .filter(|&d| parts.kind[d] == Kind::Wall)
            .map(|d| {
                let wet = self.is_wet(d);
                let n = parts.normal[d];
                if let Some(uw) = motion.velocity(parts.body[d]) {
                    let rel = if wet {
                        self.marker_velocity(d, u) - shared - uw
                    } else {
                        Vec3::ZERO
                    };
                    return (d, mirror(rel, n) + uw + shared);
                }
                let uv = if wet {
                    self.marker_velocity(d, u) - shared
                } else {
                    Vec3::ZERO
                };
                (d, mirror(uv, n) + shared)
            })
            .collect();
        for (d, ud) in wall {
            u[d] = ud;
        }
    }

    /// The known part of wall row d's pressure, p_d - sum_j w_dj p_j: the hydrostatic shift of
    /// the marker value plus the Neumann step from the marker to the wall particle (a_w = 0:
    /// fixed walls). With g = g_n n + g_t (normal and tangential to the wall at d) and
    /// x_d - x_v along n,
    /// rho0 g . (sum_j w_dj (x_v - x_j)) + rho0 g . (x_d - x_v)
    ///   = rho0 [g_n n . sum_j w_dj (x_d - x_j) + g_t . sum_j w_dj (x_d - x_j)]
    /// (the weights of a wet marker sum to 1), the tangential term only where the marker reaches
    /// the bulk ([`Markers::bulk`], module doc); 0 for a dry marker.
    pub fn pressure_offset(&self, parts: &Particles, d: usize, rho0: f64, gravity: Vec3) -> f64 {
        if !self.is_wet(d) {
            return 0.0;
        }
        let n = parts.normal[d];
        let g_n = gravity.dot(n);
        let g_t = gravity - g_n * n;
        let x_d = parts.pos[d];
        // Sums of w_dj (x_d - x_j), not x_d - sum w_dj x_j: the weights are single precision
        // and do not sum to 1 exactly, and the offset must not depend on where the origin is.
        let (mut normal, mut tangential) = (0.0, 0.0);
        for k in self.nl.off[d]..self.nl.off[d + 1] {
            let w = self.w[k] as f64;
            let r = x_d - parts.pos[self.nl.idx[k] as usize];
            normal += w * n.dot(r);
            tangential += w * g_t.dot(r);
        }
        rho0 * (g_n * normal + if self.bulk[d] { tangential } else { 0.0 })
    }

    pub fn bytes(&self) -> usize {
        self.nl.bytes() + self.w.capacity() * 4 + self.bulk.capacity()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dim::Dim;
    use crate::kernel::KernelKind;

    /// A 2D tank (x-z plane): water 0 < x < 1, 0 < z < 0.5 on a lattice of spacing 0.05, three
    /// layers of wall particles below the floor and beside it up to z = 0.8.
    fn tank() -> (Particles, NeighbourList, CellGrid, Kernel) {
        let (dx, rho0) = (0.05, 1000.0);
        let kernel = Kernel::new(KernelKind::CubicSpline, 1.3 * dx, Dim::Two);
        let mut p = Particles::default();
        let (nx, nz, nwall, ntop) = (20i32, 10i32, 3i32, 16i32);
        for k in -nwall..ntop {
            for i in -nwall..nx + nwall {
                let x = Vec3::new((i as f64 + 0.5) * dx, 0.0, (k as f64 + 0.5) * dx);
                if (0..nx).contains(&i) && (0..nz).contains(&k) {
                    p.push_fluid(x, Vec3::ZERO, rho0, rho0 * dx * dx);
                } else if k < 0 || i < 0 || i >= nx {
                    let w = Vec3::new(x.x.clamp(0.0, nx as f64 * dx), 0.0, x.z.max(0.0));
                    p.push_wall(x, w, (w - x).normalize(), 0, rho0, rho0 * dx * dx);
                }
            }
        }
        let perm = CellGrid::sort_order(&p.pos, kernel.support(), Dim::Two);
        p.permute(&perm);
        let grid = CellGrid::build(&p.pos, kernel.support(), Dim::Two);
        let kind = p.kind.clone();
        let nl = NeighbourList::build(&grid, &p.pos, kernel.support(), |i| kind[i].moves());
        (p, nl, grid, kernel)
    }

    #[test]
    fn markers_from_the_rows_near_walls_are_the_markers_from_all_rows() {
        let (p, nl, grid, kernel) = tank();
        let rows = grid.ranges_near(|j| p.kind[j] == Kind::Wall);
        assert!(rows.iter().map(|r| r.len()).sum::<usize>() < p.len());
        let all = Markers::build(&p, &grid, &nl, &kernel, 1000.0);
        let near = Markers::build_in(&p, &grid, &nl, &kernel, 1000.0, &rows);
        assert_eq!((&all.nl.off, &all.nl.idx), (&near.nl.off, &near.nl.idx));
        assert_eq!(all.w, near.w);
        let wet = (0..p.len()).filter(|&d| all.is_wet(d)).count();
        assert!(wet > 50, "{wet} wet walls");
    }

    /// [`tank`] with the hydrostatic fluid pressure rho0 g (H - z), H = 0.5 (also for the top
    /// row, so the line is exactly linear); the last value is rho0 g.
    fn hydrostatic_tank() -> (Particles, NeighbourList, CellGrid, Kernel, f64) {
        let (mut p, nl, grid, kernel) = tank();
        let rho_g = 1000.0 * 9.81;
        for i in 0..p.len() {
            if p.kind[i] == Kind::Fluid {
                p.p[i] = rho_g * (0.5 - p.pos[i].z);
            }
        }
        (p, nl, grid, kernel, rho_g)
    }

    #[test]
    fn wet_wall_pressures_of_still_water_lie_on_the_hydrostatic_line() {
        let (p, nl, grid, kernel, rho_g) = hydrostatic_tank();
        let m = Markers::build(&p, &grid, &nl, &kernel, 1000.0);
        let gravity = Vec3::new(0.0, 0.0, -rho_g / 1000.0);
        let (mut wet, mut worst_plain) = (0, 0.0f64);
        for d in 0..p.len() {
            if p.kind[d] != Kind::Wall || !m.is_wet(d) {
                continue;
            }
            wet += 1;
            let fluid_part: f64 = (m.nl.off[d]..m.nl.off[d + 1])
                .map(|k| m.w[k] as f64 * p.p[m.nl.idx[k] as usize])
                .sum();
            let p_d = fluid_part + m.pressure_offset(&p, d, 1000.0, gravity);
            let exact = rho_g * (0.5 - p.pos[d].z);
            assert!(
                (p_d - exact).abs() < 1e-6 * rho_g, // f32 weights: relative rounding 6e-8 of p <= 8 kPa
                "wall {d} at {:?}: {p_d} vs {exact}",
                p.pos[d]
            );
            // Without the hydrostatic shift (plain Shepard marker value plus the Neumann step):
            let plain = fluid_part + 1000.0 * gravity.dot(p.pos[d] - marker_position(&p, d));
            worst_plain = worst_plain.max((plain - exact).abs());
        }
        assert!(wet > 80, "{wet} wet walls");
        // The shift matters: the plain value is off by a sizeable part of rho0 g dx somewhere
        // (the floor corners and beside the surface).
        assert!(worst_plain > 0.2 * rho_g * 0.05, "{worst_plain}");
    }
}
