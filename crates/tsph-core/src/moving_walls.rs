//! Walls that move: whole wall bodies translated rigidly along a prescribed displacement D(t)
//! (a piston wavemaker, docs/boundaries.md, "Piston wavemaker").
//!
//! The time-step skeleton (step.rs) treats a moving wall like every other wall, with its
//! velocity in the places where the fixed walls have u_w = 0. Over the step from t to t + dt a
//! moving body has the shift s = (D(t + dt) - D(t)) e (e the unit direction) and the wall
//! velocity u_w = s / dt, the mean over the step, so that the fluid the wall pushes moves as far
//! as the wall does:
//! - the mirrored velocities of its virtual markers (boundary.rs) reflect the fluid velocity
//!   relative to the wall, u_d = u_w + mirror(u_v - u_w) (no-slip: u_d = 2 u_w - u_v);
//! - the no-penetration safeguards (penetration.rs) limit the approach velocity relative to the
//!   wall, (u - u_w) . n;
//! - at the end of the step its particles (positions and surface points) move by s, before the
//!   put-back of particles behind a wall plane and before the neighbour search of the next
//!   step, which therefore sees the walls where they are.
//!
//! The wall acceleration a_w is not added to the Neumann pressure step of the markers
//! (p_d = p_v + rho0 (g - a_w) . (x_d - x_v), ../shared/docs/method.md): the mirror about the
//! step's wall velocity already carries it into the projection (the projection's wall condition
//! dp/dn = (rho0 / dt) (u* - u_w^{n+1}) . n contains the change of u_w over the step), as the
//! gravity part of u* is carried by the Neumann step and left out of the mirror (step.rs, step 5);
//! both would count it twice.
//!
//! D is a function of time, not a velocity integrated step by step, so that the positions are
//! D(t) to round-off whatever the steps were, and a resumed run, whose checkpoint holds the
//! positions and t, continues exactly.

use crate::particles::{Kind, Particles};
use crate::Vec3;
use rayon::prelude::*;
use std::sync::Arc;

/// A prescribed displacement D(t) (m) along a wall body's direction of motion.
pub trait Displacement: Send + Sync {
    /// D at time t (s).
    fn at(&self, t: f64) -> f64;
}

/// A wall body translated rigidly by D(t) along `direction`.
#[derive(Clone)]
pub struct MovingWall {
    /// The body id of its wall particles ([`Particles::body`]).
    pub body: i32,
    /// Unit direction of the translation.
    pub direction: Vec3,
    pub path: Arc<dyn Displacement>,
}

/// What the moving walls do over one step: per body, its shift and its velocity (the shift over
/// dt). Empty when no wall moves: every wall is then at rest (u_w = 0).
#[derive(Clone, Debug, Default)]
pub struct WallMotion {
    moves: Vec<(i32, Vec3, Vec3)>,
}

impl WallMotion {
    /// The motion of `walls` over the step from t to t + dt.
    pub fn over_step(walls: &[MovingWall], t: f64, dt: f64) -> WallMotion {
        let moves = walls
            .iter()
            .map(|w| {
                let shift = w.direction * (w.path.at(t + dt) - w.path.at(t));
                (w.body, shift, shift / dt)
            })
            .collect();
        WallMotion { moves }
    }

    /// No wall moves.
    pub fn is_empty(&self) -> bool {
        self.moves.is_empty()
    }

    /// The velocity (m/s) of wall body `body` over the step; None for a body at rest.
    #[inline]
    pub fn velocity(&self, body: i32) -> Option<Vec3> {
        self.moves
            .iter()
            .find(|m| m.0 == body)
            .map(|&(_, _, velocity)| velocity)
    }

    /// Move the wall particles of the moving bodies (positions and surface points) by their
    /// shift.
    pub fn apply(&self, parts: &mut Particles) {
        if self.moves.is_empty() {
            return;
        }
        let shifts: Vec<Option<Vec3>> = (0..parts.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|i| {
                if parts.kind[i] != Kind::Wall {
                    return None;
                }
                let b = parts.body[i];
                self.moves.iter().find(|m| m.0 == b).map(|m| m.1)
            })
            .collect();
        (parts.pos.par_iter_mut(), parts.wall_point.par_iter_mut())
            .into_par_iter()
            .zip(shifts.par_iter())
            .for_each(|((x, w), s)| {
                if let Some(s) = s {
                    *x += *s;
                    *w += *s;
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Ramp;
    impl Displacement for Ramp {
        fn at(&self, t: f64) -> f64 {
            0.5 * t * t
        }
    }

    #[test]
    fn a_step_moves_the_body_by_the_displacement_difference_at_its_mean_velocity() {
        let mut p = Particles::default();
        p.push_wall(Vec3::ZERO, Vec3::X, -Vec3::X, 0, 1000.0, 1.0);
        p.push_wall(Vec3::Z, Vec3::Z + Vec3::X, -Vec3::X, 3, 1000.0, 1.0);
        p.push_fluid(Vec3::ONE, Vec3::ZERO, 1000.0, 1.0);
        let walls = [MovingWall {
            body: 3,
            direction: Vec3::X,
            path: Arc::new(Ramp),
        }];
        let m = WallMotion::over_step(&walls, 1.0, 0.5);
        // D(1.5) - D(1) = 0.625 over 0.5 s.
        assert_eq!(m.velocity(3), Some(Vec3::new(1.25, 0.0, 0.0)));
        assert_eq!(m.velocity(0), None);
        m.apply(&mut p);
        assert_eq!(p.pos[1], Vec3::new(0.625, 0.0, 1.0));
        assert_eq!(p.wall_point[1], Vec3::new(1.625, 0.0, 1.0));
        assert_eq!((p.pos[0], p.pos[2]), (Vec3::ZERO, Vec3::ONE), "others stay");
        assert!(WallMotion::over_step(&[], 0.0, 1.0).is_empty());
    }
}
