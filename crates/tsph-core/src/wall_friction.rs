//! Turbulent wall friction: a log-law wall function on the fluid layer next to the walls.
//!
//! At the spacings of this solver (millimetres in a flume, metres in a town) the wall
//! boundary layer is far thinner than one particle, and the viscous term with the molecular
//! nu gives no friction to speak of: a dam-break front slides over a frictionless floor. A
//! wall function gives the shear stress tau_w = rho u*^2 of the unresolved layer from the
//! velocity of the particles next to the wall, as RANS codes do on a wall-adjacent cell.
//!
//! The layer: a fluid particle whose nearest wall particle's surface plane is less than one
//! spacing dx away, s = (x_i - x_w) . n < dx, stands for the fluid between the wall and dx.
//! Its tangential velocity relative to the wall, u_t = u_r - (u_r . n) n with u_r = u_i - u_w,
//! is taken as the mean of the profile over that layer.
//!
//! The profile: the log law u(y) = (u*/kappa) ln(y / z0) with Colebrook's blend of the smooth
//! and the fully rough wall, z0 = nu / (9 u*) + k_s / 30 (Nikuradse; kappa = 0.41; the smooth
//! form is u+ = (1/kappa) ln(9 y+), i.e. B = ln(9)/kappa = 5.36). Its mean over 0 < y < dx is
//!
//!   |u_t| / u* = (1/kappa) (ln(dx / z0) - 1) = (1/kappa) ln(dx / (e z0)),
//!
//! solved for u* by fixed-point iteration (z0 depends on u* on smooth walls). Where the layer
//! lies in the viscous sublayer the linear profile u = u*^2 y / nu gives the mean u*^2 dx /
//! (2 nu); the larger u* of the two is taken (the log law under-predicts the stress there).
//!
//! The force: the stress acts on the wall area of the layer, a_i = -(u*^2 / dx) u_t / |u_t|
//! (per unit mass: tau_w A / (rho A dx)). With u*^2 = c |u_t|^2, c = (u* / |u_t|)^2 held for
//! the step, it is integrated implicitly,
//!
//!   u_t <- u_t / (1 + dt c |u_t| / dx),
//!
//! which never reverses the flow and is stable at any dt. The normal velocity is untouched.
//!
//! Refs: Nikuradse (1933); Launder & Spalding (1974), the wall function; Colebrook (1939).
//! k_s from a Manning coefficient n (Strickler): n = k_s^(1/6) / (8.1 sqrt(g)), i.e.
//! k_s = (8.1 sqrt(g) n)^6 (n = 0.025 s/m^(1/3): k_s = 0.065 m).

use crate::moving_walls::WallMotion;
use crate::neighbours::NeighbourList;
use crate::particles::{Kind, Particles};
use crate::penetration::{for_each_in_rows, nearest_wall};
use crate::Vec3;
use std::ops::Range;

/// von Karman constant.
pub const KAPPA: f64 = 0.41;
/// Smallest ln(dx / (e z0)) for which the log law is used (below it the layer is not in the
/// log region: the laminar stress alone).
const MIN_LOG: f64 = 1.0;

/// Friction velocity u* (m/s) of a wall layer of thickness `dx` whose mean tangential speed is
/// `u` (module doc), over a wall of sand roughness `k_s` (m; 0: hydraulically smooth) in a fluid
/// of kinematic viscosity `nu`.
pub fn friction_velocity(u: f64, dx: f64, k_s: f64, nu: f64) -> f64 {
    if u <= 0.0 {
        return 0.0;
    }
    let laminar = (2.0 * nu * u / dx).sqrt();
    let mut u_star = laminar.max(u / 30.0);
    let mut log_law = 0.0;
    for _ in 0..30 {
        let z0 = nu / (9.0 * u_star) + k_s / 30.0;
        let l = (dx / (std::f64::consts::E * z0)).ln();
        if l < MIN_LOG {
            log_law = 0.0;
            break;
        }
        log_law = KAPPA * u / l;
        if (log_law - u_star).abs() <= 1e-12 * u_star {
            break;
        }
        u_star = log_law;
    }
    laminar.max(log_law)
}

