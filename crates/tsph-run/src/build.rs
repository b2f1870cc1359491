//! Building the particle model of a case: fluid lattices, tank walls and obstacles, with every
//! wall particle's nearest wall-surface point, outward normal and body id (the data the
//! virtual-marker condition needs; prepared GIS models supply the same arrays from STL).
//!
//! Particles sit at cell centres of one global lattice of spacing dx anchored at the tank's
//! lower corner, so fluid and walls never overlap and the walls have the lattice spacing.
//! Walls are `layers` = ceil(2h/dx) particles thick, enough for full kernel support.
//!
//! With a `[model]` (a prepared GIS model, see [`crate::model`] and docs/case-reference-model.md)
//! the lattice is the model's (anchored at the model origin), its boundary particles become walls
//! with their own surface points, normals and bodies, its water particles become fluid, and the
//! tank is optional.

use crate::case::{Case, Face, TimeStepMode};
use crate::model::{self, ModelData};
use crate::wave_tank::{self, Bottom};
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

/// Body ids: 0 = tank, 1.. = obstacles in case order, then the model's bodies in model.json
/// order (model body k has id [`model_body_offset`] + k), or the wavemaker's paddle (a wave tank
/// has no model).
pub const TANK_BODY: i32 = 0;

/// Solver body id of model body 0.
pub fn model_body_offset(case: &Case) -> i32 {
    1 + case.obstacle.len() as i32
}

/// Body names indexed by solver body id: "tank", the obstacles, the model's bodies.
pub fn body_names(case: &Case, model: Option<&ModelData>) -> Vec<String> {
    let mut names = vec!["tank".to_string()];
    names.extend(case.obstacle.iter().map(|o| o.name.clone()));
    if let Some(m) = model {
        names.extend(m.info.bodies.iter().map(|b| b.name.clone()));
    }
    if case.wavemaker.is_some() {
        // A wavemaker case has no model: its id follows the obstacles (wavemaker::body_id).
        names.push(wave_tank::wavemaker::BODY_NAME.to_string());
    }
    names
}

/// The domain box outside which particles are removed: the tank grown by the wall thickness plus
/// one spacing; with a model also the box of its particles grown by the same margin on the sides
/// and the bottom and by its height (at least 10 spacings) upwards, for splashes. 2D: y in [-1, 1].
pub fn domain_box(case: &Case, model: Option<&ModelData>) -> (Vec3, Vec3) {
    let params = solver_params(case);
    let dx = params.dx;
    let margin = Vec3::splat(wall_layers(&params) as f64 * dx + dx);
    let mut lo = Vec3::splat(f64::INFINITY);
    let mut hi = Vec3::splat(f64::NEG_INFINITY);
    if let Some(t) = &case.tank {
        lo = vec3(&t.min) - margin;
        hi = vec3(&t.max) + margin;
    }
    if let Some(m) = model {
        let (a, b) = m.bounds();
        let mut up = margin;
        up.z += (b.z - a.z).max(10.0 * dx);
        lo = lo.min(a - margin);
        hi = hi.max(b + up);
    }
    if params.dim == Dim::Two {
        lo.y = -1.0;
        hi.y = 1.0;
    }
    (lo, hi)
}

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
        ppe_preconditioner: n.ppe_preconditioner,
        free_surface_density: n.free_surface_density,
        wall_velocity: n.wall_velocity,
        shifting: n.shifting,
        position_correction: n.position_correction,
        wall_roughness: case.physics.wall_roughness,
        sound_speed: n.sound_speed,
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
    /// Inlets and outlets (crate::inflow); their buffers are already in `particles`.
    pub open: crate::inflow::OpenBoundaries,
}

/// Build the particles of a checked case (a case from [`crate::validate::load_case`]; a model
/// that fails its checks panics here with the check's message).
pub fn build(case: &Case) -> Model {
    let data = case
        .model
        .as_ref()
        .map(|_| model::load(case, &case.name).unwrap_or_else(|e| panic!("the case's model: {e}")));
    build_with(case, data.as_ref())
}

