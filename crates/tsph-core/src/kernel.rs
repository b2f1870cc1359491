//! SPH smoothing kernels with compact support 2h.
//!
//! With q = r/h and sigma_d the d-dimensional normalisation:
//! - cubic spline (Monaghan 1992, Rep. Prog. Phys. 55):
//!   W = sigma_d / h^d * { 1 - 3/2 q^2 + 3/4 q^3 (0 <= q < 1); 1/4 (2 - q)^3 (1 <= q < 2); 0 },
//!   sigma_2 = 10/(7 pi), sigma_3 = 1/pi.
//! - Wendland C2 (Wendland 1995; Dehnen & Aly 2012, MNRAS 425), support 2h:
//!   W = sigma_d / h^d * (1 - q/2)^4 (2q + 1) (0 <= q < 2),
//!   sigma_2 = 7/(4 pi), sigma_3 = 21/(16 pi).
//!
//! `grad_w(r_vec)` returns grad_i W(|x_i - x_j|) for r_vec = x_i - x_j.

use crate::dim::Dim;
use crate::Vec3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Kernel family (case-file name in snake_case).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum KernelKind {
    CubicSpline,
    WendlandC2,
}

#[derive(Clone, Copy, Debug)]
pub struct Kernel {
    kind: KernelKind,
    h: f64,
    /// sigma_d / h^d
    norm: f64,
    /// sigma_d / h^(d+1)
    dnorm: f64,
    /// 1 / h
    inv_h: f64,
}

impl Kernel {
    pub fn new(kind: KernelKind, h: f64, dim: Dim) -> Kernel {
        let sigma = match (kind, dim) {
            (KernelKind::CubicSpline, Dim::Two) => 10.0 / (7.0 * PI),
            (KernelKind::CubicSpline, Dim::Three) => 1.0 / PI,
            (KernelKind::WendlandC2, Dim::Two) => 7.0 / (4.0 * PI),
            (KernelKind::WendlandC2, Dim::Three) => 21.0 / (16.0 * PI),
        };
        let d = dim.as_usize() as i32;
        Kernel {
            kind,
            h,
            norm: sigma / h.powi(d),
            dnorm: sigma / h.powi(d + 1),
            inv_h: 1.0 / h,
        }
    }

    /// Smoothing length h (m).
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Support radius 2h (m).
    pub fn support(&self) -> f64 {
        2.0 * self.h
    }

    /// W(r).
    ///
    /// Written without branches on q (neighbour distances are random, so a branch on q < 1
    /// mispredicts often in the pair loops): with (x)+ = max(x, 0), the cubic spline is
    /// sigma_d/h^d [ 1/4 (2 - q)+^3 - (1 - q)+^3 ], which is the piecewise form above
    /// (for q < 1: 1/4 (2 - q)^3 - (1 - q)^3 = 1 - 3/2 q^2 + 3/4 q^3).
    #[inline]
    pub fn w(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        match self.kind {
            KernelKind::CubicSpline => {
                let (a, b) = ((2.0 - q).max(0.0), (1.0 - q).max(0.0));
                self.norm * (0.25 * a * a * a - b * b * b)
            }
            KernelKind::WendlandC2 => {
                let a = (1.0 - 0.5 * q).max(0.0);
                let a2 = a * a;
                self.norm * (a2 * a2) * (2.0 * q + 1.0)
            }
        }
    }

    /// W(r_k) for a block of distances: the same values as [`Self::w`] one by one, in a loop
    /// over a fixed-size array that the compiler vectorises (two f64 lanes per instruction on
    /// x86_64 SSE2; the pair loops are bound by these multiplications and the square roots, not
    /// by memory).
    #[inline(always)]
    pub fn w_block<const N: usize>(&self, r: &[f64; N]) -> [f64; N] {
        let mut out = [0.0; N];
        match self.kind {
            KernelKind::CubicSpline => {
                for k in 0..N {
                    let q = r[k] * self.inv_h;
                    let (a, b) = ((2.0 - q).max(0.0), (1.0 - q).max(0.0));
                    out[k] = self.norm * (0.25 * a * a * a - b * b * b);
                }
            }
            KernelKind::WendlandC2 => {
                for k in 0..N {
                    let q = r[k] * self.inv_h;
                    let a = (1.0 - 0.5 * q).max(0.0);
                    let a2 = a * a;
                    out[k] = self.norm * (a2 * a2) * (2.0 * q + 1.0);
                }
            }
        }
        out
    }

    /// dW/dr(r_k) for a block of distances: [`Self::dw`] one by one, vectorised as
    /// [`Self::w_block`].
    #[inline(always)]
    pub fn dw_block<const N: usize>(&self, r: &[f64; N]) -> [f64; N] {
        let mut out = [0.0; N];
        match self.kind {
            KernelKind::CubicSpline => {
                for k in 0..N {
                    let q = r[k] * self.inv_h;
                    let (a, b) = ((2.0 - q).max(0.0), (1.0 - q).max(0.0));
                    out[k] = self.dnorm * (3.0 * b * b - 0.75 * a * a);
                }
            }
            KernelKind::WendlandC2 => {
                for k in 0..N {
                    let q = r[k] * self.inv_h;
                    let a = (1.0 - 0.5 * q).max(0.0);
                    out[k] = self.dnorm * (-5.0 * q) * (a * a * a);
                }
            }
        }
        out
    }

