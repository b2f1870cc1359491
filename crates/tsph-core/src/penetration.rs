//! No-penetration safeguard for fluid particles next to walls.
//!
//! The virtual-marker condition keeps water out of walls through the pressure field, but a
//! particle with (nearly) zero pressure gets no push from it: free-surface particles (Dirichlet
//! p = 0) of a thin jet sliding along a floor, splashes, the lee corner of an obstacle. In the
//! SPHERIC test 2 tank such particles ended up behind the floor and side walls
//! (docs/validation/spheric-test2.md). This kinematic safeguard (not part of the reference
//! method) limits the velocity of a fluid particle towards its nearest wall particle's surface
//! plane, so that in one step it cannot come closer than `MIN_GAP` dx to the wall surface:
//!
//!   s = (x_i - x_w) . n,   u_n = u_i . n,   u_n <- max(u_n, min(0, (MIN_GAP dx - s) / dt))
//!
//! (x_w, n: nearest surface point and outward normal of a wall particle), for the nearest wall
//! particle and for every wall particle within `PLANE_REACH` dx on whose fluid side (s >= 0) the
//! particle is: at a concave corner both faces act, at a convex step edge the riser acts even
//! when the nearest wall particle carries the step top's normal (where water crept behind
//! risers in the stair-step test). A particle already closer than the gap may not move further
//! in; it is not pushed out. Tangential motion is untouched.
//!
//! Walls of a moving body (moving_walls.rs, velocity u_w over the step) take u_n relative to
//! them, u_n = (u_i - u_w) . n: the wall comes (u_w . n) dt closer in the step. The put-back
//! after the move runs once the walls have moved too, and takes only the velocity into the wall
//! relative to it.

use crate::moving_walls::WallMotion;
use crate::neighbours::NeighbourList;
use crate::particles::{Kind, Particles};
use crate::Vec3;
use rayon::prelude::*;
use std::ops::Range;

/// Closest allowed distance to a wall surface, in particle spacings (the first fluid layer of
/// a lattice sits at 0.5).
pub const MIN_GAP: f64 = 0.25;

/// Wall particles closer than this many spacings contribute their plane as well as the nearest.
pub const PLANE_REACH: f64 = 1.5;

/// Apply the safeguard to the fluid velocities `vel` for a step of length dt in which the walls
/// move as `motion` says.
pub fn limit_wall_approach(
    parts: &Particles,
    nl: &NeighbourList,
    vel: &mut [Vec3],
    dt: f64,
    dx: f64,
    motion: &WallMotion,
) {
    vel.par_iter_mut()
        .enumerate()
        .with_min_len(256)
        .for_each(|(i, u)| limit_one(parts, nl, i, u, dt, dx, motion));
}

/// [`limit_wall_approach`] visiting only the particles of `rows` (increasing, disjoint ranges,
/// e.g. [`crate::neighbours::CellGrid::ranges_near`] of the wall particles): the same result
/// when every particle with a wall neighbour is in them, without a scan of all the lists.
pub fn limit_wall_approach_in(
    parts: &Particles,
    nl: &NeighbourList,
    vel: &mut [Vec3],
    dt: f64,
    dx: f64,
    rows: &[Range<usize>],
    motion: &WallMotion,
) {
    for_each_in_rows(vel, rows, |i, u| limit_one(parts, nl, i, u, dt, dx, motion));
}

/// `f(i, &mut vel[i])` for every index i of `rows` (increasing, disjoint ranges), in parallel
/// over the ranges.
pub(crate) fn for_each_in_rows<F>(vel: &mut [Vec3], rows: &[Range<usize>], f: F)
where
    F: Fn(usize, &mut Vec3) + Sync,
{
    disjoint_pieces(vel, rows)
        .into_par_iter()
        .with_min_len(16)
        .for_each(|(start, piece)| {
            for (k, u) in piece.iter_mut().enumerate() {
                f(start + k, u);
            }
        });
}

/// The wall neighbour of particle i nearest to it (None: no wall neighbour).
pub(crate) fn nearest_wall(parts: &Particles, nl: &NeighbourList, i: usize) -> Option<usize> {
    let xi = parts.pos[i];
    nl.of(i)
        .iter()
        .map(|&j| j as usize)
        .filter(|&j| parts.kind[j] == Kind::Wall)
        .min_by(|&a, &b| {
            (xi - parts.pos[a])
                .length_squared()
                .total_cmp(&(xi - parts.pos[b]).length_squared())
        })
}

