//! Building the particle model of a case: fluid lattices, tank walls and obstacles, with every
//! wall particle's nearest wall-surface point, outward normal and body id (the data the
//! virtual-marker condition needs; prepared GIS models supply the same arrays from STL).
//!
//! Particles sit at cell centres of one global lattice of spacing dx anchored at the tank's
//! lower corner, so fluid and walls never overlap and the walls have the lattice spacing.
//! Walls are `layers` = ceil(2h/dx) particles thick, enough for full kernel support.

use crate::case::{Case, Face, TimeStepMode};
use tsph_core::dim::Dim;
use tsph_core::kernel::Kernel;
use tsph_core::params::SolverParams;
use tsph_core::particles::Particles;
use tsph_core::Vec3;

/// Case vector -> 3-vector (2D: [x, z] -> (x, 0, z)).
pub fn vec3(v: &[f64]) -> Vec3 {
    match v.len() {
        2 => Vec3::new(v[0], 0.0, v[1]),
        _ => Vec3::new(v[0], v[1], v[2]),
    }
}

/// Body ids: 0 = tank, 1.. = obstacles in case order.
pub const TANK_BODY: i32 = 0;

pub fn solver_params(case: &Case) -> SolverParams {
    let dim = Dim::from_usize(case.dimension).expect("checked dimension");
    let n = &case.numerics;
    SolverParams {
        dim,
        dx: case.spacing,
        h_over_dx: n.h_over_dx,
        kernel: n.kernel,
        rho0: case.physics.rho0,
        nu: case.physics.nu,
        gravity: Vec3::new(0.0, 0.0, -case.physics.gravity),
        alpha: n.alpha,
        cfl: n.cfl,
        visc_number: n.visc_number,
        force_number: n.force_number,
        dt_max: n.dt_max,
        dt_fixed: if n.time_step == TimeStepMode::Fixed {
            n.dt
        } else {
            None
        },
        ppe_tolerance: n.ppe_tolerance,
        ppe_max_iterations: n.ppe_max_iterations,
        free_surface_density: n.free_surface_density,
        wall_velocity: n.wall_velocity,
    }
}

/// Particle mass m = rho0 / sum_j W_ij on the full lattice, so that a particle with full
/// support at the initial spacing has summation density exactly rho0.
pub fn particle_mass(params: &SolverParams) -> f64 {
    let k: Kernel = params.kernel();
    let dx = params.dx;
    let n = (k.support() / dx).ceil() as i64;
    let ny = if params.dim == Dim::Three { n } else { 0 };
    let mut s = 0.0;
    for i in -n..=n {
        for j in -ny..=ny {
            for l in -n..=n {
                s += k.w((Vec3::new(i as f64, j as f64, l as f64) * dx).length());
            }
        }
    }
    params.rho0 / s
}

/// Number of wall layers: ceil(2h / dx).
pub fn wall_layers(params: &SolverParams) -> i64 {
    (params.kernel().support() / params.dx - 1e-9).ceil() as i64
}

/// The lattice: cell centres origin + (i + 1/2) dx.
struct Lattice {
    origin: Vec3,
    dx: f64,
    dim: Dim,
}

impl Lattice {
    fn index_range(&self, lo: f64, hi: f64, o: f64) -> std::ops::Range<i64> {
        let a = ((lo - o) / self.dx - 0.5).ceil() as i64;
        let b = ((hi - o) / self.dx - 0.5).floor() as i64;
        a..b + 1
    }

    /// Centres inside [lo, hi] (closed, with a tolerance of 1e-9 dx).
    fn points(&self, lo: Vec3, hi: Vec3) -> Vec<Vec3> {
        let e = 1e-9 * self.dx;
        let rx = self.index_range(lo.x - e, hi.x + e, self.origin.x);
        let rz = self.index_range(lo.z - e, hi.z + e, self.origin.z);
        let ry = if self.dim == Dim::Three {
            self.index_range(lo.y - e, hi.y + e, self.origin.y)
        } else {
            0..1
        };
        let mut out = Vec::new();
        for k in rz {
            for j in ry.clone() {
                for i in rx.clone() {
                    let y = if self.dim == Dim::Three {
                        self.origin.y + (j as f64 + 0.5) * self.dx
                    } else {
                        0.0
                    };
                    out.push(Vec3::new(
                        self.origin.x + (i as f64 + 0.5) * self.dx,
                        y,
                        self.origin.z + (k as f64 + 0.5) * self.dx,
                    ));
                }
            }
        }
        out
    }
}

