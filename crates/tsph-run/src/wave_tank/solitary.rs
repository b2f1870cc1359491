//! The solitary wave of the initial condition: the Boussinesq profile of Synolakis (1987, "The
//! runup of solitary waves", J. Fluid Mech. 185, 523-545) on still water of depth d,
//!
//!   eta(x) = H sech^2(gamma (x - x0) / d),   gamma = sqrt(3 H / (4 d)),
//!
//! with the depth-uniform horizontal velocity of the long wave, u = eta sqrt(g / d) along the
//! direction of travel (Synolakis 1987), and the vertical velocity that makes (u, w)
//! divergence-free over a flat bed, w = -(z - z_b) du/dx. That is the first-order w of Laitone
//! (1960, J. Fluid Mech. 9, 430-444),
//!
//!   w = s sqrt(3 g d) ((z - z_b) / d) (H / d)^(3/2) sech^2(theta) tanh(theta),
//!
//! theta = gamma (x - x0) / d, s = +1 towards +x, -1 towards -x. Starting from a divergence-free
//! field spares the first pressure solve a projection of the wave.

use tsph_core::Vec3;

/// A solitary wave of height `h` (m) on still water of depth `d` (m), crest at `x0` (m),
/// travelling along `sign` x (+1 or -1), under gravity `g` (m/s^2).
#[derive(Clone, Copy, Debug)]
pub struct Solitary {
    pub h: f64,
    pub d: f64,
    pub x0: f64,
    pub sign: f64,
    pub g: f64,
}

impl Solitary {
    /// gamma = sqrt(3 H / (4 d)) (-).
    pub fn gamma(&self) -> f64 {
        (3.0 * self.h / (4.0 * self.d)).sqrt()
    }

    /// theta = gamma (x - x0) / d (-).
    fn theta(&self, x: f64) -> f64 {
        self.gamma() * (x - self.x0) / self.d
    }

    /// Surface elevation above still water eta(x) = H sech^2(theta) (m).
    pub fn eta(&self, x: f64) -> f64 {
        let s = 1.0 / self.theta(x).cosh();
        self.h * s * s
    }

    /// Velocity (m/s) at `p` over a bed of height `z_b` there: u = sign eta sqrt(g / d),
    /// w = -(z - z_b) du/dx with du/dx = -2 sign sqrt(g / d) (gamma / d) eta tanh(theta).
    pub fn velocity(&self, p: Vec3, z_b: f64) -> Vec3 {
        let c = (self.g / self.d).sqrt();
        let eta = self.eta(p.x);
        let u = self.sign * eta * c;
        let du_dx = -2.0 * self.sign * c * (self.gamma() / self.d) * eta * self.theta(p.x).tanh();
        Vec3::new(u, 0.0, -(p.z - z_b).max(0.0) * du_dx)
    }

    /// Distance from the crest (m) beyond which eta < `fraction` H: sech^2(theta) = fraction,
    /// theta = arccosh(1 / sqrt(fraction)).
    pub fn half_width(&self, fraction: f64) -> f64 {
        (1.0 / fraction.sqrt()).acosh() * self.d / self.gamma()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wave() -> Solitary {
        Solitary {
            h: 0.045,
            d: 0.15,
            x0: 2.0,
            sign: -1.0,
            g: 9.81,
        }
    }

    #[test]
    fn the_profile_is_h_at_the_crest_and_h_over_20_at_l() {
        let w = wave();
        assert_eq!(w.eta(2.0), 0.045);
        // Synolakis' L = d arccosh(sqrt(20)) / gamma: eta = H / 20 there.
        let l = w.d * 20f64.sqrt().acosh() / w.gamma();
        assert!((w.eta(2.0 + l) / w.h - 0.05).abs() < 1e-12);
        assert!((w.half_width(0.05) - l).abs() < 1e-12);
        assert!((w.gamma() - (0.3f64 * 0.75).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn the_velocity_is_the_long_wave_one_and_divergence_free() {
        let w = wave();
        let zb = -0.15;
        let c = (9.81f64 / 0.15).sqrt();
        let u = w.velocity(Vec3::new(2.0, 0.0, -0.1), zb);
        assert!((u.x + 0.045 * c).abs() < 1e-12 && u.z.abs() < 1e-15);
        // du/dx + dw/dz = 0 by central differences, ahead of and behind the crest.
        let e = 1e-5;
        for x in [1.7, 2.2] {
            let p = Vec3::new(x, 0.0, -0.05);
            let dudx =
                (w.velocity(p + Vec3::X * e, zb).x - w.velocity(p - Vec3::X * e, zb).x) / (2.0 * e);
            let dwdz =
                (w.velocity(p + Vec3::Z * e, zb).z - w.velocity(p - Vec3::Z * e, zb).z) / (2.0 * e);
            assert!(dudx.abs() > 1e-2, "{dudx}");
            assert!((dudx + dwdz).abs() < 1e-6 * dudx.abs(), "{dudx} {dwdz}");
        }
        // Travelling towards -x: the water ahead of the crest (x < x0) rises, w > 0.
        assert!(w.velocity(Vec3::new(1.8, 0.0, -0.05), zb).z > 0.0);
        assert!(w.velocity(Vec3::new(2.2, 0.0, -0.05), zb).z < 0.0);
    }
}
