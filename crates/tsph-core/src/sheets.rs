//! Sheets on steep walls: a film of water one particle thick running along a wall steeper
//! than [`STEEP_WALL_COS`] allows, free surface at p = 0 (step.rs, with the sparse rows).
//!
//! The density test (rho/rho0 < `free_surface_density`, step.rs) counts wall particles as water,
//! and the sparse test (sparse.rs) counts wall neighbours, so a film one particle thick on a wall
//! passes both as interior: a PPE row whose Laplacian has almost no water across the film, with
//! Dirichlet rows only at the film's ends. Its pressure then grows along the film and pushes it
//! (the closed tank A at H/dx = 150: a film falling down the left wall at 10-17 kPa, rho0 g H =
//! 2.9 kPa, accelerated from 5.1 to 6.7 m/s in 8 steps; B at H/dx = 80: a jet up the wall at
//! 20-65 kPa; docs/architecture.md, "Violent flows").
//!
//! Across a film on a wall whose normal is near-horizontal, gravity loads the film along the
//! wall and not across it: the pressure in a film one particle thick is that of the air, p = 0.
//! On a gentler wall (a floor, terrain) the film carries its weight and its turning over the
//! ground through the pressure of its PPE row and the Neumann rows of the ground under it;
//! making those films Dirichlet rows let them run into the terrain of the demo town (u_max 49 m/s
//! against a bound of 25 m/s), so they stay PPE rows.
//!
//! A sheet: the smallest eigenvalue lambda of the renormalisation tensor of the fluid neighbours
//! alone (Marrone et al. 2010, J. Comput. Phys. 229, section 2.1),
//!
//!   B_i = - sum_{j fluid} V_j (x_i - x_j) (x) grad_i W_ij,
//!
//! is (cubic spline, h = 1.3 dx, lattice) 1 in a full support, 0.50 next to a wall or at a flat
//! surface (half a support across it), 0.27 along an edge of two walls (2D: in the corner), 0.21
//! in a corner of three walls, 0.40 in a sheet two particles thick and 0 across a sheet one
//! particle thick; a sheet is a row with lambda below [`SHEET_EIGENVALUE`]. In 2D the tensor is
//! the 2 x 2 block of x and z. The wall is steep when the normal n of every wall neighbour has
//! |n . g| < [`STEEP_WALL_COS`] |g| (within 30 degrees of vertical): a film within the support
//! of a floor or of the ground at the foot of a wall stays a PPE row, so that the Neumann rows
//! of the ground slow it down before it reaches it. With the mean normal of the wall neighbours
//! instead, films running down the faces of the demo town's buildings reached the seam of the
//! building and the terrain at p = 0 and 64 particles left the model through the ground over
//! 30 s (4 without the sheet rule).

use crate::kernel::Kernel;
use crate::neighbours::NeighbourList;
use crate::params::SolverParams;
use crate::particles::{Kind, Particles};
use crate::Vec3;
use rayon::prelude::*;

/// lambda below which a row is a sheet: half the value in a corner of three walls, so that the
/// water in the corners of a tank stays interior (Marrone et al. 2010 take lambda <= 0.2 as free
/// surface without a further test, without walls).
pub const SHEET_EIGENVALUE: f64 = 0.1;

/// |cos| of the angle between the mean wall normal and gravity below which a wall is steep
/// (0.5: normal within 30 degrees of horizontal, the wall within 30 degrees of vertical).
pub const STEEP_WALL_COS: f64 = 0.5;

/// The fluid rows that are sheets on steep walls (module doc), in increasing order. Rows
/// already in `exclude` (sorted, the sparse rows) are left out.
pub fn sheets_on_steep_walls(
    parts: &Particles,
    nl: &NeighbourList,
    params: &SolverParams,
    exclude: &[usize],
) -> Vec<usize> {
    let g = params.gravity;
    let g_len = g.length();
    if g_len == 0.0 {
        return Vec::new();
    }
    let kernel = params.kernel();
    let two_d = params.dim == crate::dim::Dim::Two;
    (0..parts.len())
        .into_par_iter()
        .with_min_len(1024)
        .filter(|&i| {
            parts.kind[i] == Kind::Fluid
                && exclude.binary_search(&i).is_err()
                && is_sheet_on_steep_wall(parts, nl.of(i), i, &kernel, g / g_len, two_d)
        })
        .collect()
}

