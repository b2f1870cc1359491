//! Checks of the wave-tank sections before anything is built: one message naming the file,
//! the key and the fix (as crate::validate).

use super::bed::Profile;
use super::gauge::GaugeFrame;
use super::wavemaker::{self, face_side};
use super::{solitary_wave, Bottom};
use crate::build::vec3;
use crate::case::{Case, Face, SurfaceElevationProbe, Wavemaker};
use crate::validate::CaseError;

fn err(file: &str, field: impl Into<String>, message: impl Into<String>, fix: &str) -> CaseError {
    CaseError {
        file: file.into(),
        field: field.into(),
        message: message.into(),
        fix: Some(fix.into()),
    }
}

/// Eta at a tank end above which a solitary wave counts as cut by it (fraction of H).
const TAIL: f64 = 0.01;

/// The largest solitary wave, H / d (McCowan 1894).
const MAX_H_OVER_D: f64 = 0.78;

/// `[bed]`, `[still_water]` and `[solitary_wave]` of a case whose `[tank]` is checked. With a
/// `[model]`, `[still_water]` only gives the level (nothing is filled).
pub fn check(c: &Case, file: &str) -> Result<(), CaseError> {
    let needs_tank = [
        ("bed", c.bed.is_some()),
        ("solitary_wave", c.solitary_wave.is_some()),
        ("wavemaker", c.wavemaker.is_some()),
    ];
    for (key, present) in needs_tank {
        if present && (c.tank.is_none() || c.model.is_some()) {
            return Err(err(
                file,
                key,
                "belongs to a wave tank: it needs a [tank] and no [model]",
                "give a [tank] with min, max and walls (a prepared model brings its own terrain \
                 and water)",
            ));
        }
    }
    if let Some(b) = &c.bed {
        check_bed(c, &b.points, file)?;
    }
    match &c.still_water {
        Some(sw) if c.model.is_some() && !sw.level.is_finite() => {
            return Err(err(
                file,
                "still_water.level",
                format!("is {}: it must be a finite elevation z (m)", sw.level),
                "give the still-water level of the model's water (m, model coordinates)",
            ));
        }
        Some(_) if c.model.is_some() => {}
        Some(sw) => check_still_water(c, sw.level, file)?,
        None => {}
    }
    if c.solitary_wave.is_some() {
        check_solitary(c, file)?;
    }
    if let Some(w) = &c.wavemaker {
        check_wavemaker(c, w, file)?;
    }
    Ok(())
}

fn check_bed(c: &Case, points: &[Vec<f64>], file: &str) -> Result<(), CaseError> {
    let t = c.tank.as_ref().expect("checked: a tank");
    let (lo, hi) = (vec3(&t.min), vec3(&t.max));
    let span = format!("from x <= {} to x >= {} (the tank)", lo.x, hi.x);
    if points.len() < 2 {
        return Err(err(
            file,
            "bed.points",
            format!("has {} point(s); a profile needs at least 2", points.len()),
            &format!("give [[x, z], ...] {span}"),
        ));
    }
    for (k, p) in points.iter().enumerate() {
        let field = format!("bed.points[{k}]");
        if p.len() != 2 {
            return Err(err(
                file,
                field,
                format!("has {} numbers; a profile point is [x, z]", p.len()),
                "write every point as [x, z] (in 3D the profile is extruded across the tank in y)",
            ));
        }
        if p.iter().any(|v| !v.is_finite()) {
            return Err(err(
                file,
                field,
                format!("{p:?} holds a non-finite number"),
                "give finite coordinates (m)",
            ));
        }
        if k > 0 && p[0] <= points[k - 1][0] {
            return Err(err(
                file,
                field,
                format!(
                    "has x = {} after x = {}: the profile's x must increase strictly",
                    p[0],
                    points[k - 1][0]
                ),
                "sort the points by x and drop repeated x (a steep step needs two x a little \
                 apart)",
            ));
        }
    }
    let (first, last) = (points[0][0], points[points.len() - 1][0]);
    if first > lo.x || last < hi.x {
        return Err(err(
            file,
            "bed.points",
            format!("runs from x = {first} to x = {last} and does not span the tank"),
            &format!("extend the profile {span}"),
        ));
    }
    let (zmin, zmax) = Profile::new(points, lo.x, hi.x).z_range();
    if zmin < lo.z || zmax >= hi.z {
        return Err(err(
            file,
            "bed.points",
            format!(
                "reaches z = {zmin} .. {zmax} within the tank, outside its z range [{}, {})",
                lo.z, hi.z
            ),
            "keep the bed inside the tank: lower tank.min z or raise tank.max z",
        ));
    }
    Ok(())
}

