//! Open boundaries: inlets fed by a prescribed water level eta(t) and normal velocity u(t) (the
//! form a wide-area tsunami model gives, ../shared/docs/roadmap.md item 3) and outlets where
//! water leaves.
//! docs/boundaries.md describes the method; this module holds all of it except the one solver
//! hook ([`Kind::Inflow`] particles keep their prescribed velocity through a step, step.rs).
//!
//! Inlet on the face plane x_a = c with inward normal n (e.g. x_min: n = +x):
//! * s = distance outside the face along -n (s > 0 outside). The buffer is the slab
//!   0 <= s < L dx (L = the wall layers, so a fluid particle at the face has full support) over
//!   the inlet's part of the face. Its lattice rows sit at z = floor + (j + 1/2) dx (3D: the
//!   transverse horizontal coordinate on floor-anchored rows too); along s the particles of a row
//!   are dx apart.
//! * Before every step ([`OpenBoundaries::update`], time t):
//!   1. a buffer particle with s < 0 has crossed the face: it becomes `Fluid` (counted as
//!      injected);
//!   2. a buffer particle whose row centre is at or above eta(t) is dropped (it is not water of
//!      the domain, so this does not enter the mass balance): the buffer holds exactly the rows
//!      below the current level;
//!   3. every remaining buffer particle gets the velocity u(t) n;
//!   4. every row whose centre lies below eta(t) is topped up behind its last particle, at
//!      s_last + dx while that is < L dx; a row that has no particle yet (eta rose) is filled
//!      at s = phi + k dx, phi the common phase of the inlet's buffer (s mod dx), so the new row
//!      lines up with its neighbours; new particles start from the hydrostatic pressure
//!      rho0 g (eta - z).
//! * The buffer stands on wall particles (L layers below the inlet floor, under the whole slab)
//!   built with the model, so the floor's virtual markers hold the buffer's hydrostatic pressure.
//! * Outlets: a fluid particle beyond an outlet's face plane is removed and counted for that
//!   outlet. The run loop's domain-box removal (n_removed) counts what leaves elsewhere.
//! * Mass balance in particles (summary.json `mass_balance`):
//!   initial + injected - removed_outlets - removed_lost - present = 0, exactly.
//!
//! Hydrographs are linearly interpolated in time; the checks before a run require them to cover
//! [0, end_time], so there is no extrapolation.

use crate::build::{vec3, wall_layers, TANK_BODY};
use crate::case::{Case, Face, Inlet};
use crate::validate::CaseError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tsph_core::dim::Dim;
use tsph_core::params::SolverParams;
use tsph_core::particles::{Kind, Particles};
use tsph_core::Vec3;

/// A hydrograph interval longer than this many times the median interval is a gap.
pub const MAX_GAP_FACTOR: f64 = 10.0;

/// eta(t) and u(t) of an inlet.
#[derive(Clone, Debug, PartialEq)]
pub enum Series {
    Constant {
        eta: f64,
        u: f64,
    },
    Table {
        t: Vec<f64>,
        eta: Vec<f64>,
        u: Vec<f64>,
    },
}

impl Series {
    /// (eta (m), u (m/s)) at time t: linear interpolation, the end values outside the table.
    pub fn at(&self, time: f64) -> (f64, f64) {
        match self {
            Series::Constant { eta, u } => (*eta, *u),
            Series::Table { t, eta, u } => {
                let n = t.len();
                if time <= t[0] {
                    return (eta[0], u[0]);
                }
                if time >= t[n - 1] {
                    return (eta[n - 1], u[n - 1]);
                }
                let k = t.partition_point(|&x| x <= time).clamp(1, n - 1);
                let w = (time - t[k - 1]) / (t[k] - t[k - 1]);
                (
                    eta[k - 1] + w * (eta[k] - eta[k - 1]),
                    u[k - 1] + w * (u[k] - u[k - 1]),
                )
            }
        }
    }
}

