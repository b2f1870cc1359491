//! Free-surface particles that the density test misses: a sheet of water one particle thick
//! beside a wall.
//!
//! The density test (rho/rho0 < `free_surface_density`, step.rs) counts wall particles as water,
//! so that a particle next to a wall is not taken for a surface particle. A thin sheet running
//! along a wall (a jet up a wall, a film on a slope) then passes as interior: its summation
//! density is near rho0 with water on one plane only and the wall on one side. As a PPE row
//! it has a Laplacian with almost no water across the sheet and takes pressures the water around
//! cannot balance (a jet up the wall of the closed 2D tank B at H/dx = 80: rows with two fluid
//! neighbours and nine wall neighbours at 20-65 kPa, rho0 g H = 2.9 kPa, kicking the tip of
//! the jet from 6.0 to 9.4 m/s in a few steps).
//!
//! The test: the smallest eigenvalue lambda of the renormalisation tensor of the fluid
//! neighbours alone (Marrone et al. 2010, J. Comput. Phys. 229, section 2.1),
//!
//!   B_i = - sum_{j fluid} V_j (x_i - x_j) (x) grad_i W_ij,
//!
//! is (cubic spline, h = 1.3 dx, lattice) 1 in a full support, 0.50 next to a wall or at a flat
//! surface (half a support across it), 0.27 along an edge of two walls (2D: in the corner), 0.21
//! in a corner of three walls, 0.40 in a sheet two particles thick and 0 across a sheet one
//! particle thick. A particle with a wall neighbour and lambda below [`SHEET_EIGENVALUE`] is a
//! free-surface particle. In 2D the tensor is the 2 x 2 block of x and z.

use crate::kernel::Kernel;
use crate::params::SolverParams;
use crate::particles::{Kind, Particles};

/// lambda below which a particle beside a wall is a sheet: half the value in a corner of three
/// walls, so that the water in the corners of a tank stays interior (Marrone et al. 2010 take
/// lambda <= 0.2 as free surface without a further test, without walls).
pub const SHEET_EIGENVALUE: f64 = 0.1;

/// Whether fluid row i with neighbours `nb` has a wall neighbour and a fluid tensor whose
/// smallest eigenvalue is below [`SHEET_EIGENVALUE`] (module doc).
pub fn is_sheet_beside_wall(
    parts: &Particles,
    nb: &[u32],
    i: usize,
    params: &SolverParams,
) -> bool {
    if !nb.iter().any(|&j| parts.kind[j as usize] == Kind::Wall) {
        return false;
    }
    let kernel = params.kernel();
    let two_d = params.dim == crate::dim::Dim::Two;
    smallest_eigenvalue(parts, &kernel, i, nb, two_d) < SHEET_EIGENVALUE
}

