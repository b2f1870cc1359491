//! SPH operators of the stabilized ISPH method (Asai et al. 2012, J. Appl. Math. 139583), over
//! CSR neighbour lists; r_ij = x_i - x_j, grad W_ij = grad_i W(|r_ij|), V_j = m_j / rho_j.
//!
//! - density:      rho_i = m_i W(0) + sum_j m_j W_ij
//! - div r:        sum_j V_j (x_j - x_i) . grad W_ij          (= d for full support)
//! - gradient A:   <div u>_i = (1/rho_i) sum_j m_j (u_j - u_i) . grad W_ij
//! - gradient B:   <grad p>_i = rho_i sum_j m_j (p_j/rho_j^2 + p_i/rho_i^2) grad W_ij
//! - corrected gradient (the corrector's pressure gradient):
//!   <grad p>_i = B_i^{-1} sum_j V_j (p_j - p_i) grad W_ij,
//!   B_i = sum_j V_j (x_j - x_i) (x) grad W_ij (Bonet & Lok 1999, CMAME 180), exact for linear
//!   fields on any particle arrangement, also where the support is truncated by the free surface
//! - Laplacian:    <lap phi>_i = sum_j L_ij (phi_i - phi_j),
//!   L_ij = m_j (rho_i + rho_j)/(rho_i rho_j) (r_ij . grad W_ij)/(r_ij^2 + eta^2),
//!   eta^2 = 1e-4 h^2   (L_ij <= 0)
//!
//! Each operator evaluates the rows of the particles that have a neighbour list (the fluid) and
//! returns zero elsewhere. Wall particles enter as neighbours with their virtual-marker values.

use crate::kernel::Kernel;
use crate::neighbours::NeighbourList;
use crate::particles::Particles;
use crate::Vec3;
use rayon::prelude::*;

/// Summation density of row i with neighbours `nb`: m_i W(0) + sum_j m_j W_ij (in the order of
/// `nb`), or `rho[i]` for an empty row. Shared by [`PairContext::density`] and the neighbour-list
/// build, which sums it while the row is in cache (the same value bit for bit).
#[inline]
pub fn density_row(
    pos: &[Vec3],
    mass: &[f64],
    rho: &[f64],
    kernel: &Kernel,
    i: usize,
    nb: &[u32],
) -> f64 {
    if nb.is_empty() {
        return rho[i];
    }
    let xi = pos[i];
    let mut s = mass[i] * kernel.w(0.0);
    // Blocks of PAIR_BLOCK pairs: gather the distances, evaluate the kernel on the block
    // (vectorised, `Kernel::w_block`), then add in pair order (the sum of the pair-by-pair
    // loop, bit for bit).
    for blk in nb.chunks(PAIR_BLOCK) {
        let (mut r, mut m) = ([0.0; PAIR_BLOCK], [0.0; PAIR_BLOCK]);
        for (k, &j) in blk.iter().enumerate() {
            let j = j as usize;
            r[k] = (xi - pos[j]).length_squared();
            m[k] = mass[j];
        }
        let w = kernel.w_block(&r.map(f64::sqrt));
        for k in 0..blk.len() {
            s += m[k] * w[k];
        }
    }
    s
}

/// Pairs per block of the vectorised kernel evaluations.
const PAIR_BLOCK: usize = 8;

/// m_j (dW/dr)/r of a pair, recovered from its Laplacian coefficient l = L_ij, r2 = |r_ij|^2
/// and the two densities: L_ij = m_j (rho_i + rho_j)/(rho_i rho_j) r dW/dr/(r^2 + eta^2) gives
///   m_j (dW/dr)/r = L_ij (r^2 + eta^2) rho_i rho_j / ((rho_i + rho_j) r^2),
/// so that m_j grad W_ij = r_ij * this. One division per pair instead of the square root, the
/// kernel derivative and the division of evaluating the kernel gradient again (gradient B on
/// the 1M bench 129 -> 92 ms, docs/performance.md); the same value to the f32 rounding of
/// L_ij (relative 6e-8). Zero for coincident particles (r <= 1e-12 h), as [`Kernel::grad_w`].
#[inline]
pub fn mass_grad_factor(l: f32, r2: f64, eta2: f64, rho_i: f64, rho_j: f64) -> f64 {
    if r2 <= 1e-20 * eta2 {
        return 0.0;
    }
    l as f64 * (r2 + eta2) * (rho_i * rho_j) / ((rho_i + rho_j) * r2)
}