/// Read a hydrograph CSV (header with `time`, `eta`, `u`; other columns ignored; `#` lines and
/// blank lines skipped). Errors are (message, fix).
pub fn read_hydrograph(path: &Path) -> Result<Series, (String, String)> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        (
            format!("cannot read the hydrograph {}: {e}", path.display()),
            "check the path (relative paths are relative to the case file)".to_string(),
        )
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err((
            format!("the hydrograph {} is empty", path.display()),
            "write a header `time,eta,u` and one row per time".into(),
        ));
    };
    let cols: Vec<String> = header.split(',').map(|c| c.trim().to_lowercase()).collect();
    let col = |name: &str| cols.iter().position(|c| c == name);
    let (Some(ct), Some(ce), Some(cu)) = (col("time"), col("eta"), col("u")) else {
        return Err((
            format!(
                "the hydrograph {} needs the columns time, eta, u; its header is `{header}`",
                path.display()
            ),
            "name the columns time (s), eta (m), u (m/s)".into(),
        ));
    };
    let (mut t, mut eta, mut u) = (Vec::new(), Vec::new(), Vec::new());
    for (ln, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |k: usize, name: &str| -> Result<f64, (String, String)> {
            f.get(k)
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    (
                        format!(
                            "hydrograph {} line {}: `{}` is not a finite number for {name}",
                            path.display(),
                            ln + 1,
                            f.get(k).unwrap_or(&"")
                        ),
                        "every row needs finite numbers for time, eta and u".into(),
                    )
                })
        };
        t.push(get(ct, "time")?);
        eta.push(get(ce, "eta")?);
        u.push(get(cu, "u")?);
    }
    Ok(Series::Table { t, eta, u })
}

/// Checks of a series for an inlet with floor z `floor` (m) in a run to `end_time` (s). Errors
/// are (message, fix).
pub fn check_series(s: &Series, floor: f64, end_time: f64) -> Result<(), (String, String)> {
    let (t, eta, u) = match s {
        Series::Constant { eta, u } => (vec![0.0], vec![*eta], vec![*u]),
        Series::Table { t, eta, u } => (t.clone(), eta.clone(), u.clone()),
    };
    if let Series::Table { .. } = s {
        if t.len() < 2 {
            return Err((
                format!(
                    "the hydrograph has {} row(s), at least 2 are needed",
                    t.len()
                ),
                "give the series over the whole run (or use constant eta and u)".into(),
            ));
        }
        for k in 1..t.len() {
            if t[k] <= t[k - 1] {
                return Err((
                    format!(
                        "hydrograph times must increase strictly: row {} has time {} after {}",
                        k + 1,
                        t[k],
                        t[k - 1]
                    ),
                    "sort the rows by time and drop duplicate times".into(),
                ));
            }
        }
        let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        dts.sort_by(f64::total_cmp);
        let median = dts[dts.len() / 2];
        for k in 1..t.len() {
            if t[k] - t[k - 1] > MAX_GAP_FACTOR * median {
                return Err((
                    format!(
                        "hydrograph gap from t = {} s to {} s ({} s, more than {MAX_GAP_FACTOR} \
                         times the median interval {median} s)",
                        t[k - 1],
                        t[k],
                        t[k] - t[k - 1]
                    ),
                    "fill the gap with the missing rows (the series is interpolated linearly)"
                        .into(),
                ));
            }
        }
        if t[0] > 0.0 || t[t.len() - 1] < end_time {
            return Err((
                format!(
                    "the hydrograph covers t = {} .. {} s, the run needs 0 .. {end_time} s",
                    t[0],
                    t[t.len() - 1]
                ),
                "extend the series (values are not extrapolated) or shorten end_time".into(),
            ));
        }
    }
    for k in 0..t.len() {
        if !eta[k].is_finite() || !u[k].is_finite() {
            return Err((
                "eta and u must be finite numbers".into(),
                "give numbers".into(),
            ));
        }
        if eta[k] < floor {
            return Err((
                format!(
                    "negative depth at t = {} s: eta = {} m is below the inlet floor z = {floor} m",
                    t[k], eta[k]
                ),
                "eta is the water-surface elevation z, not the depth; it must be >= the floor \
                 (the inlet's min z, default the tank bottom)"
                    .into(),
            ));
        }
        if u[k] < 0.0 {
            return Err((
                format!(
                    "u = {} m/s at t = {} s is negative: an inlet only injects",
                    u[k], t[k]
                ),
                "u is the velocity into the domain, >= 0; model outflow with an [[outlet]]".into(),
            ));
        }
    }
    Ok(())
}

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
    /// Particles removed per outlet.
    pub removed: Vec<u64>,
}

