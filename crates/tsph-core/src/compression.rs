//! Position correction of compressed water: one Jacobi step of the density constraint
//! C_i = rho_i / rho0 - 1 = 0, taken on the positions only (the constraint projection of
//! Macklin & Mueller 2013, "Position based fluids", ACM Trans. Graph. 32(4), Eqs. 7-12), kept
//! unilateral: only compressed interior rows away from walls carry a constraint, and taken on
//! the configuration at the start of the step (the summation density the PPE's density term
//! also corrects).
//!
//! With the summation density rho_i = sum_j m_j W_ij, the gradients of C_i are
//! grad_i C_i = (1/rho0) sum_j m_j grad_i W_ij and grad_j C_i = -(m_j/rho0) grad_i W_ij
//! (j a fluid neighbour; walls and inflow buffer particles are not moved by it), and
//!
//!   lambda_i = -C_i / (|grad_i C_i|^2 + sum_j |grad_j C_i|^2),
//!   dr_i = beta sum_j (m_j / rho0) (lambda_i + lambda_j) grad_i W_ij,
//!
//! the Jacobi step dr_i = lambda_i grad_i C_i + sum_j lambda_j grad_i C_j for equal masses (the
//! model builder gives every particle one mass; with unequal masses the neighbour's term would
//! carry m_i instead of m_j),
//! with lambda = 0 for walls, inflow buffer particles, free-surface rows (their summation
//! density is cut by the surface, not compressed), rows with C_i <= 0 and rows with a wall
//! neighbour. Every fluid particle is moved by its compressed neighbours (so the surface layer
//! over a compressed layer moves out, and a row beside a wall may be moved towards it, where the
//! wall safeguards of the step hold it), capped at `shifting::MAX_SHIFT` dx on its own (the
//! particle shifting has its own cap of the same size).
//!
//! Why: the density term of the PPE, alpha (rho0 - rho)/dt^2, removes a fraction alpha of the
//! density error per step through the pressure, so a larger alpha holds the volume of violent
//! flows but sharpens their impact pressures (docs/validation/alpha.md). The correction removes
//! the compression of the layer under a splash-down through the positions, adding no pressure
//! and no momentum. Rows next to walls carry no constraint: with them the floor rows under the
//! SPHERIC test 2 front are lifted and the front hits the box later and blunter (figures in
//! docs/architecture.md, "Violent flows").

use crate::neighbours::NeighbourList;
use crate::operators::{mass_grad_factor, PairContext};
use crate::params::SolverParams;
use crate::particles::{Kind, Particles};
use crate::Vec3;
use rayon::prelude::*;

/// lambda_i of the module doc (0 where row i carries no constraint). The kernel gradients are
/// recovered from the step's Laplacian coefficients `coeffs` (`operators::mass_grad_factor`:
/// m_j grad_i W_ij = r_ij * factor).
fn lambda(
    ctx: &PairContext,
    coeffs: &[f32],
    kinds: &[Kind],
    surface: &[bool],
    rho0: f64,
    i: usize,
) -> f64 {
    let nb = ctx.nl.of(i);
    if kinds[i] != Kind::Fluid || surface[i] || nb.is_empty() {
        return 0.0;
    }
    let c = ctx.rho[i] / rho0 - 1.0;
    if c <= 0.0 || nb.iter().any(|&j| kinds[j as usize] == Kind::Wall) {
        return 0.0;
    }
    let (mut gi, mut sum) = (Vec3::ZERO, 0.0);
    ctx.for_mass_grad(i, nb, coeffs, |j, d, mf| {
        let g = d * (mf / rho0);
        gi += g;
        if kinds[j] == Kind::Fluid {
            sum += g.length_squared();
        }
    });
    sum += gi.length_squared();
    if sum > 0.0 {
        -c / sum
    } else {
        0.0
    }
}

/// The displacements dr_i of the module doc with beta = `params.position_correction` (zero for
/// walls and inflow buffer particles and far from compressed rows), for `parts` with its lists
/// `nl`, the Laplacian coefficients computed here (tests and benchmarks; the step passes its
/// own to [`compression_shifts_with`]).
pub fn compression_shifts(
    parts: &Particles,
    nl: &NeighbourList,
    params: &SolverParams,
) -> Vec<Vec3> {
    let kernel = params.kernel();
    let ctx = PairContext::of(parts, nl, &kernel);
    let coeffs = ctx.laplacian_coefficients();
    compression_shifts_with(&ctx, &coeffs, parts, params, |_| {})
}