    /// The factor f_k with grad_i W = r_vec f_k ([`Self::grad_w`]: dW/dr / r, and 0 where
    /// r <= 1e-12 h) for a block of squared distances; also returns the distances r_k.
    #[inline(always)]
    pub fn grad_factor_block<const N: usize>(&self, r2: &[f64; N]) -> ([f64; N], [f64; N]) {
        let r = r2.map(f64::sqrt);
        let dw = self.dw_block(&r);
        let tiny = 1e-12 * self.h;
        let mut f = [0.0; N];
        for k in 0..N {
            f[k] = if r[k] <= tiny { 0.0 } else { dw[k] / r[k] };
        }
        (f, r)
    }

    /// dW/dr (<= 0). Branch-free as [`Self::w`]: the cubic spline's derivative is
    /// sigma_d/h^(d+1) [ -3/4 (2 - q)+^2 + 3 (1 - q)+^2 ] (for q < 1: -3 q + 9/4 q^2).
    #[inline]
    pub fn dw(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        match self.kind {
            KernelKind::CubicSpline => {
                let (a, b) = ((2.0 - q).max(0.0), (1.0 - q).max(0.0));
                self.dnorm * (3.0 * b * b - 0.75 * a * a)
            }
            KernelKind::WendlandC2 => {
                let a = (1.0 - 0.5 * q).max(0.0);
                self.dnorm * (-5.0 * q) * (a * a * a)
            }
        }
    }

    /// grad_i W_ij for r_vec = x_i - x_j (zero at r = 0).
    #[inline]
    pub fn grad_w(&self, r_vec: Vec3) -> Vec3 {
        let r = r_vec.length();
        if r <= 1e-12 * self.h {
            return Vec3::ZERO;
        }
        r_vec * (self.dw(r) / r)
    }

    /// r_vec . grad_i W_ij = r dW/dr (r = |r_vec|): the same value as
    /// `r_vec.dot(self.grad_w(r_vec))` without the division by r (zero at r = 0, where
    /// dW/dr = 0).
    #[inline]
    pub fn r_dot_grad_w(&self, r_vec: Vec3) -> f64 {
        let r = r_vec.length();
        r * self.dw(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice_sum(kernel: &Kernel, dim: Dim, dx: f64, offset: Vec3) -> (f64, Vec3, f64) {
        // sum_j W dx^d, sum_j grad W dx^d, and sum_j (x_j - x_i) x grad W dx^d (trace / d)
        let n = (kernel.support() / dx).ceil() as i64 + 1;
        let vol = dim.cell_volume(dx);
        let (mut s, mut g, mut m) = (0.0, Vec3::ZERO, 0.0);
        let ny = if dim == Dim::Three { n } else { 0 };
        for i in -n..=n {
            for j in -ny..=ny {
                for k in -n..=n {
                    let xj = Vec3::new(i as f64, j as f64, k as f64) * dx;
                    let r = offset - xj;
                    s += kernel.w(r.length()) * vol;
                    let gw = kernel.grad_w(r);
                    g += gw * vol;
                    m += -(r.dot(gw)) * vol;
                }
            }
        }
        (s, g, m / dim.as_usize() as f64)
    }

    #[test]
    fn kernels_are_normalised_on_a_lattice() {
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            for dim in [Dim::Two, Dim::Three] {
                let dx = 0.01;
                // Recommended smoothing lengths: h/dx = 1.3 (cubic spline), 1.5 (Wendland C2).
                let h_over_dx = if kind == KernelKind::CubicSpline {
                    1.3
                } else {
                    1.5
                };
                let k = Kernel::new(kind, h_over_dx * dx, dim);
                let (s, g, m) = lattice_sum(&k, dim, dx, Vec3::ZERO);
                // Lattice sums are not exact: at these h/dx they are within 1.2 % of 1 (cubic
                // spline 2D: sum 0.9999, moment 1.0105; 3D: 0.9973, 0.9935).
                assert!((s - 1.0).abs() < 1.2e-2, "{kind:?} {dim:?}: sum W = {s}");
                assert!(
                    g.length() < 1e-10 / dx,
                    "{kind:?} {dim:?}: sum grad W = {g}"
                );
                // First-moment consistency: sum (x_j - x_i) (x) grad W = identity.
                assert!((m - 1.0).abs() < 1.2e-2, "{kind:?} {dim:?}: moment = {m}");
            }
        }
    }

    #[test]
    fn kernel_integrates_to_one_continuously() {
        // Fine quadrature of the radial integral: int W dV = 1 exactly for the analytic kernel.
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            let h = 1.0;
            let n = 20000;
            let dr = 2.0 * h / n as f64;
            let k2 = Kernel::new(kind, h, Dim::Two);
            let k3 = Kernel::new(kind, h, Dim::Three);
            let (mut i2, mut i3) = (0.0, 0.0);
            for s in 0..n {
                let r = (s as f64 + 0.5) * dr;
                i2 += k2.w(r) * 2.0 * PI * r * dr;
                i3 += k3.w(r) * 4.0 * PI * r * r * dr;
            }
            assert!((i2 - 1.0).abs() < 1e-6, "{kind:?} 2D: {i2}");
            assert!((i3 - 1.0).abs() < 1e-6, "{kind:?} 3D: {i3}");
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        for kind in [KernelKind::CubicSpline, KernelKind::WendlandC2] {
            let k = Kernel::new(kind, 0.7, Dim::Three);
            for s in 1..40 {
                let r = s as f64 * 0.035;
                let e = 1e-6;
                let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
                assert!(
                    (fd - k.dw(r)).abs() < 1e-6 * k.dnorm.max(1.0),
                    "{kind:?} r={r}"
                );
            }
            assert_eq!(k.w(1.4), 0.0);
            assert_eq!(k.dw(1.5), 0.0);
        }
    }
}