fn check_still_water(c: &Case, level: f64, file: &str) -> Result<(), CaseError> {
    let t = c.tank.as_ref().expect("checked: a tank");
    let hi = vec3(&t.max);
    let lowest = match Bottom::of(c).expect("a tank") {
        Bottom::Bed(b) => b.z_range().0,
        Bottom::Flat(z) => z,
    };
    if !level.is_finite() || level < lowest + c.spacing || level >= hi.z {
        return Err(err(
            file,
            "still_water.level",
            format!(
                "is {level} m: it must be finite, at least one spacing above the lowest bottom \
                 (z = {lowest}) and below the tank top (z = {})",
                hi.z
            ),
            "give the still-water elevation z (m) between the bottom and the tank top",
        ));
    }
    // A solitary wave lifts the fill up to level + eta(x) <= level + H.
    let top = super::highest_surface(c).expect("still water present");
    for (k, fb) in c.fluid.iter().enumerate() {
        if fb.min.last().is_some_and(|&z| z < top) {
            return Err(err(
                file,
                format!("fluid[{k}] ({})", fb.name),
                format!(
                    "reaches below z = {} m: it would overlap the still water, which fills the \
                     whole tank up to the still-water level {level} m (plus the solitary wave's \
                     height {} m)",
                    top,
                    top - level
                ),
                "start the block at z >= still_water.level + solitary_wave.height, or drop it",
            ));
        }
    }
    Ok(())
}

fn check_solitary(c: &Case, file: &str) -> Result<(), CaseError> {
    let w = c.solitary_wave.as_ref().expect("present");
    if c.still_water.is_none() {
        return Err(err(
            file,
            "solitary_wave",
            "needs a [still_water] level (the water it travels on)",
            "add [still_water] level = <z of the still water, m>",
        ));
    }
    let t = c.tank.as_ref().expect("checked: a tank");
    let (lo, hi) = (vec3(&t.min), vec3(&t.max));
    if !(w.height.is_finite() && w.height > 0.0) {
        return Err(err(
            file,
            "solitary_wave.height",
            format!("must be a positive number, got {}", w.height),
            "give the wave height H above still water (m)",
        ));
    }
    if !(w.x0.is_finite() && w.x0 > lo.x && w.x0 < hi.x) {
        return Err(err(
            file,
            "solitary_wave.x0",
            format!("is {}: the crest must be inside the tank", w.x0),
            &format!("give an x between {} and {}", lo.x, hi.x),
        ));
    }
    let wave = solitary_wave(c).expect("a wave on still water");
    if wave.d < c.spacing {
        return Err(err(
            file,
            "solitary_wave.x0",
            format!(
                "the still water at x0 = {} is {:.4} m deep, less than one spacing",
                w.x0, wave.d
            ),
            "place the crest over water (offshore of the still shoreline)",
        ));
    }
    if wave.h / wave.d > MAX_H_OVER_D {
        return Err(err(
            file,
            "solitary_wave.height",
            format!(
                "H / d = {:.3} (d = {:.4} m, the depth at x0): no solitary wave is higher than \
                 H / d = {MAX_H_OVER_D}",
                wave.h / wave.d,
                wave.d
            ),
            &format!("give a height of at most {:.4} m", MAX_H_OVER_D * wave.d),
        ));
    }
    let level = c.still_water.as_ref().expect("checked").level;
    if level + wave.h >= hi.z {
        return Err(err(
            file,
            "solitary_wave.height",
            format!("the crest at z = {} reaches the tank top", level + wave.h),
            "raise tank.max z above still_water.level + height",
        ));
    }
    let bottom = Bottom::of(c).expect("a tank");
    for end in [lo.x, hi.x] {
        let wet = bottom.height(end) < level;
        if wet && wave.eta(end) > TAIL * wave.h {
            return Err(err(
                file,
                "solitary_wave.x0",
                format!(
                    "the wave is cut by the tank end x = {end}: eta there is {:.1} % of H",
                    100.0 * wave.eta(end) / wave.h
                ),
                &format!(
                    "keep the crest at least {:.3} m (eta < {:.0} % of H) from the tank ends \
                     that hold water, or lengthen the tank",
                    wave.half_width(TAIL),
                    100.0 * TAIL
                ),
            ));
        }
    }
    Ok(())
}

