//! The corrector's pressure gradient: a blend of the corrected gradient and gradient B that
//! never adds kinetic energy (docs/architecture.md, "Violent flows").
//!
//! The exact projection u^{n+1} = u* - (dt/rho0) grad p is an orthogonal projection: it can only
//! remove kinetic energy (with static walls and p = 0 on the free surface; a moving wall does
//! work on the fluid, which the criterion below counts as a gain, docs/boundaries.md, "Piston
//! wavemaker"). Its discrete form
//! keeps that property when the pressure gradient is the negative adjoint of the divergence
//! that built the PPE source: gradient B is the adjoint of gradient A, the corrected gradient
//! (Bonet & Lok 1999) is not. The corrected gradient is exact for a linear pressure on any
//! arrangement (still water stays at rest; gradient B's hydrostatic pre-stress makes the
//! square lattice slip, step.rs), but in fragmented flow it adds kinetic energy step after
//! step until the run blows up. So the corrector uses
//!
//!   g_i(theta) = theta <grad p>^C_i + (1 - theta) <grad p>^B_i,
//!
//! with the largest theta in [0, 1] for which the fluid's kinetic energy does not grow,
//!
//!   dK(theta) = sum_i m_i (u*_i . du_i + |du_i|^2 / 2) <= 0,   du_i = -(dt/rho0) g_i(theta),
//!
//! one global number per step (a quadratic in theta; theta = 1 whenever the corrected
//! gradient alone removes energy, as in still water and in every step before an impact).
//! Where gradient B alone would add energy too, theta minimises dK.

use crate::particles::{Kind, Particles};
use crate::ranks::Ranks;
use crate::Vec3;
use rayon::prelude::*;

/// The sums of m_i times (u* . c, u* . d, |d|^2, d . e, |e|^2) over the fluid, with c the
/// corrected gradient, d gradient B and e = c - d; enough for dK(theta) in closed form.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Sums {
    u_b: f64,
    u_e: f64,
    b_b: f64,
    b_e: f64,
    e_e: f64,
}

/// Coefficients of dK(theta) = a theta^2 + b theta + c.
fn quadratic(s: Sums, k: f64) -> (f64, f64, f64) {
    (
        0.5 * k * k * s.e_e,
        -k * s.u_e + k * k * s.b_e,
        -k * s.u_b + 0.5 * k * k * s.b_b,
    )
}