/// The mutable sub-slices of `v` at the increasing, disjoint `rows`, with their start indices.
fn disjoint_pieces<'a, T>(mut v: &'a mut [T], rows: &[Range<usize>]) -> Vec<(usize, &'a mut [T])> {
    let mut pieces = Vec::with_capacity(rows.len());
    let mut at = 0;
    for r in rows {
        let (_, tail) = std::mem::take(&mut v).split_at_mut(r.start - at);
        let (piece, tail) = tail.split_at_mut(r.len());
        pieces.push((r.start, piece));
        v = tail;
        at = r.end;
    }
    pieces
}

/// The velocity safeguard of particle i (module comment).
#[inline]
fn limit_one(
    parts: &Particles,
    nl: &NeighbourList,
    i: usize,
    u: &mut Vec3,
    dt: f64,
    dx: f64,
    motion: &WallMotion,
) {
    let gap = MIN_GAP * dx;
    let reach2 = (PLANE_REACH * dx).powi(2);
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
    let Some(nearest) = nearest_wall(parts, nl, i) else {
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
        let un = match motion.velocity(parts.body[d]) {
            Some(uw) => (*u - uw).dot(n),
            None => u.dot(n),
        };
        let allowed = ((gap - s) / dt).min(0.0);
        if un < allowed {
            *u += (allowed - un) * n;
        }
    }
}

/// Position safeguard after the move: a fluid particle that ended up inside the lattice cell of a
/// wall particle d (|x - x_d| <= dx/2 in every lattice direction; along an axis-aligned normal
/// up to the surface point, where the face is off the lattice) and behind d's surface plane
/// (s = (x - x_w) . n < 0) is inside the solid; it is put back on the fluid side of that plane,
/// MIN_GAP dx off it, and loses its velocity into the wall. The wall cells tile the solid's outer
/// layers, so this catches the particles that slip past a convex edge, where no single plane
/// of the velocity safeguard covers both faces. `nl` are the neighbour lists of the positions
/// before the move (a step moves a particle, and a moving wall, by well under the support);
/// the walls are where the step has moved them, and `motion` gives the velocity of the moving
/// ones. Returns how many particles were put back.
pub fn eject_from_walls(
    parts: &mut Particles,
    nl: &NeighbourList,
    dx: f64,
    two_d: bool,
    motion: &WallMotion,
) -> usize {
    let all = 0..parts.len();
    eject_from_walls_in(parts, nl, dx, two_d, std::slice::from_ref(&all), motion)
}