/// One inlet's or outlet's count in summary.json.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NamedCount {
    pub name: String,
    pub count: u64,
}

/// summary.json `mass_balance` (in particles).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct MassBalance {
    /// Fluid particles at t = 0.
    pub initial: u64,
    /// Buffer particles that crossed an inlet face.
    pub injected: u64,
    /// Fluid particles removed at outlets.
    pub removed_outlets: u64,
    /// Fluid particles removed elsewhere (outside the domain box, non-finite): `n_removed`.
    pub removed_lost: u64,
    /// Fluid particles in the domain at the end.
    pub present: u64,
    /// initial + injected - removed_outlets - removed_lost - present (0 when nothing is lost).
    pub balance_error: i64,
    pub inlets: Vec<NamedCount>,
    pub outlets: Vec<NamedCount>,
}

/// The open boundaries of a case.
#[derive(Clone, Debug, Default)]
pub struct OpenBoundaries {
    pub inlets: Vec<ResolvedInlet>,
    pub outlets: Vec<ResolvedOutlet>,
    dx: f64,
    layers: i64,
    dim: Option<Dim>,
    rho0: f64,
    g: f64,
    mass: f64,
}

fn face_axis(f: Face) -> (usize, bool) {
    f.axis_side()
}

fn case_error(file: &str, field: String, message: String, fix: Option<String>) -> CaseError {
    CaseError {
        file: file.into(),
        field,
        message,
        fix,
    }
}

/// The series of an inlet (reads the hydrograph).
fn series_of(inlet: &Inlet) -> Result<Series, (String, String)> {
    match (&inlet.hydrograph, inlet.eta, inlet.u) {
        (Some(path), None, None) => read_hydrograph(Path::new(path)),
        (None, Some(eta), Some(u)) => Ok(Series::Constant { eta, u }),
        _ => Err((
            "give either `hydrograph` or both `eta` and `u`".into(),
            "hydrograph = \"file.csv\" (columns time, eta, u), or eta = <m> and u = <m/s>".into(),
        )),
    }
}

/// Make every inlet's hydrograph path absolute (relative paths are relative to the case file).
pub fn resolve_paths(case: &mut Case, file: &str) {
    let dir = Path::new(file)
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    for inlet in &mut case.inlet {
        if let Some(h) = inlet.hydrograph.as_mut() {
            let p = PathBuf::from(&*h);
            if p.is_relative() {
                let full = dir.join(&p);
                *h = full.canonicalize().unwrap_or(full).display().to_string();
            }
        }
    }
}