/// The largest theta in [0, 1] with dK(theta) <= 0 for dK = a theta^2 + b theta + c (a >= 0);
/// the minimiser of dK on [0, 1] where no theta gives dK <= 0.
fn largest_non_increasing(a: f64, b: f64, c: f64) -> f64 {
    let f = |t: f64| (a * t + b) * t + c;
    if f(1.0) <= 0.0 {
        return 1.0;
    }
    if c > 0.0 {
        // Neither end removes energy: the least energy gain.
        return if a > 0.0 {
            (-b / (2.0 * a)).clamp(0.0, 1.0)
        } else if b < 0.0 {
            1.0
        } else {
            0.0
        };
    }
    // f(0) <= 0 < f(1): the root in between, by bisection (f is a convex parabola, so f
    // crosses zero once on [0, 1] going up).
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if f(mid) <= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// theta of the corrector ([module doc](self)) for the fluid particles' predicted velocities
/// `u_star`, corrected gradients `corrected` and gradient B `grad_b`; the sums over the owned
/// fluid rows of all ranks (`ranks`, ranks.rs: the one-rank bits on any split). Collective.
pub fn energy_stable_theta(
    parts: &Particles,
    u_star: &[Vec3],
    corrected: &[Vec3],
    grad_b: &[Vec3],
    dt: f64,
    rho0: f64,
    ranks: &Ranks,
) -> f64 {
    // Fixed-block sums (reduce.rs): the same theta whatever the thread count, so that a
    // resumed run with other threads repeats the steps bit for bit.
    let [u_b, u_e, b_b, b_e, e_e] = ranks.sum_array(parts.len(), |i| {
        if parts.kind[i] != Kind::Fluid {
            return [0.0; 5];
        }
        let m = parts.mass[i];
        let (u, b) = (u_star[i], grad_b[i]);
        let e = corrected[i] - b;
        [
            m * u.dot(b),
            m * u.dot(e),
            m * b.dot(b),
            m * b.dot(e),
            m * e.dot(e),
        ]
    });
    let s = Sums {
        u_b,
        u_e,
        b_b,
        b_e,
        e_e,
    };
    let (a, b, c) = quadratic(s, dt / rho0);
    largest_non_increasing(a, b, c)
}

/// The corrector's gradient and its theta ([module doc](self)): `corrected` itself when it does
/// not add kinetic energy (gradient B is then not evaluated), else the blend with `grad_b()`.
pub fn corrector_gradient(
    parts: &Particles,
    u_star: &[Vec3],
    mut corrected: Vec<Vec3>,
    grad_b: impl FnOnce() -> Vec<Vec3>,
    dt: f64,
    rho0: f64,
    ranks: &Ranks,
) -> (Vec<Vec3>, f64) {
    let k = dt / rho0;
    let gain = ranks.sum(parts.len(), |i| {
        if parts.kind[i] != Kind::Fluid {
            return 0.0;
        }
        let du = corrected[i] * -k;
        parts.mass[i] * (u_star[i].dot(du) + 0.5 * du.length_squared())
    });
    if gain <= 0.0 {
        return (corrected, 1.0);
    }
    let b = grad_b();
    let theta = energy_stable_theta(parts, u_star, &corrected, &b, dt, rho0, ranks);
    blend(&mut corrected, &b, theta);
    (corrected, theta)
}

/// The blended gradient theta c + (1 - theta) d, in place of `corrected`.
pub fn blend(corrected: &mut [Vec3], grad_b: &[Vec3], theta: f64) {
    if theta >= 1.0 {
        return;
    }
    corrected
        .par_iter_mut()
        .zip(grad_b.par_iter())
        .with_min_len(1024)
        .for_each(|(c, &b)| *c = *c * theta + b * (1.0 - theta));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// dK evaluated directly for a set of velocities and gradients.
    fn dk(u: &[Vec3], c: &[Vec3], d: &[Vec3], theta: f64, k: f64) -> f64 {
        u.iter()
            .zip(c.iter().zip(d))
            .map(|(u, (c, d))| {
                let du = -(*c * theta + *d * (1.0 - theta)) * k;
                u.dot(du) + 0.5 * du.length_squared()
            })
            .sum()
    }

    fn fluid(n: usize) -> Particles {
        let mut p = Particles::default();
        for i in 0..n {
            p.push_fluid(Vec3::new(i as f64, 0.0, 0.0), Vec3::ZERO, 1000.0, 1.0);
        }
        p
    }

    /// A corrected gradient that removes the velocity keeps theta = 1; one that doubles it is
    /// blended with a gradient B that removes it, so that the energy does not grow, and the
    /// theta found is the largest such (dK(theta) = 0 to rounding).
    #[test]
    fn theta_is_the_largest_blend_that_does_not_add_energy() {
        let (dt, rho0) = (1e-3, 1000.0);
        let k = dt / rho0;
        let parts = fluid(3);
        let u = vec![
            Vec3::new(1.0, 0.0, 0.5),
            Vec3::new(-0.3, 0.0, 2.0),
            Vec3::new(0.2, 0.0, -1.0),
        ];
        let removes: Vec<Vec3> = u.iter().map(|u| *u / k).collect();
        let doubles: Vec<Vec3> = u.iter().map(|u| -*u / k).collect();
        assert_eq!(
            energy_stable_theta(&parts, &u, &removes, &doubles, dt, rho0, &Ranks::One),
            1.0
        );
        let t = energy_stable_theta(&parts, &u, &doubles, &removes, dt, rho0, &Ranks::One);
        assert!(t > 0.0 && t < 1.0, "theta {t}");
        assert!(dk(&u, &doubles, &removes, t, k).abs() < 1e-9, "dK at theta");
        assert!(
            dk(&u, &doubles, &removes, t + 1e-6, k) > 0.0,
            "not the largest"
        );
        let mut g = doubles.clone();
        blend(&mut g, &removes, t);
        let after: f64 = u
            .iter()
            .zip(&g)
            .map(|(u, g)| (*u - *g * k).length_squared())
            .sum();
        let before: f64 = u.iter().map(|u| u.length_squared()).sum();
        assert!(after <= before * (1.0 + 1e-12), "{after} > {before}");
    }

    /// Where both gradients add energy, theta minimises the gain.
    #[test]
    fn theta_minimises_the_gain_when_no_blend_removes_energy() {
        let (a, b, c) = (2.0, -1.0, 0.5); // dK > 0 on [0, 1], minimum at 0.25
        assert!((largest_non_increasing(a, b, c) - 0.25).abs() < 1e-12);
        assert_eq!(largest_non_increasing(0.0, 1.0, 0.5), 0.0);
    }
}