/// [`compression_shifts`] on the pairs of `ctx` (the particles `parts` at the start of the
/// step and their lists) with the step's Laplacian coefficients `coeffs` of those lists, and
/// `share` called on the lambda of every row before the rows read their neighbours' (on a rank
/// of several the halo copies' lambda from their owners, ranks.rs).
pub fn compression_shifts_with(
    ctx: &PairContext,
    coeffs: &[f32],
    parts: &Particles,
    params: &SolverParams,
    share: impl FnOnce(&mut [f64]),
) -> Vec<Vec3> {
    assert_eq!(coeffs.len(), ctx.nl.idx.len());
    let (rho0, beta) = (params.rho0, params.position_correction);
    let (kinds, surface) = (&parts.kind, &parts.surface);
    let mut lambda: Vec<f64> = (0..parts.len())
        .into_par_iter()
        .with_min_len(256)
        .map(|i| lambda(ctx, coeffs, kinds, surface, rho0, i))
        .collect();
    share(&mut lambda);
    let cap = crate::shifting::MAX_SHIFT * params.dx;
    let eta2 = ctx.eta2();
    (0..parts.len())
        .into_par_iter()
        .with_min_len(256)
        .map(|i| {
            if kinds[i] != Kind::Fluid {
                return Vec3::ZERO;
            }
            // The kernel gradient only for the pairs with a constraint (most have none).
            let (xi, rho_i) = (ctx.pos[i], ctx.rho[i]);
            let row = &coeffs[ctx.nl.off[i]..ctx.nl.off[i + 1]];
            let mut dr = Vec3::ZERO;
            for (&j, &c) in ctx.nl.of(i).iter().zip(row) {
                let j = j as usize;
                let l = lambda[i]
                    + if kinds[j] == Kind::Fluid {
                        lambda[j]
                    } else {
                        0.0
                    };
                if l != 0.0 {
                    let d = xi - ctx.pos[j];
                    let mf = mass_grad_factor(c, d.length_squared(), eta2, rho_i, ctx.rho[j]);
                    dr += d * (beta * l * mf / rho0);
                }
            }
            crate::shifting::capped(dr, cap)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dim::Dim;
    use crate::neighbours::CellGrid;

    const DX: f64 = 0.01;

    /// A 2D square lattice of n x n fluid particles (y = 0) with the outer ring flagged free
    /// surface, the rows squeezed towards the centre line z = c by `squeeze` (0: none) within
    /// two spacings of it, the row k = 5 made wall particles if `wall_row`, sorted, with its
    /// neighbour lists and summation densities.
    fn block(n: usize, squeeze: f64, wall_row: bool) -> (Particles, NeighbourList, SolverParams) {
        let prm = SolverParams::defaults(Dim::Two, DX);
        let kernel = prm.kernel();
        let mut p = Particles::default();
        let c = 0.5 * n as f64 * DX;
        for k in 0..n {
            for i in 0..n {
                let mut z = (k as f64 + 0.5) * DX;
                if (z - c).abs() < 2.0 * DX {
                    z = c + (z - c) * (1.0 - squeeze);
                }
                let x = Vec3::new((i as f64 + 0.5) * DX, 0.0, z);
                p.push_fluid(x, Vec3::ZERO, prm.rho0, prm.rho0 * DX * DX);
                let last = p.len() - 1;
                p.surface[last] = i == 0 || k == 0 || i == n - 1 || k == n - 1;
                if wall_row && k == 5 {
                    p.kind[last] = Kind::Wall;
                }
            }
        }
        let order = CellGrid::sort_order(&p.pos, kernel.support(), Dim::Two);
        p.permute(&order);
        let grid = CellGrid::build(&p.pos, kernel.support(), Dim::Two);
        let nl = NeighbourList::build(&grid, &p.pos, kernel.support(), |_| true);
        let ctx = crate::operators::PairContext::of(&p, &nl, &kernel);
        p.rho = ctx.density();
        (p, nl, prm)
    }

    fn largest_interior_density(p: &Particles, nl: &NeighbourList, prm: &SolverParams) -> f64 {
        let kernel = prm.kernel();
        let rho = crate::operators::PairContext::of(p, nl, &kernel).density();
        (0..p.len())
            .filter(|&i| !p.surface[i] && p.kind[i] == Kind::Fluid)
            .map(|i| rho[i])
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_squeezed_layer_is_moved_apart_and_its_density_falls() {
        let (mut p, nl, mut prm) = block(16, 0.15, false);
        prm.position_correction = 1.0;
        let before = largest_interior_density(&p, &nl, &prm);
        assert!(before > 1.05 * prm.rho0, "the squeeze compresses: {before}");
        let dr = compression_shifts(&p, &nl, &prm);
        for (x, d) in p.pos.iter_mut().zip(&dr) {
            *x += *d;
        }
        let after = largest_interior_density(&p, &nl, &prm);
        // Half the excess gone in one step (the Jacobi step of a dense layer overlaps).
        assert!(
            after - prm.rho0 < 0.5 * (before - prm.rho0),
            "{before} -> {after}"
        );
        assert!(dr.iter().all(|d| d.length() <= 0.1 * DX * (1.0 + 1e-12)));
    }

    #[test]
    fn stretched_rows_carry_no_constraint_and_beta_zero_moves_nothing() {
        // A layer stretched apart (squeeze < 0): its rows have C < 0, no constraint.
        let (p, nl, mut prm) = block(16, -0.15, false);
        prm.position_correction = 1.0;
        let kernel = prm.kernel();
        let ctx = PairContext::of(&p, &nl, &kernel);
        let coeffs = ctx.laplacian_coefficients();
        let c = 0.5 * 16.0 * DX;
        let stretched: Vec<usize> = (0..p.len())
            .filter(|&i| (p.pos[i].z - c).abs() < DX && !p.surface[i])
            .collect();
        assert!(!stretched.is_empty());
        for &i in &stretched {
            assert!(p.rho[i] < prm.rho0, "stretched: {}", p.rho[i]);
            assert_eq!(lambda(&ctx, &coeffs, &p.kind, &p.surface, prm.rho0, i), 0.0);
        }
        let (p, nl, mut prm) = block(16, 0.15, false);
        prm.position_correction = 0.0;
        assert!(compression_shifts(&p, &nl, &prm)
            .iter()
            .all(|d| *d == Vec3::ZERO));
    }

    #[test]
    fn rows_beside_a_wall_carry_no_constraint_and_walls_never_move() {
        // A wall row at z = 5.5 dx (k = 5 of 16) below the squeezed layer at z = 8 dx: the
        // compressed rows within reach of the wall carry no constraint, those beyond it do.
        let (p, nl, mut prm) = block(16, 0.15, true);
        prm.position_correction = 1.0;
        let kernel = prm.kernel();
        let ctx = PairContext::of(&p, &nl, &kernel);
        let coeffs = ctx.laplacian_coefficients();
        let (mut carried, mut compressed_near) = (0, 0);
        for i in 0..p.len() {
            let l = lambda(&ctx, &coeffs, &p.kind, &p.surface, prm.rho0, i);
            let near = nl.of(i).iter().any(|&j| p.kind[j as usize] == Kind::Wall);
            if near || p.kind[i] == Kind::Wall {
                assert_eq!(l, 0.0, "at z = {}", p.pos[i].z);
            }
            if near && p.kind[i] == Kind::Fluid && !p.surface[i] && p.rho[i] > prm.rho0 {
                compressed_near += 1;
            }
            if l != 0.0 {
                carried += 1;
            }
        }
        assert!(carried > 0, "the squeezed layer carries a constraint");
        assert!(
            compressed_near > 0,
            "compressed rows within reach of the wall"
        );
        let dr = compression_shifts(&p, &nl, &prm);
        assert!(dr.iter().any(|d| *d != Vec3::ZERO));
        for (d, k) in dr.iter().zip(&p.kind) {
            if *k == Kind::Wall {
                assert_eq!(*d, Vec3::ZERO);
            }
        }
    }
}
