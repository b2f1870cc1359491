//! Open boundaries: inlets fed by a prescribed water level eta(t) and normal velocity u(t) (the
//! form a wide-area tsunami model gives, ../shared/docs/roadmap.md item 3), or by eta(t) alone
//! with u from the linear long-wave relation ([`series`]), and outlets where water leaves.
//! docs/boundaries.md describes the method; this module holds all of it except the one solver
//! hook ([`Kind::Inflow`] particles end a step with the velocity the update prescribed,
//! step.rs).
//! The time series are in [`series`], the checks before a run in [`check`], the active
//! absorption of a long-wave inlet (`absorbing = true`: u and the buffer's level from the level
//! measured at the face) in [`absorb`].
//!
//! Inlet on the face plane x_a = c with inward normal n (e.g. x_min: n = +x):
//! * s = distance outside the face along -n (s > 0 outside). The buffer is the slab
//!   0 <= s < L dx (L = the wall layers, so a fluid particle at the face has full support) over
//!   the inlet's part of the face. Its rows are the model lattice's rows, z = z_l + (j + 1/2) dx
//!   with centres above the inlet floor ([`OpenBoundaries::row_floor`]; 3D: the transverse
//!   horizontal coordinate on rows anchored at the inlet's side edge); along s the particles of
//!   a row are dx apart.
//! * Before every step ([`OpenBoundaries::update`], time t):
//!   1. a fluid particle of the slab with s >= 0 has left the domain through the face (counted
//!      as withdrawn): while u(t) < 0 (a long-wave inlet below the still level) it becomes a
//!      buffer particle (`Inflow`, density rho0), otherwise it is dropped (the buffer moving in
//!      holds the water outside the face in its rows already);
//!   2. a buffer particle with s < 0 has crossed the face: it becomes `Fluid` (counted as
//!      injected); one with s >= L dx has left the back of the slab (u < 0): it is dropped;
//!   3. a buffer particle whose row centre is at or above eta(t) is dropped (it is not water of
//!      the domain, so neither drop enters the mass balance): the buffer holds exactly the rows
//!      below the current level;
//!   4. every remaining buffer particle gets the velocity u(t) n (outwards when u < 0, so the
//!      pressure at the face falls and draws the water next to it out);
//!   5. every row whose centre lies below eta(t) is topped up behind its last particle, at
//!      s_last + dx while that is < L dx; a row that has no particle yet (eta rose) is filled
//!      at s = phi + k dx, phi the phase of the inlet's buffer (s mod dx of its first particle;
//!      0.5 dx in an empty buffer), so the new row lines up with its neighbours; new particles
//!      start from the hydrostatic pressure rho0 g (eta - z).
//! * On N ranks each rank decides for its owned particles; the face levels, each row's last s
//!   and the buffer's phase (that of its first particle in the one-rank order) are taken over
//!   all ranks, so every rank makes the same list of new particles and adds those of its own
//!   cells (docs/scaling.md).
//! * An absorbing inlet ([`absorb`]) takes, per lattice column of the face, u from the incident
//!   and the measured elevation and its buffer level from the measured one: eta(t) and u(t)
//!   above are then those of the column (withdrawal, step 1, per column).
//! * The buffer stands on wall particles (L lattice layers below its lowest row, surface point
//!   on the inlet floor, under the whole slab) built with the model, so the floor's virtual
//!   markers hold the buffer's hydrostatic pressure.
//! * Outlets: a fluid particle beyond an outlet's face plane is removed and counted for that
//!   outlet. The run loop's domain-box removal (n_removed) counts what leaves elsewhere.
//! * Mass balance in particles (summary.json `mass_balance`):
//!   initial + injected - withdrawn - removed_outlets - removed_lost - present = 0, exactly.

pub mod absorb;
pub mod check;
pub mod series;

pub use check::{check, resolve_paths};
pub use series::{Series, MAX_GAP_FACTOR};