/// lambda_i of the fluid neighbours of row i (module doc).
pub fn smallest_eigenvalue(
    parts: &Particles,
    kernel: &Kernel,
    i: usize,
    nb: &[u32],
    two_d: bool,
) -> f64 {
    let xi = parts.pos[i];
    // B = -sum_j V_j (dW/dr / r) d (x) d, d = x_i - x_j (dW/dr <= 0: positive semi-definite).
    let (mut xx, mut xy, mut xz, mut yy, mut yz, mut zz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for &j in nb {
        let j = j as usize;
        if !parts.kind[j].moves() {
            continue;
        }
        let d = xi - parts.pos[j];
        let r = d.length();
        if r <= 1e-12 * kernel.h() {
            continue;
        }
        let v = -parts.mass[j] / parts.rho[j] * kernel.dw(r) / r;
        xx += v * d.x * d.x;
        xy += v * d.x * d.y;
        xz += v * d.x * d.z;
        yy += v * d.y * d.y;
        yz += v * d.y * d.z;
        zz += v * d.z * d.z;
    }
    if two_d {
        smallest_eigenvalue_2(xx, xz, zz)
    } else {
        smallest_eigenvalue_3([xx, yy, zz], [xy, xz, yz])
    }
}

/// The smaller eigenvalue of the symmetric matrix [[a, b], [b, c]].
fn smallest_eigenvalue_2(a: f64, b: f64, c: f64) -> f64 {
    let m = 0.5 * (a + c);
    let d = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    m - d
}

/// The smallest eigenvalue of the symmetric 3 x 3 matrix with diagonal `d` = (a11, a22, a33)
/// and off-diagonal `o` = (a12, a13, a23): the trigonometric solution of the characteristic
/// cubic (Smith 1961, Commun. ACM 4, 168).
fn smallest_eigenvalue_3(d: [f64; 3], o: [f64; 3]) -> f64 {
    let p1 = o[0] * o[0] + o[1] * o[1] + o[2] * o[2];
    if p1 <= 1e-30 * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) {
        return d[0].min(d[1]).min(d[2]);
    }
    let q = (d[0] + d[1] + d[2]) / 3.0;
    let (b0, b1, b2) = (d[0] - q, d[1] - q, d[2] - q);
    let p2 = b0 * b0 + b1 * b1 + b2 * b2 + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    // det((A - q I) / p) / 2
    let det = b0 * (b1 * b2 - o[2] * o[2]) - o[0] * (o[0] * b2 - o[2] * o[1])
        + o[1] * (o[0] * o[2] - b1 * o[1]);
    let r = (det / (2.0 * p * p * p)).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    // The eigenvalues are q + 2 p cos(phi + 2 pi k / 3); k = 1 gives the smallest.
    q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vec3;

    /// The smallest root of det(A - x I) by bisection (distinct roots).
    fn eig3_brute(d: [f64; 3], o: [f64; 3]) -> f64 {
        let det = |x: f64| {
            let (a, b, c) = (d[0] - x, d[1] - x, d[2] - x);
            a * (b * c - o[2] * o[2]) - o[0] * (o[0] * c - o[2] * o[1])
                + o[1] * (o[0] * o[2] - b * o[1])
        };
        let r = o[0].abs() + o[1].abs() + o[2].abs();
        let (mut lo, mut hi) = (d[0].min(d[1]).min(d[2]) - r - 1.0, d[0].min(d[1]).min(d[2]));
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if det(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    #[test]
    fn the_closed_form_eigenvalue_matches_bisection() {
        for (d, o) in [
            ([2.0, 1.0, 0.5], [0.3, -0.2, 0.1]),
            ([1.0, 0.9, 0.1], [0.05, 0.0, -0.02]),
            ([0.5, 0.5, 0.5], [0.4, 0.3, 0.2]),
        ] {
            let a = smallest_eigenvalue_3(d, o);
            let b = eig3_brute(d, o);
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        assert_eq!(smallest_eigenvalue_3([1.0, 2.0, 3.0], [0.0; 3]), 1.0);
        assert!((smallest_eigenvalue_2(2.0, 1.0, 2.0) - 1.0).abs() < 1e-12);
    }

    /// On a 3D lattice: lambda ~ 1 inside, ~ 1/2 on a face, ~ 0.28 along an edge, 0 in one layer.
    #[test]
    fn lambda_tells_interior_face_corner_and_sheet() {
        use crate::dim::Dim;
        use crate::params::SolverParams;
        let dx = 1.0;
        let n = 9i64;
        let mut parts = Particles::default();
        let prm = SolverParams::defaults(Dim::Three, dx);
        let kernel = prm.kernel();
        let add = |p: &mut Particles, v: Vec3| p.push_fluid(v, Vec3::ZERO, 1.0, 1.0);
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    add(&mut parts, Vec3::new(i as f64, j as f64, k as f64) * dx);
                }
            }
        }
        let lam = |p: &Particles, i: usize| {
            let nb: Vec<u32> = (0..p.len() as u32)
                .filter(|&j| j as usize != i && (p.pos[j as usize] - p.pos[i]).length() < 2.6)
                .collect();
            smallest_eigenvalue(p, &kernel, i, &nb, false)
        };
        let at = |i: i64, j: i64, k: i64| ((i * n + j) * n + k) as usize;
        let centre = lam(&parts, at(4, 4, 4));
        let face = lam(&parts, at(4, 4, 0));
        let corner = lam(&parts, at(0, 0, 4));
        let vertex = lam(&parts, at(0, 0, 0));
        assert!(vertex > 2.0 * SHEET_EIGENVALUE, "vertex {vertex}");
        assert!((centre - 1.0).abs() < 0.05, "interior {centre}");
        assert!(face > 0.35 && face < 0.65, "face {face}");
        assert!(
            corner > 2.0 * SHEET_EIGENVALUE && corner < 0.35,
            "edge {corner}"
        );
        let mut sheet = Particles::default();
        for i in 0..n {
            for j in 0..n {
                add(&mut sheet, Vec3::new(i as f64, j as f64, 4.0) * dx);
            }
        }
        let s = lam(&sheet, (4 * n + 4) as usize);
        assert!(s.abs() < 1e-12, "sheet {s}");
    }
}