/// Inlets over a `[bed]` (after crate::inflow::check): an inlet's floor (its `min` z, else the
/// tank bottom) must not lie below the bed where the inlet meets it, or the buffer would inject
/// water into the bed's walls.
pub fn check_inlets(c: &Case, file: &str) -> Result<(), CaseError> {
    let (Some(Bottom::Bed(bed)), Some(t)) = (Bottom::of(c), c.tank.as_ref()) else {
        return Ok(());
    };
    let (lo, hi) = (vec3(&t.min), vec3(&t.max));
    for (k, inlet) in c.inlet.iter().enumerate() {
        let min = inlet.min.as_deref().map_or(lo, vec3);
        let max = inlet.max.as_deref().map_or(hi, vec3);
        // The x range where the inlet's face meets the bed.
        let (x0, x1) = match inlet.face {
            Face::XMin => (lo.x, lo.x),
            Face::XMax => (hi.x, hi.x),
            _ => (min.x, max.x),
        };
        let top = [x0, x1]
            .into_iter()
            .chain(bed.vertices_between(x0, x1))
            .map(|x| bed.height(x))
            .fold(f64::NEG_INFINITY, f64::max);
        if min.z < top - 1e-9 * c.spacing {
            return Err(err(
                file,
                format!("inlet[{k}] ({}).min", inlet.name),
                format!(
                    "the inlet's floor z = {} is below the bed, which reaches z = {top} at the \
                     inlet's face",
                    min.z
                ),
                &format!("give the inlet a min with z = {top} (the bed height at the face)"),
            ));
        }
    }
    Ok(())
}

/// A `surface_elevation` probe (`field` names it): a horizontal position inside `region` (the
/// tank, else the model's domain box: its lower and upper corner, m) over a known bottom, in a
/// case with still water (`frame`, [`super::gauge::GaugeFrame::of`]).
pub fn check_surface_probe(
    c: &Case,
    file: &str,
    field: &str,
    p: &SurfaceElevationProbe,
    frame: Option<&GaugeFrame>,
    region: (&[f64], &[f64]),
    max_samples: f64,
) -> Result<(), CaseError> {
    let Some(frame) = frame else {
        return Err(err(
            file,
            field,
            "reads eta relative to still water: the case needs [still_water]",
            "add [still_water] level = <z of the still water, m>",
        ));
    };
    let d = c.dimension;
    let form = if d == 2 { "[x]" } else { "[x, y]" };
    if p.position.len() != d - 1 || p.position.iter().any(|v| !v.is_finite()) {
        return Err(err(
            file,
            format!("{field}.position"),
            format!(
                "is {:?}: a {d}D surface-elevation gauge stands at a horizontal position {form}",
                p.position
            ),
            &format!("write it as {form} (finite, m)"),
        ));
    }
    let (lo, hi) = region;
    let what = if c.tank.is_some() {
        "the tank"
    } else {
        "the model's domain"
    };
    let horizontal = [0, 1].iter().take(d - 1);
    for (k, &a) in horizontal.enumerate() {
        if p.position[k] < lo[a] || p.position[k] > hi[a] {
            return Err(err(
                file,
                format!("{field}.position"),
                format!("{:?} is outside {what}", p.position),
                &format!(
                    "place it within {:?}..{:?} ({what} without its z)",
                    &lo[..d - 1],
                    &hi[..d - 1]
                ),
            ));
        }
    }
    let (x, y) = (p.position[0], p.position.get(1).copied().unwrap_or(0.0));
    let bottom = frame.bottom(x, y);
    if bottom.is_nan() {
        return Err(err(
            file,
            format!("{field}.position"),
            format!(
                "{:?} has no ground: the model's land grid (model/ground.npy) holds no data there",
                p.position
            ),
            "place the gauge over the model's terrain",
        ));
    }
    let top = frame.top;
    let samples = (top - bottom) / (0.25 * c.spacing);
    if samples > max_samples {
        return Err(err(
            file,
            field,
            format!(
                "its line from the bottom (z = {bottom}) to the top (z = {top}) would take \
                 {samples:.3e} samples of dx/4 per step (at most {max_samples:.0e})"
            ),
            "use a level probe with a shorter line, or a coarser spacing",
        ));
    }
    if samples <= 0.0 {
        return Err(err(
            file,
            format!("{field}.position"),
            format!("the bottom there (z = {bottom}) is not below the top of the line (z = {top})"),
            "place the gauge where the ground lies below the tank top",
        ));
    }
    Ok(())
}

