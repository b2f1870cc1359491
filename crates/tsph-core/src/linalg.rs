//! Krylov solvers for the pressure Poisson equation, parallel and bit-reproducible (all
//! reductions go through [`crate::reduce`]).
//!
//! - [`bicgstab`]: right-preconditioned BiCGSTAB (van der Vorst 1992, SIAM J. Sci. Stat. Comput.
//!   13), for the non-symmetric system that couples wall (virtual-marker) rows to fluid rows;
//!   the preconditioner is [`Jacobi`] or the multigrid of `multigrid/`.
//! - [`cg`]: Jacobi-preconditioned conjugate gradients (Hestenes & Stiefel 1952) for SPD systems.
//!
//! Both start from the given `x` (warm start) and stop at |b - A x| <= tol |b|.
//!
//! The inner products and norms of BiCGSTAB go through [`Reductions`]: [`Serial`] sums the
//! whole vector with `reduce` (one rank); `dppe::GlobalSums` sums the owned rows of every rank
//! to the same bits (`comm::BlockLayout`), so [`bicgstab_in`] is the one algorithm for both.

use crate::reduce;
use rayon::prelude::*;

/// y = A x, plus the diagonal of A for the Jacobi preconditioner.
pub trait LinearOperator: Sync {
    fn n_rows(&self) -> usize;
    fn apply(&self, x: &[f64], y: &mut [f64]);
    fn diagonal(&self) -> Vec<f64>;
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveStats {
    pub iterations: usize,
    /// Final relative residual |b - A x| / |b| (0 when b = 0).
    pub residual: f64,
    pub converged: bool,
}

/// The reductions of a Krylov solve over the rows it holds: the whole vector on one rank
/// ([`Serial`]), or the owned rows of each rank summed over all ranks (`dppe::GlobalSums`).
/// Every rank gets the same values, so every rank takes the same branches.
pub trait Reductions: Sync {
    /// a . b
    fn dot(&self, a: &[f64], b: &[f64]) -> f64;
    /// (t . t, t . r) in one pass.
    fn dot2(&self, t: &[f64], r: &[f64]) -> (f64, f64);
    /// x += a y and r -= a v in place, then (r . r, w . r) of the updated r
    /// ([`reduce::update_and_dots`]).
    fn update_and_dots(
        &self,
        a: f64,
        y: &[f64],
        v: &[f64],
        x: &mut [f64],
        r: &mut [f64],
        w: &[f64],
    ) -> (f64, f64);
    /// |v| = sqrt(v . v)
    fn norm(&self, v: &[f64]) -> f64 {
        self.dot(v, v).sqrt()
    }
}

/// The reductions of one rank: `reduce`'s fixed blocks over the whole vector.
#[derive(Clone, Copy, Debug, Default)]
pub struct Serial;

impl Reductions for Serial {
    fn dot(&self, a: &[f64], b: &[f64]) -> f64 {
        reduce::dot(a, b)
    }
    fn dot2(&self, t: &[f64], r: &[f64]) -> (f64, f64) {
        debug_assert_eq!(t.len(), r.len());
        reduce::sum2(t.len(), |i| (t[i] * t[i], t[i] * r[i]))
    }
    fn update_and_dots(
        &self,
        a: f64,
        y: &[f64],
        v: &[f64],
        x: &mut [f64],
        r: &mut [f64],
        w: &[f64],
    ) -> (f64, f64) {
        reduce::update_and_dots(a, y, v, x, r, w)
    }
}

fn norm(v: &[f64]) -> f64 {
    Serial.norm(v)
}

/// y = a x + y
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    y.par_iter_mut()
        .zip(x.par_iter())
        .for_each(|(y, x)| *y += a * x);
}

fn residual(a: &dyn LinearOperator, b: &[f64], x: &[f64], r: &mut [f64]) {
    a.apply(x, r);
    r.par_iter_mut()
        .zip(b.par_iter())
        .for_each(|(r, b)| *r = b - *r);
}

/// z = M^-1 r for a fixed linear M ~ A (a preconditioner).
pub trait Preconditioner: Sync {
    fn apply(&self, r: &[f64], z: &mut [f64]);
}

/// The Jacobi preconditioner M = diag(A).
pub struct Jacobi {
    minv: Vec<f64>,
}

impl Jacobi {
    pub fn of(a: &dyn LinearOperator) -> Jacobi {
        let minv = a
            .diagonal()
            .into_par_iter()
            .map(|d| if d != 0.0 { 1.0 / d } else { 1.0 })
            .collect();
        Jacobi { minv }
    }
}

impl Preconditioner for Jacobi {
    fn apply(&self, r: &[f64], z: &mut [f64]) {
        z.par_iter_mut()
            .zip(r.par_iter().zip(self.minv.par_iter()))
            .for_each(|(z, (r, m))| *z = r * m);
    }
}