use crate::build::{vec3, wall_layers, TANK_BODY};
use crate::case::{Case, Face, Inlet};
use serde::{Deserialize, Serialize};
use tsph_core::dim::Dim;
use tsph_core::params::SolverParams;
use tsph_core::particles::{Kind, Particles};
use tsph_core::ranks::Ranks;
use tsph_core::Vec3;

/// An inlet resolved to 3D.
#[derive(Clone, Debug)]
pub struct ResolvedInlet {
    pub name: String,
    /// Normal axis (0 = x, 1 = y) and whether the face is the upper one.
    pub axis: usize,
    pub upper: bool,
    /// Face plane coordinate c (m).
    pub plane: f64,
    /// Inward unit normal n.
    pub n_in: Vec3,
    /// Corners of the inlet's part of the face (normal component = plane); lo.z is the floor.
    pub lo: Vec3,
    pub hi: Vec3,
    pub series: Series,
    /// The absorption rule (`absorbing = true`).
    pub absorbing: Option<absorb::Absorbing>,
}

impl ResolvedInlet {
    /// s: distance outside the face (> 0 outside).
    fn s(&self, x: Vec3) -> f64 {
        if self.upper {
            x[self.axis] - self.plane
        } else {
            self.plane - x[self.axis]
        }
    }

    /// Point at distance s outside the face with transverse coordinates of `x`.
    fn at_s(&self, x: Vec3, s: f64) -> Vec3 {
        let mut p = x;
        p[self.axis] = if self.upper {
            self.plane + s
        } else {
            self.plane - s
        };
        p
    }

    /// The transverse horizontal axis (3D): 1 for x faces, 0 for y faces.
    fn side_axis(&self) -> usize {
        1 - self.axis
    }
}

/// A resolved outlet.
#[derive(Clone, Debug)]
pub struct ResolvedOutlet {
    pub name: String,
    pub axis: usize,
    pub upper: bool,
    pub plane: f64,
}

/// Counters carried in the run state (checkpointed).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OpenState {
    /// Particles injected (buffer -> fluid) per inlet.
    pub injected: Vec<u64>,
    /// Particles withdrawn (fluid that left through the face outwards) per inlet.
    pub withdrawn: Vec<u64>,
    /// Particles removed per outlet.
    pub removed: Vec<u64>,
}

impl OpenState {
    /// The counters of all ranks (each rank counts its owned particles; itself on one rank).
    /// Collective.
    pub fn summed(&self, ranks: &Ranks) -> OpenState {
        let sum = |v: &[u64]| -> Vec<u64> {
            let local: Vec<f64> = v.iter().map(|&c| c as f64).collect();
            // Counts below 2^53 add exactly in f64.
            ranks
                .sum_vec(&local)
                .into_iter()
                .map(|c| c as u64)
                .collect()
        };
        OpenState {
            injected: sum(&self.injected),
            withdrawn: sum(&self.withdrawn),
            removed: sum(&self.removed),
        }
    }
}

/// One outlet's count in summary.json.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NamedCount {
    pub name: String,
    pub count: u64,
}

/// One inlet's counts in summary.json.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct InletCount {
    pub name: String,
    /// Particles injected.
    pub count: u64,
    /// Particles withdrawn.
    pub withdrawn: u64,
}

/// summary.json `mass_balance` (in particles).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct MassBalance {
    /// Fluid particles at t = 0.
    pub initial: u64,
    /// Buffer particles that crossed an inlet face.
    pub injected: u64,
    /// Fluid particles that left through an inlet face outwards.
    pub withdrawn: u64,
    /// Fluid particles removed at outlets.
    pub removed_outlets: u64,
    /// Fluid particles removed elsewhere (outside the domain box, non-finite): `n_removed`.
    pub removed_lost: u64,
    /// Fluid particles in the domain at the end.
    pub present: u64,
    /// initial + injected - withdrawn - removed_outlets - removed_lost - present (0 when
    /// nothing is lost).
    pub balance_error: i64,
    pub inlets: Vec<InletCount>,
    pub outlets: Vec<NamedCount>,
}