/// [`eject_from_walls`] visiting only the particles of `rows` (as [`limit_wall_approach_in`]).
pub fn eject_from_walls_in(
    parts: &mut Particles,
    nl: &NeighbourList,
    dx: f64,
    two_d: bool,
    rows: &[Range<usize>],
    motion: &WallMotion,
) -> usize {
    let gap = MIN_GAP * dx;
    let half = 0.5 * dx;
    let fixes: Vec<(usize, Vec3, Vec3)> = rows
        .par_iter()
        .with_min_len(16)
        .flat_map_iter(|r| r.clone())
        .filter_map(|i| {
            if parts.kind[i] != Kind::Fluid {
                return None;
            }
            let xi = parts.pos[i];
            nl.of(i).iter().map(|&j| j as usize).find_map(|d| {
                if parts.kind[d] != Kind::Wall {
                    return None;
                }
                let r = xi - parts.pos[d];
                let n = parts.normal[d];
                let s = (xi - parts.wall_point[d]).dot(n);
                if s >= 0.0 {
                    return None;
                }
                // The wall particle's cell, grown along an axis-aligned normal up to the true
                // surface: where a face does not lie on a lattice plane (a box of any size, a
                // DEM surface), the strip between the voxel face and the true face is solid too.
                let within = |a: usize| {
                    let reach = if n[a].abs() > 0.99 {
                        half.max((parts.wall_point[d][a] - parts.pos[d][a]).abs())
                    } else {
                        half
                    };
                    r[a].abs() <= reach
                };
                let in_cell = within(0) && within(2) && (two_d || within(1));
                if !in_cell {
                    return None;
                }
                let u = parts.vel[i];
                let un = match motion.velocity(parts.body[d]) {
                    Some(uw) => (u - uw).dot(n),
                    None => u.dot(n),
                };
                let u = if un < 0.0 { u - un * n } else { u };
                Some((i, xi + (gap - s) * n, u))
            })
        })
        .collect();
    for &(i, x, u) in &fixes {
        parts.pos[i] = x;
        parts.vel[i] = u;
    }
    fixes.len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::CellGrid;

    /// A 2D floor (surface z = 0) of 3 wall layers, 7 particles wide.
    fn floor(dx: f64) -> Particles {
        let mut p = Particles::default();
        for i in -3..4 {
            for k in 0..3 {
                let x = Vec3::new(i as f64 * dx, 0.0, -(k as f64 + 0.5) * dx);
                p.push_wall(x, Vec3::new(x.x, 0.0, 0.0), Vec3::Z, 0, 1000.0, 1.0);
            }
        }
        p
    }

    #[test]
    fn a_particle_falling_onto_a_floor_stops_at_the_gap() {
        let dx = 0.1;
        let mut p = floor(dx);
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
        limit_wall_approach(&p, &nl, &mut vel, dt, dx, &WallMotion::default());
        let a = p.len() - 2;
        // 0.3 dx above the floor, gap 0.25 dx: may approach by 0.05 dx in this step.
        assert!((vel[a].z - (-0.05 * dx / dt)).abs() < 1e-12, "{}", vel[a].z);
        assert_eq!(vel[a].x, 0.2, "tangential velocity untouched");
        // A slow particle far from the floor is untouched.
        assert_eq!(vel[a + 1], p.vel[a + 1]);
    }

    /// The safeguards restricted to the rows near walls give the results of the full scans.
    #[test]
    fn the_near_wall_rows_give_the_full_results() {
        let dx = 0.1;
        let mut p = floor(dx);
        // A column of fluid particles from inside the floor up to well beyond one cell (0.26).
        for k in 0..12 {
            let x = Vec3::new(0.03 * k as f64 - 0.15, 0.0, -0.02 + 0.07 * k as f64);
            p.push_fluid(x, Vec3::new(0.1, 0.0, -3.0), 1000.0, 1.0);
        }
        let perm = CellGrid::sort_order(&p.pos, 0.26, crate::dim::Dim::Two);
        p.permute(&perm);
        let grid = CellGrid::build(&p.pos, 0.26, crate::dim::Dim::Two);
        let nl = NeighbourList::build(&grid, &p.pos, 0.26, |i| p.kind[i] == Kind::Fluid);
        let rows = grid.ranges_near(|j| p.kind[j] == Kind::Wall);
        assert!(
            rows.iter().map(|r| r.len()).sum::<usize>() < p.len(),
            "some rows are skipped"
        );
        let none = WallMotion::default();
        let (mut a, mut b) = (p.vel.clone(), p.vel.clone());
        limit_wall_approach(&p, &nl, &mut a, 0.01, dx, &none);
        limit_wall_approach_in(&p, &nl, &mut b, 0.01, dx, &rows, &none);
        assert_eq!(a, b);
        assert_ne!(a, p.vel, "some velocity is limited");
        let mut q = p.clone();
        let n_all = eject_from_walls(&mut p, &nl, dx, true, &none);
        let n_in = eject_from_walls_in(&mut q, &nl, dx, true, &rows, &none);
        assert_eq!((n_all, &p.pos, &p.vel), (n_in, &q.pos, &q.vel));
        assert!(n_all > 0);
    }

    #[test]
    fn a_particle_inside_a_wall_cell_is_put_back_on_the_fluid_side() {
        let dx = 0.1;
        let mut p = floor(dx);
        // One particle 0.2 dx under the floor surface, moving down; one just above it.
        p.push_fluid(
            Vec3::new(0.02, 0.0, -0.02),
            Vec3::new(0.3, 0.0, -1.0),
            1000.0,
            1.0,
        );
        p.push_fluid(
            Vec3::new(0.2, 0.0, 0.3 * dx),
            Vec3::new(0.0, 0.0, -1.0),
            1000.0,
            1.0,
        );
        let (id_a, id_b) = (p.id[p.len() - 2], p.id[p.len() - 1]);
        let perm = CellGrid::sort_order(&p.pos, 0.26, crate::dim::Dim::Two);
        p.permute(&perm);
        let grid = CellGrid::build(&p.pos, 0.26, crate::dim::Dim::Two);
        let nl = NeighbourList::build(&grid, &p.pos, 0.26, |i| p.kind[i] == Kind::Fluid);
        let a = p.id.iter().position(|&i| i == id_a).unwrap();
        let b = p.id.iter().position(|&i| i == id_b).unwrap();
        let moved = eject_from_walls(&mut p, &nl, dx, true, &WallMotion::default());
        assert_eq!(moved, 1);
        assert!((p.pos[a].z - MIN_GAP * dx).abs() < 1e-12, "{}", p.pos[a].z);
        assert_eq!(p.pos[a].x, 0.02);
        assert_eq!(
            p.vel[a],
            Vec3::new(0.3, 0.0, 0.0),
            "no velocity into the wall"
        );
        assert_eq!(
            p.pos[b],
            Vec3::new(0.2, 0.0, 0.3 * dx),
            "a particle above is untouched"
        );
    }
}