/// The state a solve iterates from: |b|, the initial residual and its relative norm.
struct Begin {
    bnorm: f64,
    r: Vec<f64>,
    rel: f64,
}

/// How a solve begins: `Err` with the final stats when there is nothing to do (b = 0, or the
/// warm start already meets the tolerance), else the state to iterate from.
fn start(
    a: &dyn LinearOperator,
    red: &dyn Reductions,
    b: &[f64],
    x: &mut [f64],
    tol: f64,
) -> Result<Begin, SolveStats> {
    let bnorm = red.norm(b);
    if bnorm == 0.0 {
        x.par_iter_mut().for_each(|v| *v = 0.0);
        return Err(SolveStats {
            iterations: 0,
            residual: 0.0,
            converged: true,
        });
    }
    let mut r = vec![0.0; a.n_rows()];
    residual(a, b, x, &mut r);
    let rel = red.norm(&r) / bnorm;
    if rel <= tol {
        return Err(SolveStats {
            iterations: 0,
            residual: rel,
            converged: true,
        });
    }
    Ok(Begin { bnorm, r, rel })
}

/// Jacobi-preconditioned BiCGSTAB.
pub fn bicgstab(
    a: &dyn LinearOperator,
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    max_iter: usize,
) -> SolveStats {
    bicgstab_with(a, &Jacobi::of(a), b, x, tol, max_iter)
}

/// BiCGSTAB with right preconditioning by `m`.
pub fn bicgstab_with(
    a: &dyn LinearOperator,
    m: &dyn Preconditioner,
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    max_iter: usize,
) -> SolveStats {
    bicgstab_in(a, m, &Serial, b, x, tol, max_iter)
}

/// BiCGSTAB with right preconditioning by `m` and the inner products of `red`: [`Serial`]
/// for one rank ([`bicgstab_with`]), `dppe::GlobalSums` for the owned rows of a rank (then `a`
/// is the rank's `dppe::DistributedPpe` and every vector holds the owned rows only).
pub fn bicgstab_in(
    a: &dyn LinearOperator,
    m: &dyn Preconditioner,
    red: &dyn Reductions,
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    max_iter: usize,
) -> SolveStats {
    let n = a.n_rows();
    let Begin {
        bnorm,
        mut r,
        mut rel,
    } = match start(a, red, b, x, tol) {
        Ok(begin) => begin,
        Err(done) => return done,
    };
    let r_hat = r.clone();
    let mut p = vec![0.0; n];
    let mut v = vec![0.0; n];
    let mut t = vec![0.0; n];
    let mut y = vec![0.0; n];
    let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
    // Each pass over the vectors does as much as it can: the updates of x and r carry the
    // reductions that follow them (reduce::update_and_dots), t . t and t . r go together.
    let mut rho_new = red.dot(&r_hat, &r);
    for it in 1..=max_iter {
        if rho_new == 0.0 || omega == 0.0 {
            return SolveStats {
                iterations: it,
                residual: rel,
                converged: false,
            };
        }
        let beta = (rho_new / rho) * (alpha / omega);
        rho = rho_new;
        p.par_iter_mut()
            .zip(r.par_iter().zip(v.par_iter()))
            .for_each(|(p, (r, v))| *p = r + beta * (*p - omega * v));
        m.apply(&p, &mut y);
        a.apply(&y, &mut v);
        let rv = red.dot(&r_hat, &v);
        if rv == 0.0 {
            return SolveStats {
                iterations: it,
                residual: rel,
                converged: false,
            };
        }
        alpha = rho / rv;
        // x += alpha y; r -= alpha v (r is now s).
        let (rr, _) = red.update_and_dots(alpha, &y, &v, x, &mut r, &r_hat);
        rel = rr.sqrt() / bnorm;
        if rel <= tol {
            return SolveStats {
                iterations: it,
                residual: rel,
                converged: true,
            };
        }
        m.apply(&r, &mut y);
        a.apply(&y, &mut t);
        let (tt, tr) = red.dot2(&t, &r);
        omega = if tt > 0.0 { tr / tt } else { 0.0 };
        // x += omega y; r -= omega t; and r_hat . r for the next iteration.
        let (rr, rh) = red.update_and_dots(omega, &y, &t, x, &mut r, &r_hat);
        rho_new = rh;
        rel = rr.sqrt() / bnorm;
        if rel <= tol {
            return SolveStats {
                iterations: it,
                residual: rel,
                converged: true,
            };
        }
    }
    // Report the true residual, not the recurrence's.
    residual(a, b, x, &mut r);
    rel = red.norm(&r) / bnorm;
    SolveStats {
        iterations: max_iter,
        residual: rel,
        converged: rel <= tol,
    }
}