/// Whether fluid row i with neighbours `nb` has wall neighbours, all of them steep against the
/// unit gravity `g_hat`, and a fluid tensor below [`SHEET_EIGENVALUE`].
pub fn is_sheet_on_steep_wall(
    parts: &Particles,
    nb: &[u32],
    i: usize,
    kernel: &Kernel,
    g_hat: Vec3,
    two_d: bool,
) -> bool {
    let mut walls = nb
        .iter()
        .filter(|&&j| parts.kind[j as usize] == Kind::Wall)
        .peekable();
    if walls.peek().is_none() {
        return false;
    }
    if !walls.all(|&j| parts.normal[j as usize].dot(g_hat).abs() < STEEP_WALL_COS) {
        return false;
    }
    smallest_eigenvalue(parts, kernel, i, nb, two_d) < SHEET_EIGENVALUE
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

    /// A wall of three layers of particles along x = 0 (normal `n` = +x, vertical) or along
    /// z = 0 (normal +z, a floor), with `layers` rows of water on it, 30 particles long (2D);
    /// with `floor`, the vertical wall stands on a floor at z = 0 (three layers, normal +z) and
    /// the film on it. Returns the particles after the neighbour search and the flagged
    /// positions.
    fn film_on(vertical: bool, layers: usize, floor: bool) -> (Vec<Vec3>, Vec<Vec3>) {
        use crate::dim::Dim;
        use crate::step::Neighbourhood;
        let dx = 0.01;
        let prm = SolverParams::defaults(Dim::Two, dx);
        let mut p = Particles::default();
        let at = |along: f64, across: f64| {
            if vertical {
                Vec3::new(across * dx, 0.0, along * dx)
            } else {
                Vec3::new(along * dx, 0.0, across * dx)
            }
        };
        let n = if vertical { Vec3::X } else { Vec3::Z };
        let m = 1000.0 * dx * dx;
        for a in -5..35 {
            for l in 0..3 {
                let x = at(a as f64 + 0.5, -(l as f64) - 0.5);
                p.push_wall(x, x + n * (l as f64 + 0.5) * dx, n, 0, 1000.0, m);
            }
        }
        if floor {
            for a in -3..10 {
                for l in 0..3 {
                    let x = Vec3::new((a as f64 + 0.5) * dx, 0.0, -(l as f64 + 0.5) * dx);
                    let w = Vec3::new(x.x, 0.0, 0.0);
                    p.push_wall(x, w, Vec3::Z, 0, 1000.0, m);
                }
            }
        }
        for a in 0..30 {
            for l in 0..layers {
                p.push_fluid(at(a as f64 + 0.5, l as f64 + 0.5), Vec3::ZERO, 1000.0, m);
            }
        }
        let nl = Neighbourhood::rebuild(&mut p, prm.kernel().support(), &prm).fluid;
        let flagged = sheets_on_steep_walls(&p, &nl, &prm, &[]);
        (p.pos.clone(), flagged.iter().map(|&i| p.pos[i]).collect())
    }

    fn film(vertical: bool, layers: usize) -> (Vec<Vec3>, Vec<Vec3>) {
        film_on(vertical, layers, false)
    }

    /// A film one particle thick on a vertical wall is flagged along its length; the same film
    /// on a floor, and water three particles thick on the vertical wall, are not.
    #[test]
    fn a_film_on_a_vertical_wall_is_flagged_and_on_a_floor_it_is_not() {
        let dx = 0.01;
        let (_, on_wall) = film(true, 1);
        // Every row of the film, its ends too (lambda is 0 across the film whatever its length).
        assert_eq!(on_wall.len(), 30, "{on_wall:?}");
        assert!(on_wall.iter().all(|x| (x.x - 0.5 * dx).abs() < 1e-12));
        let (_, on_floor) = film(false, 1);
        assert!(on_floor.is_empty(), "{on_floor:?}");
        let (_, thick) = film(true, 3);
        assert!(thick.is_empty(), "{thick:?}");
    }

    /// A film on a vertical wall that stands on a floor: the rows that have a floor particle in
    /// their support (z < 2.6 dx + 0.5 dx, the support reaching the floor's top layer at
    /// -0.5 dx) stay PPE rows, those above are flagged.
    #[test]
    fn a_film_at_the_foot_of_a_wall_stays_a_ppe_row() {
        let dx = 0.01;
        let (_, flagged) = film_on(true, 1, true);
        let lowest = flagged.iter().map(|x| x.z).fold(f64::INFINITY, f64::min);
        assert!(
            lowest > 2.6 * dx - 0.5 * dx && lowest < 2.6 * dx + 1.5 * dx,
            "lowest flagged row at z = {lowest}"
        );
        assert_eq!(flagged.len(), 30 - (lowest / dx - 0.5).round() as usize);
    }
}