/// Read-only view of what every pair sum needs.
#[derive(Clone, Copy)]
pub struct PairContext<'a> {
    pub pos: &'a [Vec3],
    pub mass: &'a [f64],
    pub rho: &'a [f64],
    pub nl: &'a NeighbourList,
    pub kernel: &'a Kernel,
}

impl<'a> PairContext<'a> {
    /// The pair sums over `parts` with the neighbour lists `nl`.
    pub fn of(parts: &'a Particles, nl: &'a NeighbourList, kernel: &'a Kernel) -> Self {
        PairContext {
            pos: &parts.pos,
            mass: &parts.mass,
            rho: &parts.rho,
            nl,
            kernel,
        }
    }

    /// Map every row i with `f(i, neighbours)`; rows without neighbours still call `f` (it sees an
    /// empty slice).
    fn rows<T: Send>(&self, f: impl Fn(usize, &[u32]) -> T + Sync) -> Vec<T> {
        (0..self.pos.len())
            .into_par_iter()
            .with_min_len(256)
            .map(|i| f(i, self.nl.of(i)))
            .collect()
    }

    /// Summation density (only rows with neighbours; other rows keep `rho`).
    pub fn density(&self) -> Vec<f64> {
        self.rows(|i, nb| density_row(self.pos, self.mass, self.rho, self.kernel, i, nb))
    }

    /// Position divergence div r (free-surface indicator).
    pub fn div_r(&self) -> Vec<f64> {
        self.rows(|i, nb| {
            let xi = self.pos[i];
            let mut s = 0.0;
            for &j in nb {
                let j = j as usize;
                let r = xi - self.pos[j];
                s -= self.mass[j] / self.rho[j] * self.kernel.r_dot_grad_w(r);
            }
            s
        })
    }

    /// Gradient A applied as a divergence: (1/rho_i) sum_j m_j (u_j - u_i) . grad W_ij, with
    /// the kernel gradients recovered from the step's Laplacian coefficients `coeffs`
    /// ([`Self::laplacian_coefficients`], aligned with the lists; see [`mass_grad_factor`]).
    pub fn divergence(&self, coeffs: &[f32], u: &[Vec3]) -> Vec<f64> {
        assert_eq!(coeffs.len(), self.nl.idx.len());
        self.rows(|i, nb| {
            let ui = u[i];
            let mut s = 0.0;
            self.for_mass_grad(i, nb, coeffs, |j, d, mf| s += (u[j] - ui).dot(d) * mf);
            s / self.rho[i]
        })
    }

    /// Gradient B: rho_i sum_j m_j (phi_j/rho_j^2 + phi_i/rho_i^2) grad W_ij, the kernel
    /// gradients recovered from `coeffs` as in [`Self::divergence`].
    pub fn gradient_b(&self, coeffs: &[f32], phi: &[f64]) -> Vec<Vec3> {
        assert_eq!(coeffs.len(), self.nl.idx.len());
        self.rows(|i, nb| self.gradient_b_row(i, nb, coeffs, phi))
    }

    /// Gradient B of row i with neighbours `nb` ([`Self::gradient_b`]).
    fn gradient_b_row(&self, i: usize, nb: &[u32], coeffs: &[f32], phi: &[f64]) -> Vec3 {
        let a = |k: usize| phi[k] / (self.rho[k] * self.rho[k]);
        let ai = a(i);
        let mut s = Vec3::ZERO;
        self.for_mass_grad(i, nb, coeffs, |j, d, mf| s += d * (mf * (a(j) + ai)));
        s * self.rho[i]
    }

