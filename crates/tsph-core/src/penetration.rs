//! No-penetration safeguard for fluid particles next to walls.
//!
//! The virtual-marker condition keeps water out of walls through the pressure field, but a
//! particle with (nearly) zero pressure gets no push from it: free-surface particles (Dirichlet
//! p = 0) of a thin jet sliding along a floor, splashes, the lee corner of an obstacle. In the
//! SPHERIC test 2 tank such particles ended up behind the floor and side walls
//! (docs/validation.md). This kinematic safeguard (not part of the reference method) limits the
//! velocity of a fluid particle towards its nearest wall particle's surface plane, so that in one
//! step it cannot come closer than `MIN_GAP` dx to the wall surface:
//!
//!   s = (x_i - x_w) . n,   u_n = u_i . n,   u_n <- max(u_n, min(0, (MIN_GAP dx - s) / dt))
//!
//! (x_w, n: nearest surface point and outward normal of a wall particle), for the nearest wall
//! particle and for every wall particle within `PLANE_REACH` dx on whose fluid side (s >= 0) the
//! particle is: at a concave corner both faces act, at a convex step edge the riser acts even
//! when the nearest wall particle carries the step top's normal (where water crept behind
//! risers in the stair-step test). A particle already closer than the gap may not move further
//! in; it is not pushed out. Tangential motion is untouched.

use crate::neighbours::NeighbourList;
use crate::particles::{Kind, Particles};
use crate::Vec3;
use rayon::prelude::*;

/// Closest allowed distance to a wall surface, in particle spacings (the first fluid layer of
/// a lattice sits at 0.5).
pub const MIN_GAP: f64 = 0.25;

/// Wall particles closer than this many spacings contribute their plane as well as the nearest.
pub const PLANE_REACH: f64 = 1.5;

/// Apply the safeguard to the fluid velocities `vel` for a step of length dt.
pub fn limit_wall_approach(
    parts: &Particles,
    nl: &NeighbourList,
    vel: &mut [Vec3],
    dt: f64,
    dx: f64,
) {
    let gap = MIN_GAP * dx;
    let reach2 = (PLANE_REACH * dx).powi(2);
    vel.par_iter_mut()
        .enumerate()
        .with_min_len(256)
        .for_each(|(i, u)| {
            if parts.kind[i] != Kind::Fluid {
                return;
            }
            let xi = parts.pos[i];
            let walls = || {
                nl.of(i)
                    .iter()
                    .map(|&j| j as usize)
                    .filter(|&j| parts.kind[j] == Kind::Wall)
            };
            let Some(nearest) = walls().min_by(|&a, &b| {
                (xi - parts.pos[a])
                    .length_squared()
                    .total_cmp(&(xi - parts.pos[b]).length_squared())
            }) else {
                return;
            };
            for d in walls() {
                let n = parts.normal[d];
                let s = (xi - parts.wall_point[d]).dot(n);
                // The nearest wall's plane always; other planes within reach only where the
                // particle is on their fluid side (at a convex step edge the nearest plane can
                // be the step top while the particle sits beside the riser).
                let near = (xi - parts.pos[d]).length_squared() < reach2;
                if d != nearest && !(s >= 0.0 && near) {
                    continue;
                }
                let un = u.dot(n);
                let allowed = ((gap - s) / dt).min(0.0);
                if un < allowed {
                    *u += (allowed - un) * n;
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::CellGrid;

    #[test]
    fn a_particle_falling_onto_a_floor_stops_at_the_gap() {
        let dx = 0.1;
        let mut p = Particles::default();
        for i in -3..4 {
            for k in 0..3 {
                let x = Vec3::new(i as f64 * dx, 0.0, -(k as f64 + 0.5) * dx);
                p.push_wall(x, Vec3::new(x.x, 0.0, 0.0), Vec3::Z, 0, 1000.0, 1.0);
            }
        }
        p.push_fluid(
            Vec3::new(0.0, 0.0, 0.3 * dx),
            Vec3::new(0.2, 0.0, -5.0),
            1000.0,
            1.0,
        );
        p.push_fluid(
            Vec3::new(0.1, 0.0, 2.0 * dx),
            Vec3::new(0.0, 0.0, -0.1),
            1000.0,
            1.0,
        );
        let grid = CellGrid::build(&p.pos, 0.26, crate::dim::Dim::Two);
        // Build with the unsorted order: the list only needs to be correct, not ordered.
        let nl = NeighbourList::build(&grid, &p.pos, 0.26, |i| p.kind[i] == Kind::Fluid);
        let mut vel = p.vel.clone();
        let dt = 0.01;
        limit_wall_approach(&p, &nl, &mut vel, dt, dx);
        let a = p.len() - 2;
        // 0.3 dx above the floor, gap 0.25 dx: may approach by 0.05 dx in this step.
        assert!((vel[a].z - (-0.05 * dx / dt)).abs() < 1e-12, "{}", vel[a].z);
        assert_eq!(vel[a].x, 0.2, "tangential velocity untouched");
        // A slow particle far from the floor is untouched.
        assert_eq!(vel[a + 1], p.vel[a + 1]);
    }
}