/// What the case builds besides the particles.
pub struct Model {
    pub particles: Particles,
    pub params: SolverParams,
    pub body_names: Vec<String>,
    /// Domain outside which particles are removed (tank grown by the wall thickness).
    pub domain: (Vec3, Vec3),
}

pub fn build(case: &Case) -> Model {
    let params = solver_params(case);
    let dim = params.dim;
    let dx = params.dx;
    let mass = particle_mass(&params);
    let rho0 = params.rho0;
    let layers = wall_layers(&params);
    let (tmin, tmax) = (vec3(&case.tank.min), vec3(&case.tank.max));
    let lattice = Lattice {
        origin: tmin,
        dx,
        dim,
    };
    let mut parts = Particles::default();
    let g = case.physics.gravity;

    for fb in &case.fluid {
        let (lo, hi) = (vec3(&fb.min), vec3(&fb.max));
        let u = fb.velocity.as_deref().map(vec3).unwrap_or(Vec3::ZERO);
        for x in lattice.points(lo, hi) {
            parts.push_fluid(x, u, rho0, mass);
            if fb.hydrostatic {
                let last = parts.len() - 1;
                parts.p[last] = rho0 * g * (hi.z - x.z).max(0.0);
            }
        }
    }

    // Tank walls: lattice points outside the tank within `layers` cells, whose every
    // "outside" direction is a wall face.
    let axes: &[usize] = if dim == Dim::Three {
        &[0, 1, 2]
    } else {
        &[0, 2]
    };
    let grow = layers as f64 * dx;
    let is_wall = |f: Face| case.tank.walls.contains(&f);
    let mut gmin = tmin;
    let mut gmax = tmax;
    for &a in axes {
        gmin[a] -= grow;
        gmax[a] += grow;
    }
    for x in lattice.points(gmin, gmax) {
        let wp = x.clamp(tmin, tmax);
        let mut outside_any = false;
        let mut all_walls = true;
        for &a in axes {
            if x[a] < tmin[a] {
                outside_any = true;
                all_walls &= is_wall(face(a, false));
            } else if x[a] > tmax[a] {
                outside_any = true;
                all_walls &= is_wall(face(a, true));
            }
        }
        if outside_any && all_walls {
            let n = (wp - x).normalize();
            parts.push_wall(x, wp, n, TANK_BODY, rho0, mass);
        }
    }

    // Obstacles: lattice points inside the box within `layers` of an exposed face. A face lying
    // on a tank wall is not exposed (the obstacle stands on it).
    let mut body_names = vec!["tank".to_string()];
    for ob in &case.obstacle {
        let body = body_names.len() as i32;
        body_names.push(ob.name.clone());
        let (lo, hi) = (vec3(&ob.min), vec3(&ob.max));
        let mut exposed = Vec::new();
        for &a in axes {
            for upper in [false, true] {
                let plane = if upper { hi[a] } else { lo[a] };
                let tank_plane = if upper { tmax[a] } else { tmin[a] };
                let on_wall = (plane - tank_plane).abs() < 0.5 * dx && is_wall(face(a, upper));
                if !on_wall {
                    exposed.push((a, upper, plane));
                }
            }
        }
        for x in lattice.points(lo, hi) {
            // Nearest exposed face.
            let best = exposed
                .iter()
                .map(|&(a, upper, plane)| ((x[a] - plane).abs(), a, upper, plane))
                .min_by(|p, q| p.0.total_cmp(&q.0));
            let Some((dist, a, upper, plane)) = best else {
                continue;
            };
            if dist > grow {
                continue;
            }
            let mut wp = x;
            wp[a] = plane;
            let mut n = Vec3::ZERO;
            n[a] = if upper { 1.0 } else { -1.0 };
            parts.push_wall(x, wp, n, body, rho0, mass);
        }
    }
    let margin = Vec3::splat(grow + dx);
    let mut domain = (tmin - margin, tmax + margin);
    if dim == Dim::Two {
        domain.0.y = -1.0;
        domain.1.y = 1.0;
    }
    Model {
        particles: parts,
        params,
        body_names,
        domain,
    }
}

fn face(axis: usize, upper: bool) -> Face {
    match (axis, upper) {
        (0, false) => Face::XMin,
        (0, true) => Face::XMax,
        (1, false) => Face::YMin,
        (1, true) => Face::YMax,
        (2, false) => Face::ZMin,
        _ => Face::ZMax,
    }
}