    /// Pressure gradient of the corrector for every row: [`Self::corrected_gradient`] with the
    /// neighbours j with `include(j)`, or gradient B over all neighbours where B_i is
    /// near-singular. One pass.
    pub fn corrected_gradients(
        &self,
        coeffs: &[f32],
        phi: &[f64],
        two_d: bool,
        include: impl Fn(usize) -> bool + Sync,
    ) -> Vec<Vec3> {
        assert_eq!(coeffs.len(), self.nl.idx.len());
        self.rows(|i, nb| {
            if nb.is_empty() {
                return Vec3::ZERO;
            }
            self.corrected_gradient(i, coeffs, phi, two_d, &include)
                .unwrap_or_else(|| self.gradient_b_row(i, nb, coeffs, phi))
        })
    }

    /// Kernel-gradient-corrected gradient of phi at row i (Bonet & Lok 1999),
    /// B_i^{-1} sum_j V_j (phi_j - phi_i) grad W_ij with B_i = sum_j V_j (x_j - x_i) (x) grad W_ij
    /// over the neighbours j with `include(j)` (the identity on y in 2D, where the particles all
    /// have y = 0); None where B_i is near-singular (det <= 0.05: too few neighbours to fit a
    /// gradient). The kernel gradients are recovered from `coeffs` as in [`Self::divergence`],
    /// V_j grad W_ij = (m_j grad W_ij) / rho_j.
    pub fn corrected_gradient(
        &self,
        i: usize,
        coeffs: &[f32],
        phi: &[f64],
        two_d: bool,
        include: impl Fn(usize) -> bool,
    ) -> Option<Vec3> {
        let (xi, ri, pi) = (self.pos[i], self.rho[i], phi[i]);
        let eta2 = self.eta2();
        let row = &coeffs[self.nl.off[i]..self.nl.off[i + 1]];
        // grad W_ij is parallel to r_ij = d, so B = -sum_j V_j (dW/dr / r) d (x) d is symmetric:
        // six sums. V_j (dW/dr)/r = (m_j (dW/dr)/r) / rho_j = L_ij (r^2 + eta^2) rho_i /
        // ((rho_i + rho_j) r^2) (mass_grad_factor without the rho_j, one division per pair).
        let (mut xx, mut xy, mut xz, mut yy, mut yz, mut zz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut g = Vec3::ZERO;
        for (&j, &l) in self.nl.of(i).iter().zip(row) {
            let j = j as usize;
            if !include(j) {
                continue;
            }
            let d = xi - self.pos[j];
            let r2 = d.length_squared();
            if r2 <= 1e-20 * eta2 {
                continue;
            }
            let v = l as f64 * (r2 + eta2) * ri / ((ri + self.rho[j]) * r2);
            let (vx, vy, vz) = (v * d.x, v * d.y, v * d.z);
            xx += vx * d.x;
            xy += vx * d.y;
            xz += vx * d.z;
            yy += vy * d.y;
            yz += vy * d.z;
            zz += vz * d.z;
            g += Vec3::new(vx, vy, vz) * (phi[j] - pi);
        }
        if two_d {
            (xy, yy, yz) = (0.0, -1.0, 0.0);
        }
        // B = -[[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]] (symmetric, so B^T = B), and
        // g = B^T grad phi.
        let b = -glam::DMat3::from_cols(
            Vec3::new(xx, xy, xz),
            Vec3::new(xy, yy, yz),
            Vec3::new(xz, yz, zz),
        );
        let det = b.determinant();
        if det.is_nan() || det.abs() <= 0.05 {
            return None;
        }
        Some(b.inverse() * g)
    }

    /// Call `f(j, r_ij, m_j (dW/dr)/r)` for the pairs of row i, in order, so that
    /// m_j grad W_ij = r_ij * factor ([`mass_grad_factor`]).
    #[inline]
    pub(crate) fn for_mass_grad(
        &self,
        i: usize,
        nb: &[u32],
        coeffs: &[f32],
        mut f: impl FnMut(usize, Vec3, f64),
    ) {
        let (xi, ri) = (self.pos[i], self.rho[i]);
        let eta2 = self.eta2();
        let row = &coeffs[self.nl.off[i]..self.nl.off[i + 1]];
        for (&j, &l) in nb.iter().zip(row) {
            let j = j as usize;
            let d = xi - self.pos[j];
            f(
                j,
                d,
                mass_grad_factor(l, d.length_squared(), eta2, ri, self.rho[j]),
            );
        }
    }

    /// Call `f(j, r_ij, r_ij^2, V_j (dW/dr)/r)` for the pairs of row i apart by more than
    /// 1e-12 h, in order, so that V_j grad W_ij = r_ij * factor with V_j = m_j / rho_j: the
    /// factor of [`mass_grad_factor`] over rho_j in one division,
    /// L_ij (r^2 + eta^2) rho_i / ((rho_i + rho_j) r^2).
    #[inline]
    pub(crate) fn for_volume_grad(
        &self,
        i: usize,
        coeffs: &[f32],
        mut f: impl FnMut(usize, Vec3, f64, f64),
    ) {
        let (xi, ri) = (self.pos[i], self.rho[i]);
        let eta2 = self.eta2();
        let row = &coeffs[self.nl.off[i]..self.nl.off[i + 1]];
        for (&j, &l) in self.nl.of(i).iter().zip(row) {
            let j = j as usize;
            let d = xi - self.pos[j];
            let r2 = d.length_squared();
            if r2 <= 1e-20 * eta2 {
                continue;
            }
            f(
                j,
                d,
                r2,
                l as f64 * (r2 + eta2) * ri / ((ri + self.rho[j]) * r2),
            );
        }
    }

    /// eta^2 = 1e-4 h^2 of the Laplacian (method.md).
    #[inline]
    pub(crate) fn eta2(&self) -> f64 {
        1e-4 * self.kernel.h() * self.kernel.h()
    }

    /// The Laplacian coefficient L_ij (<= 0) for the pair (i, j), evaluated as
    /// m_j (rho_i + rho_j) r dW/dr / (rho_i rho_j (r^2 + eta^2)) (r_ij . grad W_ij = r dW/dr):
    /// one division instead of four, the same value to round-off.
    #[inline]
    pub fn laplacian_coefficient(&self, i: usize, j: usize) -> f64 {
        let r = self.pos[i] - self.pos[j];
        let eta2 = self.eta2();
        let (ri, rj) = (self.rho[i], self.rho[j]);
        self.mass[j] * (ri + rj) * self.kernel.r_dot_grad_w(r)
            / (ri * rj * (r.length_squared() + eta2))
    }

    /// L_ij for every pair of the neighbour lists, aligned with `nl.idx`, in single precision:
    /// computed once per step and shared by the viscous term and the PPE matrix
    /// (`ppe.rs`), which would otherwise evaluate the kernel gradient of every pair twice.
    /// Written in place into one vector of the final size (no second copy at the peak).
    pub fn laplacian_coefficients(&self) -> Vec<f32> {
        self.laplacian_coefficients_into(Vec::new())
    }

    /// [`Self::laplacian_coefficients`] written into `buffer` (the previous step's, so the
    /// ~4 B per pair are not allocated and faulted in again every step).
    pub fn laplacian_coefficients_into(&self, buffer: Vec<f32>) -> Vec<f32> {
        let nl = self.nl;
        let n = self.pos.len();
        let mut out = buffer;
        out.clear();
        out.resize(nl.idx.len(), 0.0);
        // Fixed blocks of rows; each block owns the contiguous slice of its pairs.
        const ROWS: usize = 1024;
        let mut slices = Vec::with_capacity(n.div_ceil(ROWS));
        let mut rest: &mut [f32] = &mut out;
        for b in 0..n.div_ceil(ROWS) {
            let (a, e) = (b * ROWS, ((b + 1) * ROWS).min(n));
            let (head, tail) = rest.split_at_mut(nl.off[e] - nl.off[a]);
            slices.push((a, e, head));
            rest = tail;
        }
        slices.into_par_iter().for_each(|(a, e, out)| {
            let base = nl.off[a];
            for i in a..e {
                let row = &mut out[nl.off[i] - base..nl.off[i + 1] - base];
                self.laplacian_row(i, nl.of(i), row);
            }
        });
        out
    }

    /// Row i of [`Self::laplacian_coefficients`]: [`Self::laplacian_coefficient`] for every
    /// neighbour, the same expression evaluated on blocks of PAIR_BLOCK pairs (square roots,
    /// kernel derivatives and divisions vectorised): the same values bit for bit.
    #[inline]
    fn laplacian_row(&self, i: usize, nb: &[u32], out: &mut [f32]) {
        let xi = self.pos[i];
        let ri = self.rho[i];
        let eta2 = self.eta2();
        for (blk, o) in nb.chunks(PAIR_BLOCK).zip(out.chunks_mut(PAIR_BLOCK)) {
            // Unused lanes: r = 0, rho = m = 1 (finite, never stored).
            let (mut r2, mut rj, mut mj) =
                ([0.0; PAIR_BLOCK], [1.0; PAIR_BLOCK], [1.0; PAIR_BLOCK]);
            for (k, &j) in blk.iter().enumerate() {
                let j = j as usize;
                r2[k] = (xi - self.pos[j]).length_squared();
                rj[k] = self.rho[j];
                mj[k] = self.mass[j];
            }
            let r = r2.map(f64::sqrt);
            let dw = self.kernel.dw_block(&r);
            let mut l = [0.0; PAIR_BLOCK];
            for k in 0..PAIR_BLOCK {
                l[k] = mj[k] * (ri + rj[k]) * (r[k] * dw[k]) / (ri * rj[k] * (r2[k] + eta2));
            }
            for (o, &l) in o.iter_mut().zip(&l) {
                *o = l as f32;
            }
        }
    }

    /// Row i of the Laplacian of a vector field (viscous term) from precomputed coefficients
    /// ([`Self::laplacian_coefficients`]): sum_j L_ij (u_i - u_j).
    #[inline]
    pub fn laplacian_vec_at(&self, i: usize, coeffs: &[f32], u: &[Vec3]) -> Vec3 {
        let base = self.nl.off[i];
        let mut s = Vec3::ZERO;
        for (k, &j) in self.nl.of(i).iter().enumerate() {
            s += (u[i] - u[j as usize]) * coeffs[base + k] as f64;
        }
        s
    }

    /// Laplacian of a vector field (viscous term) from precomputed coefficients.
    pub fn laplacian_vec_with(&self, coeffs: &[f32], u: &[Vec3]) -> Vec<Vec3> {
        assert_eq!(coeffs.len(), self.nl.idx.len());
        self.rows(|i, _| self.laplacian_vec_at(i, coeffs, u))
    }

    /// Laplacian of a scalar field.
    pub fn laplacian(&self, phi: &[f64]) -> Vec<f64> {
        self.rows(|i, nb| {
            let mut s = 0.0;
            for &j in nb {
                let j = j as usize;
                s += (phi[i] - phi[j]) * self.laplacian_coefficient(i, j);
            }
            s
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dim::Dim;
    use crate::kernel::KernelKind;
    use crate::neighbours::CellGrid;

    struct Lattice {
        pos: Vec<Vec3>,
        mass: Vec<f64>,
        rho: Vec<f64>,
        nl: NeighbourList,
        kernel: Kernel,
        interior: Vec<usize>,
    }

    /// A regular lattice of n^d particles, spacing dx, unit density; `interior` are particles
    /// with full kernel support.
    fn lattice(dim: Dim, n: i64, dx: f64) -> Lattice {
        let kernel = Kernel::new(KernelKind::CubicSpline, 1.3 * dx, dim);
        let ny = if dim == Dim::Three { n } else { 1 };
        let mut raw = Vec::new();
        for k in 0..n {
            for j in 0..ny {
                for i in 0..n {
                    raw.push(Vec3::new(i as f64, j as f64, k as f64) * dx);
                }
            }
        }
        let perm = CellGrid::sort_order(&raw, kernel.support(), dim);
        let pos: Vec<Vec3> = perm.iter().map(|&i| raw[i]).collect();
        let grid = CellGrid::build(&pos, kernel.support(), dim);
        let nl = NeighbourList::build(&grid, &pos, kernel.support(), |_| true);
        let vol = dim.cell_volume(dx);
        let margin = kernel.support() + 1e-9;
        let hi = (n - 1) as f64 * dx;
        let inside = |v: f64| v >= margin && v <= hi - margin;
        let interior = (0..pos.len())
            .filter(|&i| {
                let x = pos[i];
                inside(x.x) && inside(x.z) && (dim == Dim::Two || inside(x.y))
            })
            .collect();
        let m = pos.len();
        Lattice {
            pos,
            mass: vec![vol; m],
            rho: vec![1.0; m],
            nl,
            kernel,
            interior,
        }
    }

    impl Lattice {
        fn ctx(&self) -> PairContext<'_> {
            PairContext {
                pos: &self.pos,
                mass: &self.mass,
                rho: &self.rho,
                nl: &self.nl,
                kernel: &self.kernel,
            }
        }
    }

    #[test]
    fn operators_on_analytic_fields() {
        for dim in [Dim::Two, Dim::Three] {
            let dx = 0.1;
            let l = lattice(dim, if dim == Dim::Two { 20 } else { 12 }, dx);
            assert!(!l.interior.is_empty());
            let d = dim.as_usize() as f64;
            let c = l.ctx();
            // Density of a unit-density lattice (kernel sum): 1 within the lattice sum error.
            let rho = c.density();
            // div r = d in the interior.
            let divr = c.div_r();
            // Linear velocity u = (x + 2z, 3y, -z): div u = 1 + 3 - 1 (3D), 1 - 1 (2D).
            let u: Vec<Vec3> = l
                .pos
                .iter()
                .map(|x| Vec3::new(x.x + 2.0 * x.z, 3.0 * x.y, -x.z))
                .collect();
            let coeffs = c.laplacian_coefficients();
            let divu = c.divergence(&coeffs, &u);
            let exact_div = if dim == Dim::Three { 3.0 } else { 0.0 };
            // Gradient of p = 2x - z + 1 (gradient B is first-order consistent only with the
            // symmetric correction; on a lattice it is exact up to the kernel-sum error).
            let p: Vec<f64> = l.pos.iter().map(|x| 2.0 * x.x - x.z + 1.0).collect();
            let gp = c.gradient_b(&coeffs, &p);
            // Laplacian of phi = x^2 + y^2 + z^2: 2d.
            let phi: Vec<f64> = l.pos.iter().map(|x| x.length_squared()).collect();
            let lap = c.laplacian(&phi);
            for &i in &l.interior {
                assert!((rho[i] - 1.0).abs() < 5e-3, "{dim:?} rho {}", rho[i]);
                // Lattice moment error of the cubic spline at h/dx = 1.3 is about 1 % (kernel.rs).
                assert!(
                    (divr[i] - d).abs() < 1.2e-2 * d,
                    "{dim:?} div r {}",
                    divr[i]
                );
                // First-moment error (about 1 %) times the velocity gradients (sum of magnitudes 5).
                assert!(
                    (divu[i] - exact_div).abs() < 1.2e-2 * 5.0,
                    "{dim:?} div u {}",
                    divu[i]
                );
                // Gradient B of a linear field has a zeroth-order error 2 p_i sum grad W (zero
                // on a lattice) plus the first-moment error.
                let g = Vec3::new(2.0, 0.0, -1.0);
                assert!(
                    (gp[i] - g).length() < 1.2e-2 * g.length(),
                    "{dim:?} grad p {}",
                    gp[i]
                );
                assert!(
                    (lap[i] - 2.0 * d).abs() < 2e-2 * 2.0 * d,
                    "{dim:?} lap {}",
                    lap[i]
                );
            }
            // Vector Laplacian of u = (x^2, 0, z^2) = (2, 0, 2).
            let uq: Vec<Vec3> = l
                .pos
                .iter()
                .map(|x| Vec3::new(x.x * x.x, 0.0, x.z * x.z))
                .collect();
            let lv = c.laplacian_vec_with(&c.laplacian_coefficients(), &uq);
            for &i in &l.interior {
                assert!(
                    (lv[i] - Vec3::new(2.0, 0.0, 2.0)).length() < 0.05,
                    "{dim:?} {}",
                    lv[i]
                );
            }
        }
    }

    /// Divergence and gradient B from the Laplacian coefficients equal the pair sums with the
    /// kernel gradient evaluated directly, to the f32 rounding of L_ij, also with jittered
    /// positions, unequal densities and masses and a coincident pair.
    #[test]
    fn gradients_from_the_laplacian_coefficients_match_the_kernel_gradient() {
        let mut l = lattice(Dim::Three, 10, 0.1);
        let n = l.pos.len();
        for i in 0..n {
            let s = i as f64;
            l.pos[i] += Vec3::new((s * 0.7).sin(), (s * 1.3).cos(), (s * 2.1).sin()) * 0.02;
            l.rho[i] = 1.0 + 0.05 * (s * 0.37).sin();
            l.mass[i] *= 1.0 + 0.1 * (s * 0.11).cos();
        }
        l.pos[1] = l.pos[0];
        // The cell grid wants the particles sorted by cell.
        let order = CellGrid::sort_order(&l.pos, l.kernel.support(), Dim::Three);
        l.pos = order.iter().map(|&i| l.pos[i]).collect();
        l.rho = order.iter().map(|&i| l.rho[i]).collect();
        l.mass = order.iter().map(|&i| l.mass[i]).collect();
        let grid = CellGrid::build(&l.pos, l.kernel.support(), Dim::Three);
        l.nl = NeighbourList::build(&grid, &l.pos, l.kernel.support(), |_| true);
        let c = l.ctx();
        let u: Vec<Vec3> = l
            .pos
            .iter()
            .map(|x| Vec3::new(x.y.sin(), x.x * x.z, x.x - 2.0 * x.y))
            .collect();
        let p: Vec<f64> = l.pos.iter().map(|x| 1e4 * (1.0 + x.z * x.x)).collect();
        let coeffs = c.laplacian_coefficients();
        let (div, gp) = (c.divergence(&coeffs, &u), c.gradient_b(&coeffs, &p));
        let mut checked = 0;
        for i in 0..n {
            let (mut d_ref, mut g_ref, mut d_abs, mut g_abs) = (0.0, Vec3::ZERO, 0.0, 0.0);
            for &j in l.nl.of(i) {
                let j = j as usize;
                let gw = l.kernel.grad_w(l.pos[i] - l.pos[j]) * l.mass[j];
                let t = (u[j] - u[i]).dot(gw);
                d_ref += t;
                d_abs += t.abs();
                let g = gw * (p[j] / (l.rho[j] * l.rho[j]) + p[i] / (l.rho[i] * l.rho[i]));
                g_ref += g;
                g_abs += g.length();
            }
            let (d_ref, g_ref) = (d_ref / l.rho[i], g_ref * l.rho[i]);
            let (d_abs, g_abs) = (d_abs / l.rho[i], g_abs * l.rho[i]);
            assert!(div[i].is_finite() && gp[i].is_finite());
            // Each pair term carries the f32 rounding of L_ij (2^-24) and a few f64 roundings.
            assert!((div[i] - d_ref).abs() <= 1e-7 * d_abs + 1e-300, "{i}");
            assert!((gp[i] - g_ref).length() <= 1e-7 * g_abs + 1e-300, "{i}");
            checked += l.nl.of(i).len();
        }
        assert!(checked > 20 * n, "{checked}");
    }

    /// The corrected gradient is exact (to the f32 rounding of L_ij) for a linear field on a
    /// jittered block with unequal densities, also in the rows at the block's faces, whose
    /// support is cut as at a free surface, and with half the neighbours left out by `include`;
    /// gradient B is not (it is off by O(1) at the faces).
    #[test]
    fn the_corrected_gradient_is_exact_for_linear_fields_on_any_arrangement() {
        for dim in [Dim::Two, Dim::Three] {
            let mut l = lattice(dim, 10, 0.1);
            let n = l.pos.len();
            for i in 0..n {
                let s = i as f64;
                let y = if dim == Dim::Three {
                    (s * 1.3).cos()
                } else {
                    0.0
                };
                l.pos[i] += Vec3::new((s * 0.7).sin(), y, (s * 2.1).sin()) * 0.02;
                l.rho[i] = 1.0 + 0.05 * (s * 0.37).sin();
            }
            let order = CellGrid::sort_order(&l.pos, l.kernel.support(), dim);
            l.pos = order.iter().map(|&i| l.pos[i]).collect();
            l.rho = order.iter().map(|&i| l.rho[i]).collect();
            let grid = CellGrid::build(&l.pos, l.kernel.support(), dim);
            l.nl = NeighbourList::build(&grid, &l.pos, l.kernel.support(), |_| true);
            let c = l.ctx();
            let two_d = dim == Dim::Two;
            let slope = if two_d {
                Vec3::new(3.0e3, 0.0, -9.81e3)
            } else {
                Vec3::new(3.0e3, -2.0e3, -9.81e3)
            };
            let p: Vec<f64> = l.pos.iter().map(|x| 5e3 + slope.dot(*x)).collect();
            let coeffs = c.laplacian_coefficients();
            let all = c.corrected_gradients(&coeffs, &p, two_d, |_| true);
            let half = c.corrected_gradients(&coeffs, &p, two_d, |j| j % 2 == 0);
            let gb = c.gradient_b(&coeffs, &p);
            let (mut exact, mut worst_b) = (0, 0.0f64);
            for i in 0..n {
                if c.corrected_gradient(i, &coeffs, &p, two_d, |_| true)
                    .is_none()
                {
                    continue;
                }
                exact += 1;
                assert!(
                    (all[i] - slope).length() < 1e-5 * slope.length(),
                    "{dim:?} {i}: {}",
                    all[i]
                );
                if c.corrected_gradient(i, &coeffs, &p, two_d, |j| j % 2 == 0)
                    .is_some()
                {
                    assert!(
                        (half[i] - slope).length() < 1e-5 * slope.length(),
                        "{dim:?} {i}"
                    );
                }
                worst_b = worst_b.max((gb[i] - slope).length() / slope.length());
            }
            assert!(exact > n * 9 / 10, "{dim:?}: {exact} of {n} rows fitted");
            assert!(
                worst_b > 0.3,
                "{dim:?}: gradient B off by at most {worst_b}"
            );
        }
    }

    #[test]
    fn laplacian_coefficients_are_negative_and_symmetric() {
        let l = lattice(Dim::Three, 6, 0.1);
        let c = l.ctx();
        for i in 0..l.pos.len() {
            for &j in l.nl.of(i) {
                let (a, b) = (
                    c.laplacian_coefficient(i, j as usize),
                    c.laplacian_coefficient(j as usize, i),
                );
                assert!(a < 0.0);
                assert!((a - b).abs() < 1e-12 * a.abs());
            }
        }
    }
}
