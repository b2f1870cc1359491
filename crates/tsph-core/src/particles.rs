//! Particles as a structure of arrays.
//!
//! Layout for domain decomposition: indices `0..n_owned` are the particles this rank steps;
//! `n_owned..len()` are halo copies received from neighbours (exchange.rs), read-only during a
//! step.
//! On one rank `n_owned == len()`. Every array has one entry per particle, fluid or wall; the wall
//! arrays (`wall_point`, `normal`, `body`) are meaningful for walls only.

use crate::dim::Dim;
use crate::exchange::Wire;
use crate::Vec3;
use serde::{Deserialize, Serialize};

/// Particle kind codes, as written to the `kind` output array.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum Kind {
    /// Moving water.
    Fluid = 0,
    /// Fixed wall (tank face, obstacle, terrain, building) with a virtual marker.
    Wall = 1,
    /// Inflow buffer particle (outside an inlet face): a fluid row of the neighbour sums and of
    /// the PPE, but kinematically prescribed: the step keeps the velocity it was given (the
    /// inflow boundary sets it to u(t) before each step) and moves it with that velocity. It
    /// becomes `Fluid` when it crosses the inlet face (tsph-run inflow/, docs/boundaries.md); a
    /// fluid particle that leaves through the face of a withdrawing inlet becomes `Inflow`.
    Inflow = 2,
}

impl Kind {
    /// The kind of code `c` (the `repr(u8)` value), if any.
    pub fn from_code(c: u8) -> Option<Kind> {
        [Kind::Fluid, Kind::Wall, Kind::Inflow]
            .into_iter()
            .find(|&k| k as u8 == c)
    }

    /// Fluid or inflow buffer: the particles that move, carry neighbour lists and PPE fluid rows.
    #[inline]
    pub fn moves(self) -> bool {
        matches!(self, Kind::Fluid | Kind::Inflow)
    }
}

/// Body id of fluid particles.
pub const NO_BODY: i32 = -1;

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Particles {
    /// Position x (m).
    pub pos: Vec<Vec3>,
    /// Velocity u (m/s). For walls: the velocity mirrored from the virtual marker.
    pub vel: Vec<Vec3>,
    /// Density rho (kg/m^3): summation density for fluid, rho0 for walls.
    pub rho: Vec<f64>,
    /// Pressure p (Pa). For walls: the virtual-marker (Neumann) value.
    pub p: Vec<f64>,
    /// Pressure rate of the last step (p^n - p^(n-1)) / dt (Pa/s): the PPE starts from
    /// p^n + dt dp/dt (`step.rs`). 0 for new particles.
    pub p_rate: Vec<f64>,
    /// Mass m (kg).
    pub mass: Vec<f64>,
    /// Kind code (see [`Kind`]).
    pub kind: Vec<Kind>,
    /// Free-surface flag (fluid only): Dirichlet p = 0.
    pub surface: Vec<bool>,
    /// Stable global id (survives reordering, restarts and, later, migration between ranks).
    pub id: Vec<u64>,
    /// Walls: nearest point on the wall surface x_w (m).
    pub wall_point: Vec<Vec3>,
    /// Walls: unit outward normal of the wall surface at x_w (pointing into the fluid).
    pub normal: Vec<Vec3>,
    /// Walls: body id (index into the case's list of solids); fluid: [`NO_BODY`].
    pub body: Vec<i32>,
    /// Number of particles owned by this rank (the rest are halo copies).
    pub n_owned: usize,
    /// The id the next created particle gets.
    pub next_id: u64,
}

/// The per-particle arrays, named once: `each_array!(parts, visitor)` destructures `parts` (a
/// `&Particles` or `&mut Particles`) exhaustively and calls `visitor.visit(name, array)` for
/// every array in this order, the field order of the halo messages (exchange.rs). A field
/// added to [`Particles`] fails to compile here until it is listed (the pattern has no `..`),
/// and every listed field is both destructured and visited; so the reordering operations and
/// the exchange between ranks cannot forget it.
macro_rules! each_array {
    ($s:expr, $v:expr) => {
        each_array!(@ $s, $v; pos, vel, rho, p, p_rate, mass, kind, surface, id, wall_point,
            normal, body)
    };
    (@ $s:expr, $v:expr; $($f:ident),*) => {{
        let Particles { $($f,)* n_owned: _, next_id: _ } = $s;
        $( $v.visit(stringify!($f), $f); )*
    }};
}