/// Check the inlets and outlets of a case (a tank is required; faces open; extents on the face;
/// hydrographs sorted, gap-free, finite, non-negative depth, covering the run).
pub fn check(c: &Case, file: &str) -> Result<(), CaseError> {
    if c.inlet.is_empty() && c.outlet.is_empty() {
        return Ok(());
    }
    let Some(tank) = &c.tank else {
        return Err(case_error(
            file,
            if c.inlet.is_empty() {
                "outlet"
            } else {
                "inlet"
            }
            .into(),
            "inlets and outlets are faces of the [tank]; the case has none".into(),
            Some("add a [tank] whose open faces carry the inlets and outlets".into()),
        ));
    };
    let d = c.dimension;
    let open_face = |field: String, f: Face, what: &str| -> Result<(), CaseError> {
        if d == 2 && matches!(f, Face::YMin | Face::YMax) {
            return Err(case_error(
                file,
                field,
                "y faces do not exist in 2D".into(),
                Some("use x_min, x_max, z_min or z_max".into()),
            ));
        }
        if tank.walls.contains(&f) {
            let name = serde_json::to_string(&f).unwrap_or_default();
            return Err(case_error(
                file,
                field,
                format!(
                    "{name} is a wall of the tank (tank.walls); an {what} must be on an open \
                     face of the domain boundary"
                ),
                Some(format!(
                    "remove {name} from tank.walls, or put the {what} on an open face"
                )),
            ));
        }
        Ok(())
    };
    let (tmin, tmax) = (vec3(&tank.min), vec3(&tank.max));
    let mut inlet_faces = Vec::new();
    for (k, inlet) in c.inlet.iter().enumerate() {
        let field = format!("inlet[{k}] ({})", inlet.name);
        open_face(format!("{field}.face"), inlet.face, "inlet")?;
        let (axis, upper) = face_axis(inlet.face);
        if axis == 2 {
            return Err(case_error(
                file,
                format!("{field}.face"),
                "an inlet must be on a side face (x_min, x_max, y_min, y_max): it prescribes a \
                 water level"
                    .into(),
                None,
            ));
        }
        if c.inlet[..k].iter().any(|o| o.face == inlet.face) {
            return Err(case_error(
                file,
                format!("{field}.face"),
                "another inlet is on the same face".into(),
                Some("one inlet per face".into()),
            ));
        }
        inlet_faces.push(inlet.face);
        let plane = if upper { tmax[axis] } else { tmin[axis] };
        let (lo, hi) = extent(c, inlet, tmin, tmax, plane, axis);
        for (name, v) in [("min", &inlet.min), ("max", &inlet.max)] {
            let Some(v) = v else { continue };
            let fld = format!("{field}.{name}");
            if v.len() != d || v.iter().any(|x| !x.is_finite()) {
                return Err(case_error(
                    file,
                    fld,
                    format!("needs {d} finite components"),
                    Some(if d == 2 { "[x, z]" } else { "[x, y, z]" }.into()),
                ));
            }
            let p = vec3(v);
            if (p[axis] - plane).abs() > 1e-9 * c.spacing.max(1.0) {
                let an = ["x", "y", "z"][axis];
                return Err(case_error(
                    file,
                    fld,
                    format!(
                        "is not on the inlet's face: {an} = {} but the face lies at {an} = \
                         {plane} (the inlet must be on the domain boundary)",
                        p[axis]
                    ),
                    Some(format!("set its {an} component to {plane}")),
                ));
            }
            let eps = 1e-9 * c.spacing;
            let outside = (0..3)
                .any(|a| (d == 3 || a != 1) && (p[a] < tmin[a] - eps || p[a] > tmax[a] + eps));
            if outside {
                return Err(case_error(
                    file,
                    fld,
                    format!(
                        "lies outside the tank face ({:?} .. {:?})",
                        tank.min, tank.max
                    ),
                    Some("keep the inlet within the face".into()),
                ));
            }
        }
        if (0..3).any(|a| a != axis && (d == 3 || a != 1) && lo[a] >= hi[a]) {
            return Err(case_error(
                file,
                field.clone(),
                "min must be below max in the components along the face".into(),
                None,
            ));
        }
        let series = series_of(inlet).map_err(|(m, f)| {
            let fld = if inlet.hydrograph.is_some() {
                format!("{field}.hydrograph")
            } else {
                field.clone()
            };
            case_error(file, fld, m, Some(f))
        })?;
        check_series(&series, lo.z, c.end_time).map_err(|(m, f)| {
            let fld = if inlet.hydrograph.is_some() {
                format!("{field}.hydrograph")
            } else {
                format!("{field}.eta")
            };
            case_error(file, fld, m, Some(f))
        })?;
    }
    for (k, o) in c.outlet.iter().enumerate() {
        let field = format!("outlet[{k}] ({})", o.name);
        open_face(format!("{field}.face"), o.face, "outlet")?;
        if inlet_faces.contains(&o.face) {
            return Err(case_error(
                file,
                format!("{field}.face"),
                "an inlet is on the same face".into(),
                Some("put the outlet on another open face".into()),
            ));
        }
        if c.outlet[..k].iter().any(|p| p.face == o.face) {
            return Err(case_error(
                file,
                format!("{field}.face"),
                "another outlet is on the same face".into(),
                None,
            ));
        }
    }
    Ok(())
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
    /// Resolve the inlets and outlets of a checked case (reads the hydrographs).
    pub fn new(case: &Case, params: &SolverParams, mass: f64) -> Result<OpenBoundaries, String> {
        let mut ob = OpenBoundaries {
            dx: params.dx,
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
            let series = series_of(inlet).map_err(|(m, _)| format!("inlet {}: {m}", inlet.name))?;
            ob.inlets.push(ResolvedInlet {
                name: inlet.name.clone(),
                axis,
                upper,
                plane,
                n_in,
                lo,
                hi,
                series,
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

    /// Lattice rows of an inlet: transverse (side coordinate, z) centres of rows whose centre is
    /// inside the inlet's part of the face (2D: side coordinate 0).
    fn rows(&self, inl: &ResolvedInlet) -> Vec<(f64, f64)> {
        let dx = self.dx;
        let nz = ((inl.hi.z - inl.lo.z) / dx + 1e-9).floor() as i64;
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
                out.push((y, inl.lo.z + (j as f64 + 0.5) * dx));
            }
        }
        out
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
        (side, ((x.z - inl.lo.z) / dx).floor() as i64)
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

    /// The wall particles under every inlet's buffer: `layers` rows below the floor over the
    /// slab 0 < s < L dx, surface point straight above on the floor, normal +z (tank body).
    pub fn add_walls(&self, parts: &mut Particles) {
        let dx = self.dx;
        for inl in &self.inlets {
            let mut seen = std::collections::BTreeSet::new();
            for (y, _) in self.rows(inl) {
                if !seen.insert(y.to_bits()) {
                    continue;
                }
                for k in 0..self.layers {
                    for j in 0..self.layers {
                        let mut x = Vec3::new(0.0, 0.0, inl.lo.z - (j as f64 + 0.5) * dx);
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

    /// Apply the open boundaries at time t (see the module doc): inject, trim and top up the
    /// buffers, set their velocities, remove fluid beyond outlets. Returns whether particles were
    /// added, removed or changed kind (the caller must then rebuild the neighbour structures).
    // Index loops: one index addresses several particle arrays and `keep`.
    #[allow(clippy::needless_range_loop)]
    pub fn update(&self, parts: &mut Particles, time: f64, st: &mut OpenState) -> bool {
        if self.is_empty() {
            return false;
        }
        st.injected.resize(self.inlets.len(), 0);
        st.removed.resize(self.outlets.len(), 0);
        let mut changed = false;
        let n = parts.len();
        let mut keep = vec![true; n];
        // Outlets first (fluid only).
        for i in 0..n {
            if parts.kind[i] != Kind::Fluid {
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
            let top = eta.min(inl.hi.z);
            let vel = inl.n_in * u;
            // Last s per row, and the common phase.
            let mut last: std::collections::BTreeMap<(i64, i64), f64> = Default::default();
            let mut phase = None;
            for i in 0..n {
                if parts.kind[i] != Kind::Inflow || !self.in_slab(inl, parts.pos[i]) {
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
                if x.z >= top {
                    keep[i] = false;
                    changed = true;
                    continue;
                }
                parts.vel[i] = vel;
                phase.get_or_insert(s.rem_euclid(self.dx));
                let e = last.entry(self.row_key(inl, x)).or_insert(s);
                *e = e.max(s);
            }
            let phase = phase.unwrap_or(0.5 * self.dx);
            for (y, z) in self.rows(inl) {
                if z >= top {
                    continue;
                }
                let mut base = Vec3::new(0.0, 0.0, z);
                if self.three_d() {
                    base[inl.side_axis()] = y;
                }
                let mut s = match last.get(&self.row_key(inl, base)) {
                    Some(&s_last) => s_last + self.dx,
                    None => phase,
                };
                while s < l {
                    new.push((
                        inl.at_s(base, s),
                        vel,
                        self.rho0 * self.g * (eta - z).max(0.0),
                    ));
                    s += self.dx;
                }
            }
        }
        if keep.iter().any(|k| !k) {
            parts.retain(&keep);
        }
        for (x, u, p) in new {
            parts.push_inflow(x, u, self.rho0, self.mass);
            let last = parts.len() - 1;
            parts.p[last] = p;
            changed = true;
        }
        changed
    }

    /// The mass balance at the end of a run.
    pub fn balance(&self, st: &OpenState, initial: u64, lost: u64, present: u64) -> MassBalance {
        let injected: u64 = st.injected.iter().sum();
        let removed: u64 = st.removed.iter().sum();
        MassBalance {
            initial,
            injected,
            removed_outlets: removed,
            removed_lost: lost,
            present,
            balance_error: initial as i64 + injected as i64
                - removed as i64
                - lost as i64
                - present as i64,
            inlets: self
                .inlets
                .iter()
                .enumerate()
                .map(|(k, i)| NamedCount {
                    name: i.name.clone(),
                    count: st.injected.get(k).copied().unwrap_or(0),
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