/// Apply the wall friction to the fluid velocities `vel` over a step dt, for the particles of
/// `rows` (increasing, disjoint ranges holding every particle with a wall neighbour, e.g.
/// [`crate::neighbours::CellGrid::ranges_near`] of the wall particles). Walls of a moving body
/// take the velocity relative to them.
#[allow(clippy::too_many_arguments)]
pub fn apply_in(
    parts: &Particles,
    nl: &NeighbourList,
    vel: &mut [Vec3],
    dt: f64,
    dx: f64,
    k_s: f64,
    nu: f64,
    rows: &[Range<usize>],
    motion: &WallMotion,
) {
    for_each_in_rows(vel, rows, |i, u| {
        if parts.kind[i] == Kind::Fluid {
            *u = rubbed(parts, nl, i, *u, dt, dx, k_s, nu, motion);
        }
    });
}

/// The velocity of fluid particle i with `u` after the friction of its nearest wall.
#[allow(clippy::too_many_arguments)]
#[inline]
fn rubbed(
    parts: &Particles,
    nl: &NeighbourList,
    i: usize,
    u: Vec3,
    dt: f64,
    dx: f64,
    k_s: f64,
    nu: f64,
    motion: &WallMotion,
) -> Vec3 {
    let Some(d) = nearest_wall(parts, nl, i) else {
        return u;
    };
    let n = parts.normal[d];
    if (parts.pos[i] - parts.wall_point[d]).dot(n) >= dx {
        return u;
    }
    let uw = motion.velocity(parts.body[d]).unwrap_or(Vec3::ZERO);
    let ur = u - uw;
    let ut = ur - ur.dot(n) * n;
    let speed = ut.length();
    if speed == 0.0 {
        return u;
    }
    let u_star = friction_velocity(speed, dx, k_s, nu);
    let c = (u_star / speed).powi(2);
    u - ut + ut / (1.0 + dt * c * speed / dx)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean of the smooth log law over the layer, for a given u* (the inverse of the solve).
    fn smooth_mean(u_star: f64, dx: f64, nu: f64) -> f64 {
        u_star / KAPPA * (9.0 * u_star * dx / (std::f64::consts::E * nu)).ln()
    }

    #[test]
    fn smooth_walls_invert_the_layer_mean_of_the_log_law() {
        let (dx, nu) = (0.04, 1e-6);
        for u_star in [0.01, 0.05, 0.2] {
            let u = smooth_mean(u_star, dx, nu);
            let got = friction_velocity(u, dx, 0.0, nu);
            assert!(
                (got - u_star).abs() < 1e-8 * u_star,
                "{got} against {u_star}"
            );
        }
    }

    #[test]
    fn rough_walls_follow_nikuradse_and_rougher_walls_rub_harder() {
        // Fully rough (nu negligible): u* = kappa u / ln(30 dx / (e k_s)).
        let (u, dx) = (5.0, 1.0);
        for k_s in [0.01, 0.065, 0.2] {
            let want = KAPPA * u / (30.0 * dx / (std::f64::consts::E * k_s)).ln();
            let got = friction_velocity(u, dx, k_s, 1e-12);
            assert!((got - want).abs() < 1e-9 * want, "{got} against {want}");
        }
        let smooth = friction_velocity(u, dx, 0.0, 1e-6);
        let rough = friction_velocity(u, dx, 0.065, 1e-6);
        assert!(rough > 1.5 * smooth, "{rough} against {smooth}");
    }

    #[test]
    fn a_layer_in_the_viscous_sublayer_takes_the_laminar_stress() {
        // dx u*/nu of order 1: the linear profile, u*^2 = 2 nu u / dx.
        let (u, dx, nu) = (1e-3, 1e-3, 1e-6);
        let got = friction_velocity(u, dx, 0.0, nu);
        assert!((got - (2.0 * nu * u / dx).sqrt()).abs() < 1e-12);
        assert_eq!(friction_velocity(0.0, dx, 0.0, nu), 0.0);
    }
}
