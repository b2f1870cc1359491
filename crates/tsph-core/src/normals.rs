//! Free-surface normals: the outward unit normal of a particle near the free surface, from the
//! renormalised gradient of its kernel sum (Marrone et al. 2010, CMAME 199). Used by the
//! tangential shifting in the free-surface zone (shifting.rs).

use crate::kernel::Kernel;
use crate::neighbours::NeighbourList;
use crate::particles::Particles;
use crate::Vec3;

/// Outward unit normal of row i from the renormalised kernel-sum gradient (Marrone et al.
/// 2010), n = -B_i^{-1} sum_j V_j grad_i W_ij / |...|, B_i = sum_j V_j (x_j - x_i) (x) grad_i W_ij
/// (the identity on y in 2D); None where B_i is near-singular or the sum vanishes.
pub fn surface_normal(
    parts: &Particles,
    nl: &NeighbourList,
    kernel: &Kernel,
    i: usize,
    two_d: bool,
) -> Option<Vec3> {
    let mut b = glam::DMat3::ZERO;
    let mut s = Vec3::ZERO;
    nl.for_pairs_apart(&parts.pos, i, 1e-12 * kernel.h(), |j, d, r| {
        let f = parts.mass[j] / parts.rho[j] * kernel.dw(r) / r;
        s += d * f;
        // (x_j - x_i) (x) grad_i W_ij = -d (x) d f
        b -= glam::DMat3::from_cols(d * (d.x * f), d * (d.y * f), d * (d.z * f));
    });
    if two_d {
        b.x_axis.y = 0.0;
        b.z_axis.y = 0.0;
        b.y_axis = Vec3::new(0.0, 1.0, 0.0);
    }
    let det = b.determinant();
    if !det.is_finite() || det.abs() <= 0.05 {
        return None;
    }
    let g = b.inverse() * s;
    let l = g.length();
    (l > 1e-12 / kernel.h()).then(|| -g / l)
}