/// `[wavemaker]`: an x face that is a tank wall; one signal, read or generated, that starts at
/// rest at X = 0, covers the run, and keeps the paddle inside the tank, over a flat bottom and
/// clear of obstacles.
fn check_wavemaker(c: &Case, w: &Wavemaker, file: &str) -> Result<(), CaseError> {
    let t = c.tank.as_ref().expect("checked: a tank");
    let (lo, hi) = (vec3(&t.min), vec3(&t.max));
    let name = |f: Face| {
        serde_json::to_value(f)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default()
    };
    let Some((inward, plane)) = face_side(w.face, lo, hi) else {
        return Err(err(
            file,
            "wavemaker.face",
            format!(
                "is {}: a piston moves along x, its face is x_min or x_max",
                name(w.face)
            ),
            "give face = \"x_min\" or \"x_max\" (the tank end the wave starts from)",
        ));
    };
    if !t.walls.contains(&w.face) {
        let walls: Vec<String> = t.walls.iter().map(|&f| name(f)).collect();
        return Err(err(
            file,
            "wavemaker.face",
            format!(
                "{} is not a wall of the tank (tank.walls = {walls:?}): the paddle is that \
                 wall's part above the bottom",
                name(w.face)
            ),
            &format!(
                "add \"{}\" to tank.walls, or put the paddle on a wall face",
                name(w.face)
            ),
        ));
    }
    if c.obstacle.iter().any(|o| o.name == wavemaker::BODY_NAME) {
        return Err(err(
            file,
            "obstacle",
            format!(
                "an obstacle is named \"{}\", the name of the paddle's body",
                wavemaker::BODY_NAME
            ),
            "rename the obstacle",
        ));
    }
    if let Some(s) = &w.solitary {
        let d = wavemaker::depth_at_paddle(c);
        let level = c.still_water.as_ref().map(|s| s.level);
        let (Some(d), Some(level)) = (d, level) else {
            return Err(err(
                file,
                "wavemaker.solitary",
                "needs [still_water]: the wave's depth is the still water's at the paddle",
                "add [still_water] level = <z of the still water, m>",
            ));
        };
        if !(s.height.is_finite() && s.height > 0.0) {
            return Err(err(
                file,
                "wavemaker.solitary.height",
                format!("must be a positive number, got {}", s.height),
                "give the wave height H above still water (m)",
            ));
        }
        if d < c.spacing {
            return Err(err(
                file,
                "wavemaker.solitary",
                format!(
                    "the still water at the paddle (x = {plane}) is {d:.4} m deep, less than \
                     one spacing"
                ),
                "put the paddle at the deep end of the tank",
            ));
        }
        if s.height / d > MAX_H_OVER_D {
            return Err(err(
                file,
                "wavemaker.solitary.height",
                format!(
                    "H / d = {:.3} (d = {d:.4} m, the depth at the paddle): no solitary wave \
                     is higher than H / d = {MAX_H_OVER_D}",
                    s.height / d
                ),
                &format!("give a height of at most {:.4} m", MAX_H_OVER_D * d),
            ));
        }
        if level + s.height >= hi.z {
            return Err(err(
                file,
                "wavemaker.solitary.height",
                format!("the crest at z = {} reaches the tank top", level + s.height),
                "raise tank.max z above still_water.level + height",
            ));
        }
    }
    let path = wavemaker::signal(c, w).map_err(|(key, m, f)| {
        let field = match key {
            "" => "wavemaker".to_string(),
            k => format!("wavemaker.{k}"),
        };
        err(file, field, m, &f)
    })?;
    let series = w.displacement.as_deref().unwrap_or("the generated signal");
    let field = if w.displacement.is_some() {
        "wavemaker.displacement"
    } else {
        "wavemaker.solitary"
    };
    let ts = &path.t;
    if ts.len() < 2 {
        return Err(err(
            file,
            field,
            format!("{series} has {} row(s), at least 2 are needed", ts.len()),
            "give X(t) over the whole run",
        ));
    }
    for k in 1..ts.len() {
        if ts[k] <= ts[k - 1] {
            return Err(err(
                file,
                field,
                format!(
                    "{series}: the times must increase strictly, row {} has t = {} after {}",
                    k + 1,
                    ts[k],
                    ts[k - 1]
                ),
                "sort the rows by time and drop repeated times",
            ));
        }
    }
    let end = ts[ts.len() - 1];
    if ts[0] > 0.0 || end < c.end_time {
        return Err(err(
            file,
            field,
            format!(
                "{series} covers t = {} .. {end} s, the run needs 0 .. {} s",
                ts[0], c.end_time
            ),
            "extend the series over the run (it is not extrapolated) or shorten end_time",
        ));
    }
    let x0 = path.displacement(0.0);
    if x0.abs() > 1e-9 * c.spacing {
        return Err(err(
            file,
            field,
            format!("{series} has X = {x0} m at t = 0: the paddle starts at the tank face"),
            "subtract X(0) from the displacements (X is measured from the face at rest)",
        ));
    }
    let (xmin, xmax) = path.range();
    let length = hi.x - lo.x;
    let room =
        length - crate::build::wall_layers(&crate::build::solver_params(c)) as f64 * c.spacing;
    if xmin < -1e-9 * c.spacing || xmax > room {
        let (bad, what) = if xmin < -1e-9 * c.spacing {
            (xmin, "behind its face, out of the tank".to_string())
        } else {
            (
                xmax,
                format!("to within a wall thickness of the far end (the tank is {length} m long)"),
            )
        };
        return Err(err(
            file,
            field,
            format!("the stroke leaves the tank: {series} moves the paddle to X = {bad} m, {what}"),
            &format!(
                "keep 0 <= X <= {room:.4} m (X is measured from the face at rest into the tank)"
            ),
        ));
    }
    // The bottom under the paddle's travel.
    let reach = plane + inward * xmax;
    let (a, b) = (plane.min(reach), plane.max(reach));
    if let Some(Bottom::Bed(bed)) = Bottom::of(c) {
        let z = bed.height(plane);
        let flat = [a, b]
            .into_iter()
            .chain(bed.vertices_between(a, b))
            .all(|x| (bed.height(x) - z).abs() <= 1e-9 * c.spacing);
        if !flat {
            return Err(err(
                file,
                "bed.points",
                format!(
                    "the bed is not flat under the paddle's travel, x = {a} .. {b} (the paddle \
                     slides over a flat bottom)"
                ),
                &format!("make the bed flat at z = {z} from x = {a} to {b}, or shorten the stroke"),
            ));
        }
    }
    for (k, o) in c.obstacle.iter().enumerate() {
        let (olo, ohi) = (vec3(&o.min), vec3(&o.max));
        if olo.x < b && ohi.x > a {
            return Err(err(
                file,
                format!("obstacle[{k}] ({})", o.name),
                format!("stands in the paddle's travel, x = {a} .. {b}"),
                "move the obstacle beyond the paddle's stroke",
            ));
        }
    }
    Ok(())
}
