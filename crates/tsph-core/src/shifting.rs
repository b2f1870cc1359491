//! Particle shifting: a small displacement of each fluid particle down the gradient of the
//! particle concentration, so that the particles stay quasi-regular in strongly deforming flows
//! (Xu, Stansby & Laurence 2009; Lind, Xu, Stansby & Rogers 2012, J. Comput. Phys. 231).
//!
//! Fickian form (Lind et al. 2012), with the concentration gradient of the tensile-instability
//! corrected kernel,
//!
//!   grad C_i = sum_j V_j (1 + R (W_ij / W(dx))^4) grad_i W_ij,   R = 0.2,   V_j = m_j / rho_j,
//!
//! over fluid and wall neighbours (so a wall completes the support and pushes nothing), and the
//! displacement
//!
//!   dr_i = -D_i grad C_i,   D_i = A h |u_i| dt   (Skillen et al. 2013, CMAME 265),
//!
//! which vanishes for water at rest, so a tank at rest stays exactly at rest. In the
//! free-surface zone (free-surface particles and their neighbours, `step::surface_zone`) the
//! concentration gradient is dominated by the missing support and the shift would push
//! particles out of the water. Lind et al. (2012, section 3.3) and Khayyer, Gotoh & Shimizu
//! (2017, J. Comput. Phys. 332) keep the part tangential to the surface, -D (I - n n^T) grad C.
//! With n taken from grad C itself that part is zero, so n is the renormalised kernel-sum
//! gradient of Marrone et al. (2010) (`normals::surface_normal`); no shift where it cannot be fitted.
//! Tangential shifting in the zone lowered the transient compression of the closed-tank dam
//! breaks and the SPHERIC impact peaks (docs/architecture.md, "Violent flows"). The
//! displacement is capped at [`MAX_SHIFT`] dx per step. Field values
//! are not corrected by a Taylor step: with the velocity-scaled D the shift is a fraction of
//! the step's own motion (|dr| <= A (h/dx) C |grad C| dx dx, C the Courant number).
//!
//! Inflow buffer particles are not shifted (their positions are prescribed).

use crate::operators::PairContext;
use crate::params::SolverParams;
use crate::particles::{Kind, Particles};
use crate::Vec3;
use rayon::prelude::*;

/// Tensile-instability correction weight R of the concentration gradient (Lind et al. 2012).
pub const TIC_R: f64 = 0.2;

/// Largest shift in one step, in particle spacings.
pub const MAX_SHIFT: f64 = 0.1;

/// `dr` shortened to length `cap` where it is longer.
pub fn capped(dr: Vec3, cap: f64) -> Vec3 {
    let l = dr.length();
    if l > cap {
        dr * (cap / l)
    } else {
        dr
    }
}

/// The concentration gradient of row i (fluid and wall neighbours), with the kernel gradients
/// recovered from the step's Laplacian coefficients `coeffs` (`PairContext::for_volume_grad`:
/// one division per pair instead of evaluating the kernel derivative); `inv_w_dx` = 1 / W(dx).
fn concentration_gradient(ctx: &PairContext, coeffs: &[f32], inv_w_dx: f64, i: usize) -> Vec3 {
    let mut g = Vec3::ZERO;
    ctx.for_volume_grad(i, coeffs, |_, d, r2, v| {
        let q = ctx.kernel.w(r2.sqrt()) * inv_w_dx;
        let q2 = q * q;
        g += d * (v * (1.0 + TIC_R * q2 * q2));
    });
    g
}

/// The shift dr_i of every particle for a step of length `dt` with the velocities `vel` (zero
/// for walls, inflow buffer particles and particles without neighbours), with the coefficient
/// `params.shifting` (A above; 0: none); `zone`: the free-surface zone (`step::surface_zone`),
/// where only the part tangential to the surface is kept (none where the normal cannot be
/// fitted). `ctx` holds the particles at the start of the step and their lists, `coeffs` the
/// step's Laplacian coefficients of those lists (`PairContext::laplacian_coefficients`).
pub fn shifts(
    ctx: &PairContext,
    coeffs: &[f32],
    kinds: &[Kind],
    vel: &[Vec3],
    zone: &[bool],
    params: &SolverParams,
    dt: f64,
) -> Vec<Vec3> {
    assert_eq!(coeffs.len(), ctx.nl.idx.len());
    let (kernel, dx, a) = (ctx.kernel, params.dx, params.shifting);
    let two_d = params.dim == crate::dim::Dim::Two;
    let inv_w_dx = 1.0 / kernel.w(dx);
    let cap = MAX_SHIFT * dx;
    (0..ctx.pos.len())
        .into_par_iter()
        .with_min_len(256)
        .map(|i| {
            if a == 0.0 || kinds[i] != Kind::Fluid || ctx.nl.of(i).is_empty() {
                return Vec3::ZERO;
            }
            let g = concentration_gradient(ctx, coeffs, inv_w_dx, i);
            let d = a * kernel.h() * vel[i].length() * dt;
            let mut dr = -g * d;
            if zone[i] {
                // Tangential part only, with the separate normal estimate.
                match crate::normals::surface_normal(ctx, coeffs, i, two_d) {
                    Some(n) => dr -= n * n.dot(dr),
                    None => return Vec3::ZERO,
                }
            }
            capped(dr, cap)
        })
        .collect()
}