/// The open boundaries of a case.
#[derive(Clone, Debug, Default)]
pub struct OpenBoundaries {
    pub inlets: Vec<ResolvedInlet>,
    pub outlets: Vec<ResolvedOutlet>,
    dx: f64,
    /// z of a plane of the particles' lattice (cell centres z_lattice + (k + 1/2) dx): the
    /// buffers' rows continue the water's rows.
    z_lattice: f64,
    layers: i64,
    kernel: Option<tsph_core::kernel::Kernel>,
    dim: Option<Dim>,
    rho0: f64,
    g: f64,
    mass: f64,
}

fn face_axis(f: Face) -> (usize, bool) {
    f.axis_side()
}

/// Corners of an inlet's part of its face (normal component = plane).
fn extent(
    c: &Case,
    inlet: &Inlet,
    tmin: Vec3,
    tmax: Vec3,
    plane: f64,
    axis: usize,
) -> (Vec3, Vec3) {
    let mut lo = inlet.min.as_deref().map(vec3).unwrap_or(tmin);
    let mut hi = inlet.max.as_deref().map(vec3).unwrap_or(tmax);
    lo[axis] = plane;
    hi[axis] = plane;
    if c.dimension == 2 {
        lo.y = 0.0;
        hi.y = 0.0;
    }
    (lo, hi)
}

impl OpenBoundaries {
    /// Resolve the inlets and outlets of a checked case (reads the hydrographs); `z_lattice`: z
    /// of a plane of the model's lattice (its cells' lower faces).
    pub fn new(
        case: &Case,
        params: &SolverParams,
        mass: f64,
        z_lattice: f64,
    ) -> Result<OpenBoundaries, String> {
        let mut ob = OpenBoundaries {
            dx: params.dx,
            z_lattice,
            kernel: Some(params.kernel()),
            layers: wall_layers(params),
            dim: Some(params.dim),
            rho0: params.rho0,
            g: case.physics.gravity,
            mass,
            ..Default::default()
        };
        let Some(tank) = &case.tank else {
            return Ok(ob);
        };
        let (tmin, tmax) = (vec3(&tank.min), vec3(&tank.max));
        for inlet in &case.inlet {
            let (axis, upper) = face_axis(inlet.face);
            let plane = if upper { tmax[axis] } else { tmin[axis] };
            let (lo, hi) = extent(case, inlet, tmin, tmax, plane, axis);
            let mut n_in = Vec3::ZERO;
            n_in[axis] = if upper { -1.0 } else { 1.0 };
            let lw = check::long_wave(case, inlet, lo.z);
            let series = series::series_of(inlet, lw)
                .map_err(|e| format!("inlet {}: {}", inlet.name, e.message))?;
            // The datum is read from the particles at t = 0 (`read_datums`).
            let absorbing = lw
                .filter(|_| inlet.absorbing)
                .map(|long_wave| absorb::Absorbing {
                    long_wave,
                    datum: long_wave.level,
                });
            ob.inlets.push(ResolvedInlet {
                name: inlet.name.clone(),
                axis,
                upper,
                plane,
                n_in,
                lo,
                hi,
                series,
                absorbing,
            });
        }
        for o in &case.outlet {
            let (axis, upper) = face_axis(o.face);
            ob.outlets.push(ResolvedOutlet {
                name: o.name.clone(),
                axis,
                upper,
                plane: if upper { tmax[axis] } else { tmin[axis] },
            });
        }
        Ok(ob)
    }

    pub fn is_empty(&self) -> bool {
        self.inlets.is_empty() && self.outlets.is_empty()
    }

    fn three_d(&self) -> bool {
        self.dim == Some(Dim::Three)
    }

    /// The lower face of an inlet's lowest buffer row: the lattice plane under the lowest cell
    /// centre above the inlet floor. The buffer's rows are the lattice's (a floor between two
    /// lattice planes, as a DEM's bed is, does not shift them off the water's rows inside), and
    /// the water they stand for starts here.
    fn row_floor(&self, inl: &ResolvedInlet) -> f64 {
        let k = ((inl.lo.z - self.z_lattice) / self.dx - 0.5 + 1e-9).ceil();
        self.z_lattice + k * self.dx
    }