/// Reads every per-particle array of a [`Particles`] ([`Particles::visit_arrays`]).
pub trait ArrayVisitor {
    fn visit<T: Wire>(&mut self, name: &'static str, array: &[T]);
}

/// Changes every per-particle array of a [`Particles`] ([`Particles::visit_arrays_mut`]).
pub trait ArrayVisitorMut {
    fn visit<T: Wire>(&mut self, name: &'static str, array: &mut Vec<T>);
}

/// What a step leaves in a particle, as bits: position, velocity, pressure, density and the
/// free-surface flag ([`Particles::state_bits`]).
pub type StateBits = ([u64; 3], [u64; 3], u64, u64, bool);

impl Particles {
    /// The state of particle `i` as bits, for comparing runs bit for bit (the N-rank step
    /// against the one-rank step: ranks.rs's tests, tsph-mpi's self-test).
    pub fn state_bits(&self, i: usize) -> StateBits {
        let b = |v: Vec3| v.to_array().map(f64::to_bits);
        (
            b(self.pos[i]),
            b(self.vel[i]),
            self.p[i].to_bits(),
            self.rho[i].to_bits(),
            self.surface[i],
        )
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    pub fn is_fluid(&self, i: usize) -> bool {
        self.kind[i] == Kind::Fluid
    }

    pub fn count(&self, kind: Kind) -> usize {
        self.kind.iter().filter(|&&k| k == kind).count()
    }

    /// Append a fluid particle.
    pub fn push_fluid(&mut self, x: Vec3, u: Vec3, rho0: f64, mass: f64) {
        let id = self.next_id();
        self.push_raw(
            x,
            u,
            rho0,
            mass,
            Kind::Fluid,
            id,
            Vec3::ZERO,
            Vec3::ZERO,
            NO_BODY,
        );
    }

    /// Append an inflow buffer particle (see [`Kind::Inflow`]) with prescribed velocity `u`.
    pub fn push_inflow(&mut self, x: Vec3, u: Vec3, rho0: f64, mass: f64) {
        let id = self.next_id();
        self.push_raw(
            x,
            u,
            rho0,
            mass,
            Kind::Inflow,
            id,
            Vec3::ZERO,
            Vec3::ZERO,
            NO_BODY,
        );
    }

    /// Append a wall particle with its nearest wall-surface point, outward normal and body id.
    pub fn push_wall(
        &mut self,
        x: Vec3,
        wall_point: Vec3,
        normal: Vec3,
        body: i32,
        rho0: f64,
        mass: f64,
    ) {
        let id = self.next_id();
        self.push_raw(
            x,
            Vec3::ZERO,
            rho0,
            mass,
            Kind::Wall,
            id,
            wall_point,
            normal,
            body,
        );
    }

    #[allow(clippy::too_many_arguments)]
    fn push_raw(
        &mut self,
        x: Vec3,
        u: Vec3,
        rho: f64,
        mass: f64,
        kind: Kind,
        id: u64,
        wall_point: Vec3,
        normal: Vec3,
        body: i32,
    ) {
        self.pos.push(x);
        self.vel.push(u);
        self.rho.push(rho);
        self.p.push(0.0);
        self.p_rate.push(0.0);
        self.mass.push(mass);
        self.kind.push(kind);
        self.surface.push(false);
        self.id.push(id);
        self.wall_point.push(wall_point);
        self.normal.push(normal);
        self.body.push(body);
        self.n_owned = self.pos.len();
    }

    fn next_id(&mut self) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        id
    }

    /// Reorder every array by `perm` (new index k holds old particle `perm[k]`).
    pub fn permute(&mut self, perm: &[usize]) {
        assert_eq!(
            perm.len(),
            self.len(),
            "a permutation must name every particle"
        );
        self.gather(perm);
    }

    /// Keep only the particles for which `keep[i]` is true (order preserved).
    pub fn retain(&mut self, keep: &[bool]) {
        assert_eq!(keep.len(), self.len());
        let subset: Vec<usize> = (0..self.len()).filter(|&i| keep[i]).collect();
        self.gather(&subset);
        self.n_owned = self.len();
    }

    /// New arrays made of the particles `idx` (in that order).
    fn gather(&mut self, idx: &[usize]) {
        struct Take<'a>(&'a [usize]);
        impl ArrayVisitorMut for Take<'_> {
            fn visit<T: Wire>(&mut self, _: &'static str, v: &mut Vec<T>) {
                use rayon::prelude::*;
                *v = self.0.par_iter().map(|&i| v[i]).collect();
            }
        }
        self.visit_arrays_mut(&mut Take(idx));
    }

    /// Drop the halo copies (`n_owned..len()`), keep the owned particles.
    pub fn drop_halo(&mut self) {
        struct Truncate(usize);
        impl ArrayVisitorMut for Truncate {
            fn visit<T: Wire>(&mut self, _: &'static str, v: &mut Vec<T>) {
                v.truncate(self.0);
            }
        }
        self.visit_arrays_mut(&mut Truncate(self.n_owned));
    }

    /// Call `v.visit(name, array)` for every per-particle array, in the fixed order of
    /// `each_array!` (the halo message order).
    pub fn visit_arrays<V: ArrayVisitor>(&self, v: &mut V) {
        each_array!(self, v)
    }

    /// [`Self::visit_arrays`] with mutable arrays (they must keep one common length).
    pub fn visit_arrays_mut<V: ArrayVisitorMut>(&mut self, v: &mut V) {
        each_array!(self, v)
    }

    /// Bytes held per particle by the arrays above.
    pub fn bytes_per_particle() -> usize {
        4 * std::mem::size_of::<Vec3>()
            + 4 * std::mem::size_of::<f64>()
            + std::mem::size_of::<Kind>()
            + std::mem::size_of::<bool>()
            + std::mem::size_of::<u64>()
            + std::mem::size_of::<i32>()
    }

    /// Dimension check helper: in 2D every y coordinate must be zero.
    pub fn check_plane(&self, dim: Dim) -> bool {
        dim == Dim::Three || self.pos.iter().all(|x| x.y == 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retain_keeps_the_marked_particles_in_order() {
        let mut p = Particles::default();
        for k in 0..5 {
            p.push_fluid(Vec3::new(k as f64, 0.0, 0.0), Vec3::ZERO, 1000.0, 1.0);
        }
        p.push_wall(Vec3::splat(9.0), Vec3::ZERO, Vec3::Z, 3, 1000.0, 1.0);
        p.retain(&[true, false, true, false, true, true]);
        assert_eq!(p.len(), 4);
        assert_eq!(p.n_owned, 4);
        assert_eq!(p.id, vec![0, 2, 4, 5]);
        assert_eq!(p.body, vec![NO_BODY, NO_BODY, NO_BODY, 3]);
        assert_eq!(p.pos[1].x, 2.0);
        // New particles keep getting fresh ids.
        p.push_fluid(Vec3::ZERO, Vec3::ZERO, 1000.0, 1.0);
        assert_eq!(*p.id.last().unwrap(), 6);
    }
}