/// [`shifts`] for `parts` with its lists `nl`, the Laplacian coefficients computed here (tests
/// and benchmarks; the step passes its own).
pub fn shifts_of(
    parts: &Particles,
    nl: &crate::neighbours::NeighbourList,
    vel: &[Vec3],
    zone: &[bool],
    params: &SolverParams,
    dt: f64,
) -> Vec<Vec3> {
    let kernel = params.kernel();
    let ctx = PairContext::of(parts, nl, &kernel);
    let coeffs = ctx.laplacian_coefficients();
    shifts(&ctx, &coeffs, &parts.kind, vel, zone, params, dt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dim::Dim;
    use crate::kernel::Kernel;
    use crate::neighbours::{CellGrid, NeighbourList};

    /// A 2D block of fluid on a square lattice (y = 0), top row flagged as free surface,
    /// moving at `u`.
    fn block(n: usize, dx: f64, u: Vec3) -> Particles {
        let mut p = Particles::default();
        for k in 0..n {
            for i in 0..n {
                let x = Vec3::new((i as f64 + 0.5) * dx, 0.0, (k as f64 + 0.5) * dx);
                p.push_fluid(x, u, 1000.0, 1000.0 * dx * dx);
                let last = p.len() - 1;
                p.surface[last] = k == n - 1;
            }
        }
        p
    }

    fn lists(p: &mut Particles, kernel: &Kernel) -> NeighbourList {
        let order = CellGrid::sort_order(&p.pos, kernel.support(), Dim::Two);
        p.permute(&order);
        let grid = CellGrid::build(&p.pos, kernel.support(), Dim::Two);
        NeighbourList::build(&grid, &p.pos, kernel.support(), |_| true)
    }

    /// The shifts of `p` at its own velocities for a step of 1 ms, with its free-surface zone.
    fn shifts_own_velocity(p: &Particles, nl: &NeighbourList, prm: &SolverParams) -> Vec<Vec3> {
        let zone = crate::step::surface_zone(p, nl);
        shifts_of(p, nl, &p.vel, &zone, prm, 1e-3)
    }

    #[test]
    fn a_regular_lattice_is_not_shifted_and_water_at_rest_never() {
        let dx = 0.01;
        let prm = SolverParams::defaults(Dim::Two, dx);
        let kernel = prm.kernel();
        let mut p = block(16, dx, Vec3::new(1.0, 0.0, 0.0));
        let nl = lists(&mut p, &kernel);
        let s = shifts_own_velocity(&p, &nl, &prm);
        // Interior rows (full support): the lattice sums cancel.
        for (i, dr) in s.iter().enumerate() {
            let x = p.pos[i];
            let interior = [x.x, x.z].iter().all(|&c| c > 3.0 * dx && c < 13.0 * dx);
            if interior {
                assert!(dr.length() < 1e-12 * dx, "{i}: {dr}");
            }
        }
        // At rest: no shift anywhere, whatever the arrangement.
        let mut still = block(16, dx, Vec3::ZERO);
        still.pos[40] += Vec3::new(0.3 * dx, 0.0, -0.2 * dx);
        let nl = lists(&mut still, &kernel);
        let s = shifts_own_velocity(&still, &nl, &prm);
        assert!(s.iter().all(|dr| *dr == Vec3::ZERO));
    }

    #[test]
    fn a_displaced_particle_moves_back_and_the_surface_zone_moves_along_the_surface() {
        let dx = 0.01;
        let prm = SolverParams::defaults(Dim::Two, dx);
        let kernel = prm.kernel();
        let mut p = block(16, dx, Vec3::new(1.0, 0.0, 0.0));
        // An interior particle pushed towards its right neighbour, and a surface particle
        // pushed sideways.
        let (a, b) = (8 * 16 + 8, 15 * 16 + 8);
        p.pos[a].x += 0.3 * dx;
        p.pos[b].x += 0.3 * dx;
        let ids: Vec<u64> = vec![p.id[a], p.id[b]];
        let nl = lists(&mut p, &kernel);
        let at = |id: u64| p.id.iter().position(|&k| k == id).unwrap();
        let s = shifts_own_velocity(&p, &nl, &prm);
        let (ia, ib) = (at(ids[0]), at(ids[1]));
        // Back towards its lattice site (-x), not beyond the cap.
        assert!(s[ia].x < 0.0, "{}", s[ia]);
        assert!(s[ia].length() <= MAX_SHIFT * dx * (1.0 + 1e-12));
        // In the free-surface zone only along the surface: the displaced surface particle goes
        // back along it (-x), and no particle of the top rows is pushed out of the water.
        let zone = crate::step::surface_zone(&p, &nl);
        assert!(zone[ib]);
        assert!(s[ib].x < 0.0, "{}", s[ib]);
        assert!(s[ib].z <= 0.1 * s[ib].x.abs(), "{}", s[ib]);
        for (i, dr) in s.iter().enumerate() {
            let x = p.pos[i];
            let top = x.z > 12.0 * dx && x.x > 3.0 * dx && x.x < 13.0 * dx;
            if zone[i] && top {
                assert!(dr.z <= 0.1 * dr.length() + 1e-15 * dx, "{i}: {dr}");
            }
        }
    }
}