    /// Lattice rows of an inlet: transverse (side coordinate, z) centres of the rows whose cell
    /// lies inside the inlet's part of the face (2D: side coordinate 0), z from
    /// [`Self::row_floor`].
    fn rows(&self, inl: &ResolvedInlet) -> Vec<(f64, f64)> {
        let dx = self.dx;
        let z0 = self.row_floor(inl);
        let nz = ((inl.hi.z - z0) / dx + 1e-9).floor() as i64;
        let side: Vec<f64> = if self.three_d() {
            let a = inl.side_axis();
            let n = ((inl.hi[a] - inl.lo[a]) / dx + 1e-9).floor() as i64;
            (0..n).map(|i| inl.lo[a] + (i as f64 + 0.5) * dx).collect()
        } else {
            vec![0.0]
        };
        let mut out = Vec::new();
        for j in 0..nz {
            for &y in &side {
                out.push((y, z0 + (j as f64 + 0.5) * dx));
            }
        }
        out
    }

    /// Lattice columns of an inlet's face (3D: dx wide along the face; 2D: one).
    fn columns(&self, inl: &ResolvedInlet) -> usize {
        if self.three_d() {
            let a = inl.side_axis();
            (((inl.hi[a] - inl.lo[a]) / self.dx + 1e-9).floor() as usize).max(1)
        } else {
            1
        }
    }

    /// The column (index into [`Self::columns`]) of a position over the inlet's face.
    fn column(&self, inl: &ResolvedInlet, x: Vec3) -> usize {
        let n = self.columns(inl) as i64;
        self.row_key(inl, x).0.clamp(0, n - 1) as usize
    }

    /// Row index key of a position (side index, z index) relative to the inlet's rows.
    fn row_key(&self, inl: &ResolvedInlet, x: Vec3) -> (i64, i64) {
        let dx = self.dx;
        let side = if self.three_d() {
            let a = inl.side_axis();
            ((x[a] - inl.lo[a]) / dx).floor() as i64
        } else {
            0
        };
        (side, ((x.z - self.row_floor(inl)) / dx).floor() as i64)
    }

    /// Whether x lies in the buffer slab of the inlet (s in [-dx, (L + 1) dx], transverse inside).
    fn in_slab(&self, inl: &ResolvedInlet, x: Vec3) -> bool {
        let s = inl.s(x);
        let l = self.layers as f64 * self.dx;
        let a = inl.side_axis();
        s >= -self.dx
            && s <= l + self.dx
            && x.z >= inl.lo.z
            && x.z <= inl.hi.z
            && (!self.three_d() || (x[a] >= inl.lo[a] && x[a] <= inl.hi[a]))
    }

    /// The wall particles under every inlet's buffer: `layers` lattice rows below the buffer's
    /// ([`Self::row_floor`]) over the slab 0 < s < L dx, surface point straight above on the
    /// floor, normal +z (tank body).
    pub fn add_walls(&self, parts: &mut Particles) {
        let dx = self.dx;
        for inl in &self.inlets {
            let z0 = self.row_floor(inl);
            let mut seen = std::collections::BTreeSet::new();
            for (y, _) in self.rows(inl) {
                if !seen.insert(y.to_bits()) {
                    continue;
                }
                for k in 0..self.layers {
                    for j in 0..self.layers {
                        let mut x = Vec3::new(0.0, 0.0, z0 - (j as f64 + 0.5) * dx);
                        if self.three_d() {
                            x[inl.side_axis()] = y;
                        }
                        let x = inl.at_s(x, (k as f64 + 0.5) * dx);
                        let wp = Vec3::new(x.x, x.y, inl.lo.z);
                        parts.push_wall(x, wp, Vec3::Z, TANK_BODY, self.rho0, self.mass);
                    }
                }
            }
        }
    }

