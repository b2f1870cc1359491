//! Sparse rows: fluid rows whose support holds fewer than half the neighbours of a full one.
//! They are drops and spray, at the pressure of the air around them: free surface at p = 0
//! (step.rs), neither the free-surface value of a water body, (dx/2) |grad p^n|, which a
//! gradient fitted over a few neighbours makes arbitrarily large, nor PPE rows, which a clump
//! that the density calls water makes singular. Wall neighbours count, so a film one particle
//! thick on a wall is not sparse (on a steep wall sheets.rs puts it at p = 0; on a floor or
//! terrain it stays a PPE row). The measurements behind the rule: docs/architecture.md,
//! "Violent flows", "Sparse rows are free surface at p = 0".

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

/// Flags the fluid rows with fewer than half of `full` neighbours (the neighbour count of a
/// full support on the lattice, [`lattice_neighbours`]) as free surface (`parts.surface`).
/// Returns them (those already free surface by density included), in increasing order.
pub fn flag_sparse(parts: &mut Particles, nl: &NeighbourList, full: usize) -> Vec<usize> {
    let flagged: Vec<usize> = (0..parts.len())
        .into_par_iter()
        .with_min_len(1024)
        .filter(|&i| parts.kind[i] == Kind::Fluid && 2 * nl.of(i).len() < full)
        .collect();
    for &i in &flagged {
        parts.surface[i] = true;
    }
    flagged
}

#[cfg(test)]
mod tests {
    use super::{flag_sparse, lattice_neighbours};
    use crate::kernel::{Kernel, KernelKind};
    use crate::params::SolverParams;
    use crate::particles::Particles;
    use crate::step::Neighbourhood;
    use crate::Vec3;

    /// A clump of four particles, far from a block of water whose outer ring is free surface:
    /// the clump and the block's four corners (7 neighbours of 20) are flagged, the rest of
    /// the ring (10 or more) and the rows inside it are not.
    #[test]
    fn a_clump_and_the_corners_are_flagged_and_the_rest_of_a_block_is_not() {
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
        let flagged = flag_sparse(&mut p, &nl, full);
        let corner = |x: Vec3| {
            let (i, k) = ((x.x / dx).round(), (x.z / dx).round());
            x.x < 15.0 * dx && (i == 0.0 || i == 9.0) && (k == 0.0 || k == 5.0)
        };
        let expected: Vec<usize> = (0..p.len())
            .filter(|&i| p.pos[i].x > 25.0 * dx || corner(p.pos[i]))
            .collect();
        assert_eq!(flagged, expected);
        for i in 0..p.len() {
            let clump = p.pos[i].x > 25.0 * dx;
            assert_eq!(p.surface[i], clump || ring(p.pos[i]), "{:?}", p.pos[i]);
        }
    }
}