/// Jacobi-preconditioned conjugate gradients (A symmetric positive definite).
pub fn cg(
    a: &dyn LinearOperator,
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    max_iter: usize,
) -> SolveStats {
    let n = a.n_rows();
    let Begin {
        bnorm,
        mut r,
        mut rel,
    } = match start(a, &Serial, b, x, tol) {
        Ok(begin) => begin,
        Err(done) => return done,
    };
    let m = Jacobi::of(a);
    let mut z = vec![0.0; n];
    m.apply(&r, &mut z);
    let mut p = z.clone();
    let mut q = vec![0.0; n];
    let mut rz = reduce::dot(&r, &z);
    for it in 1..=max_iter {
        a.apply(&p, &mut q);
        let pq = reduce::dot(&p, &q);
        if pq <= 0.0 {
            return SolveStats {
                iterations: it,
                residual: rel,
                converged: false,
            };
        }
        let alpha = rz / pq;
        axpy(alpha, &p, x);
        axpy(-alpha, &q, &mut r);
        rel = norm(&r) / bnorm;
        if rel <= tol {
            return SolveStats {
                iterations: it,
                residual: rel,
                converged: true,
            };
        }
        m.apply(&r, &mut z);
        let rz_new = reduce::dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        p.par_iter_mut()
            .zip(z.par_iter())
            .for_each(|(p, z)| *p = z + beta * *p);
    }
    SolveStats {
        iterations: max_iter,
        residual: rel,
        converged: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2D five-point operator -lap u + c u_x on an n x n grid (Dirichlet 0 outside), scaled
    /// rows to exercise the Jacobi preconditioner.
    struct Grid2 {
        n: usize,
        c: f64,
        scale: Vec<f64>,
    }

    impl LinearOperator for Grid2 {
        fn n_rows(&self) -> usize {
            self.n * self.n
        }
        fn apply(&self, x: &[f64], y: &mut [f64]) {
            let n = self.n;
            y.par_iter_mut().enumerate().for_each(|(k, y)| {
                let (i, j) = (k % n, k / n);
                let get = |ii: isize, jj: isize| {
                    if ii < 0 || jj < 0 || ii >= n as isize || jj >= n as isize {
                        0.0
                    } else {
                        x[jj as usize * n + ii as usize]
                    }
                };
                let (i, j) = (i as isize, j as isize);
                let lap =
                    4.0 * x[k] - get(i - 1, j) - get(i + 1, j) - get(i, j - 1) - get(i, j + 1);
                let conv = 0.5 * self.c * (get(i + 1, j) - get(i - 1, j));
                *y = self.scale[k] * (lap + conv);
            });
        }
        fn diagonal(&self) -> Vec<f64> {
            self.scale.iter().map(|s| 4.0 * s).collect()
        }
    }

    fn problem(c: f64) -> (Grid2, Vec<f64>, Vec<f64>) {
        let n = 40;
        let scale: Vec<f64> = (0..n * n).map(|k| 1.0 + (k % 7) as f64).collect();
        let a = Grid2 { n, c, scale };
        let exact: Vec<f64> = (0..n * n)
            .map(|k| ((k % n) as f64 * 0.3).sin() + ((k / n) as f64 * 0.2).cos())
            .collect();
        let mut b = vec![0.0; n * n];
        a.apply(&exact, &mut b);
        (a, b, exact)
    }

    fn max_err(x: &[f64], e: &[f64]) -> f64 {
        x.iter()
            .zip(e)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn bicgstab_solves_a_nonsymmetric_system() {
        let (a, b, exact) = problem(0.8);
        let mut x = vec![0.0; a.n_rows()];
        let s = bicgstab(&a, &b, &mut x, 1e-10, 2000);
        assert!(s.converged, "{s:?}");
        assert!(max_err(&x, &exact) < 1e-7, "{}", max_err(&x, &exact));
        // Warm start from the solution: zero iterations.
        let s2 = bicgstab(&a, &b, &mut x, 1e-8, 2000);
        assert_eq!(s2.iterations, 0);
    }

    #[test]
    fn cg_solves_a_spd_system() {
        // Symmetric: no convection and unit scaling.
        let (mut a, _, exact) = problem(0.0);
        a.scale = vec![1.0; a.n_rows()];
        let mut b = vec![0.0; a.n_rows()];
        a.apply(&exact, &mut b);
        let mut x = vec![0.0; a.n_rows()];
        let s = cg(&a, &b, &mut x, 1e-10, 2000);
        assert!(s.converged, "{s:?}");
        assert!(max_err(&x, &exact) < 1e-7);
    }

    #[test]
    fn iteration_limit_is_reported() {
        let (a, b, _) = problem(0.8);
        let mut x = vec![0.0; a.n_rows()];
        let s = bicgstab(&a, &b, &mut x, 1e-14, 3);
        assert!(!s.converged);
        assert_eq!(s.iterations, 3);
        assert!(s.residual > 1e-14);
    }
}