    /// Apply the open boundaries at time t (see the module doc): inject (or withdraw), trim and
    /// top up the buffers, set their velocities, remove fluid beyond outlets. Returns whether
    /// particles were added, removed or changed kind, and always on the decomposed path (whose
    /// halo copies this drops): the caller must then rebuild the neighbour structures.
    /// Collective on N ranks.
    // Index loops: one index addresses several particle arrays and `keep`.
    #[allow(clippy::needless_range_loop)]
    pub fn update(
        &self,
        parts: &mut Particles,
        time: f64,
        st: &mut OpenState,
        ranks: &mut Ranks,
    ) -> bool {
        if self.is_empty() {
            return false;
        }
        st.injected.resize(self.inlets.len(), 0);
        st.withdrawn.resize(self.inlets.len(), 0);
        st.removed.resize(self.outlets.len(), 0);
        let mut changed = false;
        let n = parts.len();
        let mut keep = vec![true; n];
        // A rank decides for its owned particles (a copy is its owner's to change).
        let owned: Vec<bool> = (0..n).map(|i| ranks.owns(i)).collect();
        // Outlets first (fluid only).
        for i in 0..n {
            if parts.kind[i] != Kind::Fluid || !owned[i] {
                continue;
            }
            let x = parts.pos[i];
            for (k, o) in self.outlets.iter().enumerate() {
                let beyond = if o.upper {
                    x[o.axis] > o.plane
                } else {
                    x[o.axis] < o.plane
                };
                if beyond {
                    keep[i] = false;
                    st.removed[k] += 1;
                    changed = true;
                    break;
                }
            }
        }
        let l = self.layers as f64 * self.dx;
        let mut new: Vec<(Vec3, Vec3, f64)> = Vec::new();
        for (k, inl) in self.inlets.iter().enumerate() {
            let (eta, u) = inl.series.at(time);
            // Per lattice column of the face: the buffer's level (m, z) and u (m/s).
            let cols: Vec<(f64, f64)> = match &inl.absorbing {
                None => vec![(eta, u); self.columns(inl)],
                Some(a) => {
                    let eta_i = if time <= inl.series.end() {
                        eta - a.long_wave.level
                    } else {
                        0.0
                    };
                    let mine: Vec<bool> = keep.iter().zip(&owned).map(|(&k, &o)| k && o).collect();
                    self.face_levels(inl, parts, &mine, ranks)
                        .into_iter()
                        .map(|m| (m, a.velocity(eta_i, m - a.datum)))
                        .collect()
                }
            };
            let top = |c: usize| cols[c].0.min(inl.hi.z);
            let vel = |c: usize| inl.n_in * cols[c].1;
            // Withdrawal: fluid that crossed the face outwards has left the domain. It joins a
            // column's buffer while that moves out (u < 0); a buffer moving in already holds
            // the water outside the face in its rows, so it is dropped there.
            for i in 0..n {
                let x = parts.pos[i];
                if keep[i]
                    && owned[i]
                    && parts.kind[i] == Kind::Fluid
                    && self.in_slab(inl, x)
                    && inl.s(x) >= 0.0
                {
                    if cols[self.column(inl, x)].1 < 0.0 {
                        parts.kind[i] = Kind::Inflow;
                        parts.rho[i] = self.rho0;
                    } else {
                        keep[i] = false;
                    }
                    st.withdrawn[k] += 1;
                    changed = true;
                }
            }
            // Last s per row, and the common phase.
            let mut last: std::collections::BTreeMap<(i64, i64), f64> = Default::default();
            let mut phase = None;
            for i in 0..n {
                if parts.kind[i] != Kind::Inflow || !owned[i] || !self.in_slab(inl, parts.pos[i]) {
                    continue;
                }
                let x = parts.pos[i];
                let s = inl.s(x);
                if s < 0.0 {
                    parts.kind[i] = Kind::Fluid;
                    st.injected[k] += 1;
                    changed = true;
                    continue;
                }
                let c = self.column(inl, x);
                if s >= l || x.z >= top(c) {
                    keep[i] = false;
                    changed = true;
                    continue;
                }
                parts.vel[i] = vel(c);
                phase.get_or_insert(s.rem_euclid(self.dx));
                let e = last.entry(self.row_key(inl, x)).or_insert(s);
                *e = e.max(s);
            }
            // The rows' last s over all ranks (-inf: none on this rank), and the phase of the
            // first buffer particle in the one-rank order: the first owned one of the lowest
            // rank that has one (ranks own consecutive ranges of that order, ranks.rs).
            let rank = ranks.rank() as f64;
            let rows = self.rows(inl);
            let bases: Vec<Vec3> = rows
                .iter()
                .map(|&(y, z)| {
                    let mut base = Vec3::new(0.0, 0.0, z);
                    if self.three_d() {
                        base[inl.side_axis()] = y;
                    }
                    base
                })
                .collect();
            let mut local: Vec<f64> = bases
                .iter()
                .map(|&b| {
                    last.get(&self.row_key(inl, b))
                        .copied()
                        .unwrap_or(f64::NEG_INFINITY)
                })
                .collect();
            local.push(phase.map_or(f64::NEG_INFINITY, |_| -rank));
            let global = ranks.max_vec(&local);
            let first = global[rows.len()];
            let phase = if first.is_finite() {
                let mine = phase.filter(|_| -rank == first);
                ranks.max_vec(&[mine.unwrap_or(f64::NEG_INFINITY)])[0]
            } else {
                0.5 * self.dx
            };
            for (r, &base) in bases.iter().enumerate() {
                let z = base.z;
                let c = self.column(inl, base);
                if z >= top(c) {
                    continue;
                }
                let mut s = match global[r] {
                    s_last if s_last.is_finite() => s_last + self.dx,
                    _ => phase,
                };
                while s < l {
                    new.push((
                        inl.at_s(base, s),
                        vel(c),
                        self.rho0 * self.g * (cols[c].0 - z).max(0.0),
                    ));
                    s += self.dx;
                }
            }
        }
        // On the decomposed path the halo copies go and the set is refreshed after every
        // update: the copies of the buffer would otherwise keep the velocities of the step
        // before, and the halo's order would not have the new particles.
        let many = matches!(ranks, Ranks::Many(_));
        if many || keep.iter().any(|k| !k) {
            ranks.retain(parts, &keep);
        }
        ranks.begin_adding(parts);
        // Every rank takes the same new particles (from the global levels and rows) and adds
        // those whose cells it owns; the ids are those of one rank.
        for (x, u, p) in new {
            if ranks.would_own(x) {
                parts.push_inflow(x, u, self.rho0, self.mass);
                let last = parts.len() - 1;
                parts.p[last] = p;
            } else {
                parts.next_id += 1;
            }
            changed = true;
        }
        many || changed
    }

    /// The mass balance at the end of a run.
    pub fn balance(&self, st: &OpenState, initial: u64, lost: u64, present: u64) -> MassBalance {
        let injected: u64 = st.injected.iter().sum();
        let withdrawn: u64 = st.withdrawn.iter().sum();
        let removed: u64 = st.removed.iter().sum();
        MassBalance {
            initial,
            injected,
            withdrawn,
            removed_outlets: removed,
            removed_lost: lost,
            present,
            balance_error: initial as i64 + injected as i64
                - withdrawn as i64
                - removed as i64
                - lost as i64
                - present as i64,
            inlets: self
                .inlets
                .iter()
                .enumerate()
                .map(|(k, i)| InletCount {
                    name: i.name.clone(),
                    count: st.injected.get(k).copied().unwrap_or(0),
                    withdrawn: st.withdrawn.get(k).copied().unwrap_or(0),
                })
                .collect(),
            outlets: self
                .outlets
                .iter()
                .enumerate()
                .map(|(k, o)| NamedCount {
                    name: o.name.clone(),
                    count: st.removed.get(k).copied().unwrap_or(0),
                })
                .collect(),
        }
    }
}
