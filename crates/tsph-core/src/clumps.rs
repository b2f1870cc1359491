//! Clumps: fluid rows with a sparse support that the density calls water. A few particles
//! clumped together in a splash reach the density of water (four particles within half a
//! spacing of each other sum to rho0), so the density test of the free surface calls them
//! interior. Their rows then form a block of the Laplacian with no Dirichlet row in it, or one
//! joined to the rest through a single pair at the edge of the support: singular or nearly so.
//! Measured in the closed tank A at H/dx = 80: a drop of four particles 0.3-0.5 dx apart with
//! 3 neighbours each; isolated, BiCGSTAB ran to a residual of 1e105; once one free-surface
//! particle came within reach of one of them, the solve converged with 56 MPa in the drop and
//! shot it out of the tank at 3.2 km/s. A drop is at the pressure of the air around it: a fluid
//! row with fewer than half the neighbours of a full support (fluid and wall neighbours
//! counted) is free surface at p = 0 (step.rs), not at the free-surface value of a water body,
//! (dx/2) |grad p^n| (the previous step's gradient across the clump gave it kilopascals).
//! Rows beside a wall keep their wall neighbours in the count, so a film one particle thick on
//! a wall (2 fluid and 9 wall neighbours in 2D, 40-50 wall neighbours in 3D) stays a PPE row.

use crate::neighbours::NeighbourList;
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// Neighbours of a lattice site within `support` (the support radius over the spacing, d
/// dimensions; the site itself not counted): the count of a full support.
pub fn lattice_neighbours(support: f64, three_d: bool) -> usize {
    let r = support.floor() as i64;
    let zs = if three_d { -r..=r } else { 0..=0 };
    let mut n = 0;
    for a in -r..=r {
        for b in -r..=r {
            for c in zs.clone() {
                let d2 = (a * a + b * b + c * c) as f64;
                if d2 > 0.0 && d2 < support * support {
                    n += 1;
                }
            }
        }
    }
    n
}

/// Flags the interior fluid rows with fewer than half of `full` neighbours (the neighbour count
/// of a full support on the lattice, [`lattice_neighbours`]) as free surface (`parts.surface`).
/// Returns the rows flagged, in increasing order.
pub fn flag_clumps(parts: &mut Particles, nl: &NeighbourList, full: usize) -> Vec<usize> {
    let flagged: Vec<usize> = (0..parts.len())
        .into_par_iter()
        .with_min_len(1024)
        .filter(|&i| parts.kind[i] == Kind::Fluid && !parts.surface[i] && 2 * nl.of(i).len() < full)
        .collect();
    for &i in &flagged {
        parts.surface[i] = true;
    }
    flagged
}

#[cfg(test)]
mod tests {
    use super::{flag_clumps, lattice_neighbours};
    use crate::kernel::{Kernel, KernelKind};
    use crate::params::SolverParams;
    use crate::particles::Particles;
    use crate::step::Neighbourhood;
    use crate::Vec3;

    /// A clump of four particles, far from a block of water whose outer ring is free surface:
    /// the clump is flagged, the rows inside the ring are not.
    #[test]
    fn a_clump_without_free_surface_is_flagged_and_a_block_is_not() {
        let dx = 0.01;
        let dim = crate::dim::Dim::Two;
        let kernel = Kernel::new(KernelKind::CubicSpline, 1.3 * dx, dim);
        let mut p = Particles::default();
        let m = 1000.0 * dx * dx;
        for i in 0..10 {
            for k in 0..6 {
                p.push_fluid(
                    Vec3::new(i as f64 * dx, 0.0, k as f64 * dx),
                    Vec3::ZERO,
                    1000.0,
                    m,
                );
            }
        }
        for (a, b) in [(0.0, 0.0), (0.4, 0.1), (0.1, 0.45), (0.5, 0.4)] {
            p.push_fluid(
                Vec3::new((30.0 + a) * dx, 0.0, (20.0 + b) * dx),
                Vec3::ZERO,
                1000.0,
                m,
            );
        }
        let prm = SolverParams::defaults(dim, dx);
        let nl = Neighbourhood::rebuild(&mut p, kernel.support(), &prm).fluid;
        // The block's outer ring is free surface (its density is below 0.9 rho0 there),
        // everything else interior (as the clump's density would make it).
        let ring = |x: Vec3| {
            let (i, k) = ((x.x / dx).round(), (x.z / dx).round());
            x.x < 15.0 * dx && (i == 0.0 || i == 9.0 || k == 0.0 || k == 5.0)
        };
        for i in 0..p.len() {
            p.surface[i] = ring(p.pos[i]);
        }
        assert_eq!(lattice_neighbours(2.6, true), 80);
        let full = lattice_neighbours(2.6, false);
        assert_eq!(full, 20);
        let n = flag_clumps(&mut p, &nl, full).len();
        assert_eq!(n, 4);
        for i in 0..p.len() {
            let clump = p.pos[i].x > 25.0 * dx;
            assert_eq!(p.surface[i], clump || ring(p.pos[i]), "{:?}", p.pos[i]);
        }
    }
}
