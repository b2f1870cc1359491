//! Free-surface normals: the outward unit normal of a particle near the free surface, from the
//! renormalised gradient of its kernel sum (Marrone et al. 2010, CMAME 199). Used by the
//! tangential shifting in the free-surface zone (shifting.rs).

use crate::operators::PairContext;
use crate::Vec3;

/// Outward unit normal of row i from the renormalised kernel-sum gradient (Marrone et al.
/// 2010), n = -B_i^{-1} sum_j V_j grad_i W_ij / |...|, B_i = sum_j V_j (x_j - x_i) (x) grad_i W_ij
/// (the identity on y in 2D); None where B_i is near-singular or the sum vanishes. The kernel
/// gradients are recovered from the step's Laplacian coefficients `coeffs` (aligned with the
/// lists of `ctx`; `PairContext::for_volume_grad`).
pub fn surface_normal(ctx: &PairContext, coeffs: &[f32], i: usize, two_d: bool) -> Option<Vec3> {
    let mut b = glam::DMat3::ZERO;
    let mut s = Vec3::ZERO;
    ctx.for_volume_grad(i, coeffs, |_, d, _, f| {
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
    (l > 1e-12 / ctx.kernel.h()).then(|| -g / l)
}
