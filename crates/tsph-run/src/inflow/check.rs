//! The checks of a case's inlets and outlets before anything runs (one [`CaseError`] naming
//! the file, the inlet or outlet, the key and the fix), and the paths of their hydrographs.

use super::series::{check_series, series_of, LongWave};
use super::{extent, face_axis};
use crate::build::vec3;
use crate::case::{Case, Face, Inlet, InletVelocity};
use crate::validate::CaseError;
use std::path::{Path, PathBuf};

fn case_error(file: &str, field: String, message: String, fix: Option<String>) -> CaseError {
    CaseError {
        file: file.into(),
        field,
        message,
        fix,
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
/// a consistent way of giving eta and u; long-wave inlets with still water above their floor;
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
        check_long_wave(c, inlet, &field, lo.z, file)?;
        let lw = long_wave(c, inlet, lo.z);
        let series = series_of(inlet, lw).map_err(|e| {
            let fld = match e.key {
                "" => field.clone(),
                key => format!("{field}.{key}"),
            };
            case_error(file, fld, e.message, Some(e.fix))
        })?;
        check_series(&series, lo.z, c.end_time, lw.is_some()).map_err(|(m, f)| {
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

/// The long-wave rule of an inlet with floor z `floor` of a case (None: u is given, or the case
/// has no `[still_water]`, which [`check`] refuses): h = level - floor.
pub(super) fn long_wave(c: &Case, inlet: &Inlet, floor: f64) -> Option<LongWave> {
    let sw = c.still_water.as_ref()?;
    (inlet.velocity == Some(InletVelocity::LongWave)).then_some(LongWave {
        level: sw.level,
        depth: sw.level - floor,
        g: c.physics.gravity,
    })
}

/// A long-wave inlet needs the still-water level, at least one spacing above its floor.
fn check_long_wave(
    c: &Case,
    inlet: &Inlet,
    field: &str,
    floor: f64,
    file: &str,
) -> Result<(), CaseError> {
    if inlet.velocity != Some(InletVelocity::LongWave) {
        return Ok(());
    }
    let Some(sw) = &c.still_water else {
        return Err(case_error(
            file,
            format!("{field}.velocity"),
            "\"long_wave\" derives u from the elevation above the still water, eta - level, \
             and the case has no [still_water]"
                .into(),
            Some("add [still_water] level = <z of the still water, m>".into()),
        ));
    };
    let depth = sw.level - floor;
    if !(depth.is_finite() && depth >= c.spacing) {
        return Err(case_error(
            file,
            format!("{field}.min"),
            format!(
                "the still water at the inlet is {depth:.4} m deep (level {} m - floor {floor} m): \
                 \"long_wave\" needs a depth h of at least one spacing ({} m) for \
                 u = (eta - level) sqrt(g / h)",
                sw.level, c.spacing
            ),
            Some(
                "set the inlet's min z (its floor) to the bed under the face, below the \
                 still-water level"
                    .into(),
            ),
        ));
    }
    Ok(())
}