/// [`build`] with the model already read.
pub fn build_with(case: &Case, data: Option<&ModelData>) -> Model {
    let params = solver_params(case);
    let dim = params.dim;
    let dx = params.dx;
    let mass = particle_mass(&params);
    let rho0 = params.rho0;
    let layers = wall_layers(&params);
    let g = case.physics.gravity;
    // Without a tank only the model's walls bound the water: an "empty" tank at the model
    // origin with no wall faces builds nothing.
    let no_tank = crate::case::Tank {
        min: vec![0.0; case.dimension],
        max: vec![dx; case.dimension],
        walls: Vec::new(),
    };
    let tank = case.tank.as_ref().unwrap_or(&no_tank);
    let (tmin, tmax) = (vec3(&tank.min), vec3(&tank.max));
    // One lattice for everything: the model's (origin 0 in model coordinates) when there is a
    // model, else the tank's lower corner.
    let lattice = Lattice {
        origin: if data.is_some() { Vec3::ZERO } else { tmin },
        dx,
        dim,
    };
    let mut parts = Particles::default();

    if let Some(m) = data {
        // Model water first (then the case's blocks), velocity as prepared.
        let p0 = case
            .model
            .as_ref()
            .filter(|r| r.hydrostatic)
            .map(|_| model::hydrostatic_pressure(&m.fluid_pos, dx, rho0, g));
        for (k, (x, u)) in m.fluid_pos.iter().zip(&m.fluid_vel).enumerate() {
            parts.push_fluid(*x, *u, rho0, mass);
            if let Some(p) = &p0 {
                let last = parts.len() - 1;
                parts.p[last] = p[k];
            }
        }
    }

    // A bed profile cuts the lattice: only sites above it are filled with water.
    let bed = match Bottom::of(case) {
        Some(Bottom::Bed(b)) => Some(b),
        _ => None,
    };
    for fb in &case.fluid {
        let (lo, hi) = (vec3(&fb.min), vec3(&fb.max));
        let u = fb
            .velocity_vector(case.dimension, g)
            .as_deref()
            .map(vec3)
            .unwrap_or(Vec3::ZERO);
        for x in lattice.points(lo, hi) {
            if bed.as_ref().is_some_and(|b| !b.is_water(x, dx)) {
                continue;
            }
            parts.push_fluid(x, u, rho0, mass);
            if fb.hydrostatic {
                let last = parts.len() - 1;
                parts.p[last] = rho0 * g * (hi.z - x.z).max(0.0);
            }
        }
    }

    // Still water over the bottom, with the solitary wave on it (crate::wave_tank::fill).
    if let Some((lo, hi)) = wave_tank::fill::candidate_box(case) {
        for w in wave_tank::fill::water_sites(case, &lattice.points(lo, hi)) {
            parts.push_fluid(w.pos, w.vel, rho0, mass);
            let last = parts.len() - 1;
            parts.p[last] = w.p;
        }
    }

    // Tank walls: lattice points outside the tank within `layers` cells, whose every
    // "outside" direction is a wall face. The sites of a wavemaker's paddle are its own body.
    let paddle = wave_tank::wavemaker::Paddle::of(case);
    let axes: &[usize] = if dim == Dim::Three {
        &[0, 1, 2]
    } else {
        &[0, 2]
    };
    let grow = layers as f64 * dx;
    let is_wall = |f: Face| tank.walls.contains(&f);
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
            let body = match &paddle {
                Some(p) if p.holds(x, dx, dim == Dim::Three) => p.body,
                _ => TANK_BODY,
            };
            parts.push_wall(x, wp, n, body, rho0, mass);
        }
    }

    // The bed: lattice sites at or below the profile within `layers` of it, inside the tank in
    // x and y (wave_tank::bed); below the tank bottom a z_min wall keeps its own sites, and an
    // obstacle reaching into the bed keeps the sites inside its box.
    let in_obstacle = wave_tank::in_obstacle(case);
    if let Some(b) = &bed {
        let (zlo, zhi) = b.z_range();
        let (mut lo, mut hi) = (tmin, tmax);
        lo.z = zlo - grow;
        hi.z = zhi;
        let floor = is_wall(Face::ZMin);
        for w in b.wall_sites(&lattice.points(lo, hi), grow, dx) {
            let taken = (floor && w.pos.z < tmin.z) || in_obstacle(w.pos);
            if !taken {
                parts.push_wall(w.pos, w.point, w.normal, TANK_BODY, rho0, mass);
            }
        }
    }

    // Obstacles: lattice points inside the box within `layers` of an exposed face. A face lying
    // on a tank wall is not exposed (the obstacle stands on it).
    for (k, ob) in case.obstacle.iter().enumerate() {
        let body = 1 + k as i32;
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
    if let Some(m) = data {
        // The model's walls, as prepared: the surface point and normal carry the true geometry
        // for the virtual markers; wall particles have the lattice mass like the fluid.
        let offset = model_body_offset(case);
        for k in 0..m.wall_pos.len() {
            parts.push_wall(
                m.wall_pos[k],
                m.wall_point[k],
                m.wall_normal[k],
                offset + m.wall_body[k],
                rho0,
                mass,
            );
        }
    }
    // Inlets: the walls under their buffers, and the buffers at t = 0.
    let mut open = crate::inflow::OpenBoundaries::new(case, &params, mass, lattice.origin.z)
        .unwrap_or_else(|e| panic!("the case's inlets: {e}"));
    open.read_datums(&parts);
    open.add_walls(&mut parts);
    open.update(
        &mut parts,
        0.0,
        &mut Default::default(),
        &mut tsph_core::ranks::Ranks::One,
    );
    Model {
        particles: parts,
        open,
        params,
        body_names: body_names(case, data),
        domain: domain_box(case, data),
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
