//! Reading and checking a case before anything runs: one clear message naming the file, the
//! field and the fix.

use crate::case::{Case, Face, Probe};
use std::path::Path;

#[derive(Clone, Debug, thiserror::Error, PartialEq)]
#[error("{file}: {field}: {message}{}", fix.as_ref().map(|f| format!(" (fix: {f})")).unwrap_or_default())]
pub struct CaseError {
    pub file: String,
    /// Dotted path of the offending key ("" when the whole file is at fault).
    pub field: String,
    pub message: String,
    pub fix: Option<String>,
}

impl CaseError {
    fn new(
        file: &str,
        field: impl Into<String>,
        message: impl Into<String>,
        fix: Option<&str>,
    ) -> Self {
        CaseError {
            file: file.into(),
            field: field.into(),
            message: message.into(),
            fix: fix.map(Into::into),
        }
    }
}

/// Bytes per particle of a run for the check before it (the 100k bench peaks at ~1.2 KiB per
/// particle with the interpreter, 1M at ~0.96 KiB; docs/performance.md). `prepare` checks its
/// models with the same figure (python/tsunamisph/prepare/budget.py).
const RUN_BYTES_PER_PARTICLE: f64 = 1200.0;

/// An estimate of a tank case's particles (the fluid boxes and, as an upper bound of the wall
/// layers, the shell of ceil(2 h/dx) spacings around the tank) against the memory `available`
/// (bytes; None: unknown, no check), so that a spacing far too small is refused with a number
/// instead of the run being killed while it builds its particles.
fn fits_in_memory(
    c: &Case,
    t: &crate::case::Tank,
    file: &str,
    available: Option<f64>,
) -> Result<(), CaseError> {
    let Some(available) = available else {
        return Ok(());
    };
    let dx = c.spacing;
    let cells = |lo: &[f64], hi: &[f64], grow: f64| -> f64 {
        lo.iter()
            .zip(hi)
            .map(|(a, b)| ((b - a) / dx).max(0.0) + 2.0 * grow)
            .product()
    };
    let layers = (2.0 * c.numerics.h_over_dx).ceil();
    let mut fluid: f64 = c.fluid.iter().map(|f| cells(&f.min, &f.max, 0.0)).sum();
    let mut walls = cells(&t.min, &t.max, layers) - cells(&t.min, &t.max, 0.0);
    if let Some(sw) = c.still_water.as_ref().filter(|_| c.model.is_none()) {
        // The still water as a block from the tank bottom to the level, plus a solitary wave's
        // height (an upper bound).
        let surface = crate::wave_tank::highest_surface(c).unwrap_or(sw.level);
        let mut top = t.max.clone();
        top[c.dimension - 1] = surface.min(t.max[c.dimension - 1]);
        fluid += cells(&t.min, &top, 0.0);
    }
    if c.bed.is_some() {
        // The bed as a layer of the wall thickness across the tank (slopes add little).
        let mut slab = t.max.clone();
        slab[c.dimension - 1] = t.min[c.dimension - 1] + layers * dx;
        walls += cells(&t.min, &slab, 0.0);
    }
    let n = fluid + walls;
    let need = n * RUN_BYTES_PER_PARTICLE;
    if need <= available {
        return Ok(());
    }
    // The spacing at which the estimate fits (particles scale as dx^-d).
    let fits = dx * (need / available).powf(1.0 / c.dimension as f64);
    Err(CaseError::new(
        file,
        "spacing",
        format!(
            "{dx} m gives about {n:.2e} particles, ~{:.1} GB at {RUN_BYTES_PER_PARTICLE:.0} B \
             each, more than the {:.1} GB of memory available",
            need / 1e9,
            available / 1e9
        ),
        Some(&format!("use a spacing of at least {fits:.3e} m")),
    ))
}

/// Samples (of dx/4) a level probe's line may have: 10^5 is 25,000 spacings of height.
pub(crate) const MAX_LEVEL_SAMPLES: f64 = 1e5;

/// Parse and check a case file.
pub fn load_case(path: &Path) -> Result<Case, CaseError> {
    load_case_prepared(path, None)
}

/// Parse and check a case file whose `[model] prepare` configuration `tsunamisph run` has
/// prepared into the folder `prepared` (ignored for a case without `prepare`).
pub fn load_case_prepared(path: &Path, prepared: Option<&Path>) -> Result<Case, CaseError> {
    let (text, file) = read_case_file(path)?;
    parse_case_prepared(&text, &file, prepared)
}

/// The checks of a case file that need no model ([`check_settings`]: its keys and types, one of
/// `[model] path` and `prepare`, the numbers), with the command-line overrides applied: what
/// can be checked before its `prepare` configuration is prepared. Relative `[model]` paths
/// come back absolute.
pub fn load_settings(
    path: &Path,
    spacing: Option<f64>,
    end_time: Option<f64>,
) -> Result<Case, CaseError> {
    let (text, file) = read_case_file(path)?;
    let mut case = parse_schema(&text, &file)?;
    resolve_model_path(&mut case, &file);
    crate::inflow::resolve_paths(&mut case, &file);
    crate::wave_tank::wavemaker::resolve_path(&mut case, &file);
    override_values(&mut case, spacing, end_time);
    check_settings(&case, &file).map_err(|e| after_overrides(e, spacing, end_time))?;
    Ok(case)
}

fn read_case_file(path: &Path) -> Result<(String, String), CaseError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| {
        CaseError::new(
            &file,
            "",
            format!("cannot read the case file: {e}"),
            Some("check the path"),
        )
    })?;
    Ok((text, file))
}

/// The 1-based line of byte offset `at` in `text`, and the dotted key written on that line
/// (`section.key`, from the nearest `[section]` / `[[section]]` header above), if the line is a
/// `key = value` line. toml's serde errors carry the span of the offending value but not the key.
///
/// An error inside a `[[probe]]` table (an internally tagged enum: serde reads the whole table
/// before it knows the type, and the span is that of the table array, starting at its first
/// header) points at a header line; [`table_field`] then finds the table and the key.
fn key_at(text: &str, msg: &str, at: usize) -> (usize, Option<String>) {
    let at = at.min(text.len());
    let line_no = text[..at].matches('\n').count() + 1;
    let lines: Vec<&str> = text.lines().collect();
    let Some(line) = lines.get(line_no - 1) else {
        return (line_no, None);
    };
    if let Some(name) = header(line) {
        let (at, field) = table_field(text, &lines, line_no, name, msg);
        return (at, Some(field));
    }
    let key = line
        .split_once('=')
        .map(|(k, _)| k.trim().to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('['));
    let section = lines[..line_no - 1]
        .iter()
        .rev()
        .find_map(|l| header(l))
        .map(str::to_string);
    let dotted = match (section, key) {
        (Some(s), Some(k)) => Some(format!("{s}.{k}")),
        (None, Some(k)) => Some(k),
        (Some(s), None) => Some(s),
        (None, None) => None,
    };
    (line_no, dotted)
}

/// The table name of a header line `[name]` or `[[name]]` (a trailing `# comment` allowed);
/// None for any other line (e.g. a row `[1.0, 2.0],` of a multi-line array).
fn header(line: &str) -> Option<&str> {
    let l = line.split('#').next().unwrap_or("").trim();
    let inner = match l.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
        Some(inner) => inner,
        None => l.strip_prefix('[')?.strip_suffix(']')?,
    };
    let name = inner.trim();
    let ok = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    ok.then_some(name)
}

/// The line and field of an error whose span starts at the header of table `table` on line
/// `line_no` ([`key_at`]). The `[[probe]]` tables are an internally tagged enum: serde reads a
/// whole table before it knows its type and the span covers the whole array, so each probe is
/// deserialised on its own to find the one that fails. In that table the key the message names
/// (an unknown key) or the one whose value it quotes (an enum variant, a string of the wrong
/// type; never `name`) is the field: `probe "name".key`, with the line of that key; else the
/// table (with its `name`).
fn table_field(
    text: &str,
    lines: &[&str],
    line_no: usize,
    table: &str,
    msg: &str,
) -> (usize, String) {
    // Header line indices of the tables with this name, from the error's line on.
    let tables: Vec<usize> = (line_no - 1..lines.len())
        .filter(|&h| header(lines[h]) == Some(table))
        .collect();
    let failing = (table == "probe")
        .then(|| failing_probe(text))
        .flatten()
        .and_then(|k| tables.get(k).copied());
    let h = failing.unwrap_or(line_no - 1);
    // (1-based line, key, raw value) of the table whose header has index h.
    let body: Vec<(usize, &str, &str)> = lines[h + 1..]
        .iter()
        .enumerate()
        .take_while(|(_, l)| header(l).is_none())
        .filter_map(|(k, l)| {
            l.split_once('=')
                .map(|(a, v)| (h + 2 + k, a.trim(), v.trim()))
        })
        .collect();
    let name = body
        .iter()
        .find(|(_, k, _)| *k == "name")
        .map_or(String::new(), |(_, _, v)| format!(" {v}"));
    let quoted = |open: &str, close: char| {
        msg.split_once(open)
            .and_then(|(_, rest)| rest.split_once(close))
            .map(|(v, _)| v.to_string())
    };
    let unknown = quoted("unknown field `", '`');
    let value = quoted("variant `", '`').or_else(|| quoted("string \"", '"'));
    let matches = |k: &str, raw: &str| match (&unknown, &value) {
        (Some(u), _) => u == k,
        (None, Some(v)) => {
            let raw = raw.split('#').next().unwrap_or("").trim();
            k != "name" && (raw == format!("\"{v}\"") || raw == format!("'{v}'"))
        }
        (None, None) => false,
    };
    match body.iter().find(|(_, k, v)| matches(k, v)) {
        Some((at, k, _)) => (*at, format!("{table}{name}.{k}")),
        None => (h + 1, format!("{table}{name}")),
    }
}

/// Index of the first `[[probe]]` table that does not deserialise as a [`Probe`] on its own.
fn failing_probe(text: &str) -> Option<usize> {
    let doc = text.parse::<toml::Table>().ok()?;
    let probes = doc.get("probe")?.as_array()?;
    probes
        .iter()
        .position(|v| v.clone().try_into::<crate::case::Probe>().is_err())
}

/// Parse and check case text (`file` names it in messages).
pub fn parse_case(text: &str, file: &str) -> Result<Case, CaseError> {
    parse_case_prepared(text, file, None)
}

/// [`parse_case`] of a case whose `[model] prepare` was prepared into `prepared`
/// ([`load_case_prepared`]).
pub fn parse_case_prepared(
    text: &str,
    file: &str,
    prepared: Option<&Path>,
) -> Result<Case, CaseError> {
    let mut case = parse_schema(text, file)?;
    use_prepared(&mut case, file, prepared)?;
    resolve_model_path(&mut case, file);
    crate::inflow::resolve_paths(&mut case, file);
    crate::wave_tank::wavemaker::resolve_path(&mut case, file);
    check_case(&case, file)?;
    Ok(case)
}

/// The case text deserialised (keys, types, enumerations), with exactly one of `[model] path`
/// and `prepare`.
fn parse_schema(text: &str, file: &str) -> Result<Case, CaseError> {
    // A syntax error first (the text is not TOML at all), then a schema error (a key of the
    // wrong type, an unknown key or enum value): both name the key of the offending line.
    let syntax = text.parse::<toml::Table>().err();
    let case: Case = toml::from_str(text).map_err(|e| {
        let msg = match &syntax {
            Some(_) => format!("not valid TOML: {}", e.message()),
            None => e.message().to_string(),
        };
        let (line_no, key) = match e.span() {
            Some(span) => key_at(text, e.message(), span.start),
            None => (0, None),
        };
        let line = if line_no > 0 {
            format!(" (line {line_no})")
        } else {
            String::new()
        };
        let field = match key {
            Some(k) => k,
            None if msg.contains("unknown field") => "unknown key".to_string(),
            None => "syntax".to_string(),
        };
        CaseError::new(
            file,
            field,
            format!("{msg}{line}"),
            Some("see docs/case-reference.md for the keys and their types"),
        )
    })?;
    if let Some(m) = &case.model {
        match (&m.path, &m.prepare) {
            (Some(_), Some(_)) => {
                return Err(CaseError::new(
                    file,
                    "model",
                    "gives both path (a prepared folder) and prepare (a prepare configuration)",
                    Some("keep one of them"),
                ))
            }
            (None, None) => {
                return Err(CaseError::new(
                    file,
                    "model",
                    "names no model: it needs path or prepare",
                    Some(
                        "give path = the folder written by `tsunamisph prepare`, or prepare = \
                         its configuration file",
                    ),
                ))
            }
            _ => {}
        }
    }
    Ok(case)
}

/// The refusal of a case whose `[model] prepare` has not been prepared.
pub(crate) fn unprepared(file: &str) -> CaseError {
    CaseError::new(
        file,
        "model.prepare",
        "names a prepare configuration, which the solver does not prepare",
        Some("run the case with `tsunamisph run`, which prepares it"),
    )
}

/// A `[model] prepare` becomes `path` = `prepared`, the folder it was prepared into; without
/// `prepared` the case is refused ([`unprepared`]). A case with `path` is left as it is.
fn use_prepared(case: &mut Case, file: &str, prepared: Option<&Path>) -> Result<(), CaseError> {
    let Some(m) = case.model.as_mut() else {
        return Ok(());
    };
    if m.prepare.is_none() {
        return Ok(());
    }
    let dir = prepared.ok_or_else(|| unprepared(file))?;
    let dir = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
    m.path = Some(dir.display().to_string());
    m.prepare = None;
    Ok(())
}

/// Make `[model].path` (and `prepare`) absolute: a relative path is relative to the folder of the
/// case file `file`. The stored case (run/case.toml) then finds the model from any folder
/// (resume).
pub fn resolve_model_path(case: &mut Case, file: &str) {
    if let Some(m) = case.model.as_mut() {
        for p in [&mut m.path, &mut m.prepare].into_iter().flatten() {
            let dir = crate::model::resolve_dir(p, file);
            let dir = dir.canonicalize().unwrap_or(dir);
            *p = dir.display().to_string();
        }
    }
}

fn positive(file: &str, field: &str, v: f64) -> Result<(), CaseError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(CaseError::new(
            file,
            field,
            format!("must be a positive number, got {v}"),
            Some("give a value > 0"),
        ))
    }
}

fn vector(file: &str, field: &str, v: &[f64], dim: usize) -> Result<(), CaseError> {
    if v.len() != dim {
        let form = if dim == 2 { "[x, z]" } else { "[x, y, z]" };
        return Err(CaseError::new(
            file,
            field,
            format!("has {} components, a {dim}D case needs {dim}", v.len()),
            Some(&format!("write it as {form}")),
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(CaseError::new(
            file,
            field,
            "has a non-finite component",
            None,
        ));
    }
    Ok(())
}

fn boxed(file: &str, field: &str, lo: &[f64], hi: &[f64], dim: usize) -> Result<(), CaseError> {
    vector(file, &format!("{field}.min"), lo, dim)?;
    vector(file, &format!("{field}.max"), hi, dim)?;
    if lo.iter().zip(hi).any(|(a, b)| a >= b) {
        return Err(CaseError::new(
            file,
            field,
            "min must be below max in every component",
            Some("swap or correct the corners"),
        ));
    }
    Ok(())
}

fn overlap(a: (&[f64], &[f64]), b: (&[f64], &[f64]), tol: f64) -> bool {
    (0..a.0.len()).all(|k| a.0[k] < b.1[k] - tol && b.0[k] < a.1[k] - tol)
}

fn inside(p: &[f64], lo: &[f64], hi: &[f64]) -> bool {
    (0..p.len()).all(|k| p[k] >= lo[k] && p[k] <= hi[k])
}

/// Semantic checks (types are already checked by serde).
pub fn check_case(c: &Case, file: &str) -> Result<(), CaseError> {
    check_settings(c, file)?;
    check_against_model(c, file)
}

/// The semantic checks that need no model: dimension, the numbers of `[physics]`,
/// `[numerics]`, the tank, a tank or a model, the inlets and outlets (crate::inflow::check).
pub fn check_settings(c: &Case, file: &str) -> Result<(), CaseError> {
    let d = c.dimension;
    if d != 2 && d != 3 {
        return Err(CaseError::new(
            file,
            "dimension",
            format!("must be 2 or 3, got {d}"),
            None,
        ));
    }
    positive(file, "spacing", c.spacing)?;
    positive(file, "end_time", c.end_time)?;
    positive(file, "output_interval", c.output_interval)?;
    positive(file, "physics.rho0", c.physics.rho0)?;
    if c.physics.nu.is_nan() || c.physics.nu < 0.0 {
        return Err(CaseError::new(file, "physics.nu", "must be >= 0", None));
    }
    if let Some(k) = c.physics.wall_roughness {
        if !k.is_finite() || k < 0.0 || k >= c.spacing {
            return Err(CaseError::new(
                file,
                "physics.wall_roughness",
                format!(
                    "must be >= 0 and below the spacing ({} m): the log law needs the wall layer \
                     thicker than the roughness",
                    c.spacing
                ),
                Some(
                    "give the sand roughness in metres (0 for a smooth wall; 0.065 for a Manning \
                     n of 0.025), or leave the key out for no wall friction",
                ),
            ));
        }
    }
    if c.physics.gravity.is_nan() || c.physics.gravity < 0.0 {
        return Err(CaseError::new(
            file,
            "physics.gravity",
            "is the magnitude |g| and must be >= 0",
            Some("gravity acts along -z; give 9.81"),
        ));
    }
    let n = &c.numerics;
    positive(file, "numerics.h_over_dx", n.h_over_dx)?;
    if !(0.0..=1.0).contains(&n.alpha) {
        return Err(CaseError::new(
            file,
            "numerics.alpha",
            format!("must be in [0, 1], got {}", n.alpha),
            Some(&format!(
                "{} is the validated default",
                tsph_core::params::SolverParams::DEFAULT_ALPHA
            )),
        ));
    }
    if !(n.shifting.is_finite() && n.shifting >= 0.0) {
        return Err(CaseError::new(
            file,
            "numerics.shifting",
            format!("must be >= 0, got {}", n.shifting),
            Some(&format!(
                "{} is the validated default; 0 switches shifting off",
                tsph_core::params::SolverParams::DEFAULT_SHIFTING
            )),
        ));
    }
    if !(0.0..=1.0).contains(&n.position_correction) {
        return Err(CaseError::new(
            file,
            "numerics.position_correction",
            format!("must be in [0, 1], got {}", n.position_correction),
            Some("1 takes one full Jacobi step of the density constraint; 0 switches it off"),
        ));
    }
    if let Some(c) = n.sound_speed {
        positive(file, "numerics.sound_speed", c)?;
    }
    positive(file, "numerics.cfl", n.cfl)?;
    positive(file, "numerics.dt_max", n.dt_max)?;
    positive(file, "numerics.ppe_tolerance", n.ppe_tolerance)?;
    if n.ppe_max_iterations == 0 {
        return Err(CaseError::new(
            file,
            "numerics.ppe_max_iterations",
            "must be at least 1",
            None,
        ));
    }
    if n.time_step == crate::case::TimeStepMode::Fixed {
        match n.dt {
            Some(dt) => positive(file, "numerics.dt", dt)?,
            None => {
                return Err(CaseError::new(
                    file,
                    "numerics.dt",
                    "is required when time_step = \"fixed\"",
                    Some("add dt = <seconds>"),
                ))
            }
        }
    }
    if let Some(t) = &c.tank {
        boxed(file, "tank", &t.min, &t.max, d)?;
        for (k, f) in t.walls.iter().enumerate() {
            if d == 2 && matches!(f, Face::YMin | Face::YMax) {
                return Err(CaseError::new(
                    file,
                    format!("tank.walls[{k}]"),
                    "y faces do not exist in 2D",
                    Some("use x_min, x_max, z_min, z_max"),
                ));
            }
        }
    } else if c.model.is_none() {
        return Err(CaseError::new(
            file,
            "tank",
            "the case has neither a [tank] nor a [model]",
            Some("add a [tank] with min, max and walls, or a [model] with path"),
        ));
    }
    // The inlets and their hydrographs need no model: checked before a model is prepared.
    crate::inflow::check(c, file)
}

/// The semantic checks of the rest of the case (after [`check_settings`]), on the model read.
fn check_against_model(c: &Case, file: &str) -> Result<(), CaseError> {
    let d = c.dimension;
    // The model: read and check every array now, so that nothing runs on a broken model.
    let model = match &c.model {
        Some(_) => Some(crate::model::load(c, file)?),
        None => None,
    };
    if let (Some(_), Some(t)) = (&model, &c.tank) {
        // Tank walls are built on the model's lattice: their faces must lie between sites.
        for (name, v) in [("tank.min", &t.min), ("tank.max", &t.max)] {
            if v.iter()
                .any(|x| ((x / c.spacing).round() - x / c.spacing).abs() > 1e-6)
            {
                return Err(CaseError::new(
                    file,
                    name,
                    format!(
                        "with a [model] the tank corners must be multiples of the spacing {} m \
                         (walls on the model's lattice), got {v:?}",
                        c.spacing
                    ),
                    Some("round the corners to multiples of the spacing"),
                ));
            }
        }
    }
    // The region fluid boxes and probes must lie in: the tank, else the model's domain box.
    let (rlo, rhi, region) = match (&c.tank, &model) {
        (Some(t), _) => (t.min.clone(), t.max.clone(), "the tank"),
        (None, Some(m)) => {
            let (lo, hi) = crate::build::domain_box(c, Some(m));
            (
                lo.to_array().to_vec(),
                hi.to_array().to_vec(),
                "the model's domain",
            )
        }
        (None, None) => unreachable!("checked above"),
    };
    let has_model_water = model.as_ref().is_some_and(|m| !m.fluid_pos.is_empty());
    if let Some(m) = &model {
        let model_json = m.dir.join("model").join("model.json");
        for (k, ob) in c.obstacle.iter().enumerate() {
            if m.info.bodies.iter().any(|b| b.name == ob.name) {
                return Err(CaseError::new(
                    file,
                    format!("obstacle[{k}] ({})", ob.name),
                    format!(
                        "has the name of a body of the model {}",
                        model_json.display()
                    ),
                    Some("rename the obstacle"),
                ));
            }
        }
    }
    let body_names = crate::build::body_names(c, model.as_ref());
    crate::wave_tank::check::check(c, file)?;
    // With a model, [still_water] only gives the level: it is water only in a tank case.
    let no_water = c.fluid.is_empty() && (c.still_water.is_none() || model.is_some());
    if no_water && !has_model_water && c.inlet.is_empty() {
        return Err(CaseError::new(
            file,
            "fluid",
            "the case has no water",
            Some("add a [[fluid]] block with min and max, [still_water], or an [[inlet]]"),
        ));
    }
    for (k, fb) in c.fluid.iter().enumerate() {
        let field = format!("fluid[{k}] ({})", fb.name);
        boxed(file, &field, &fb.min, &fb.max, d)?;
        if let Some(v) = fb.velocity_vector(d, c.physics.gravity) {
            vector(file, &format!("{field}.velocity"), &v, d)?;
        }
        if (0..d).any(|a| ((fb.max[a] - fb.min[a]) / c.spacing).round() < 1.0) {
            return Err(CaseError::new(
                file,
                &field,
                "is thinner than one particle spacing: it would hold no particle",
                Some("enlarge the box or reduce the spacing"),
            ));
        }
        if !inside(&fb.min, &rlo, &rhi) || !inside(&fb.max, &rlo, &rhi) {
            return Err(CaseError::new(
                file,
                &field,
                format!("reaches outside {region}"),
                Some(&format!("keep fluid boxes within {rlo:?}..{rhi:?}")),
            ));
        }
        for (l, other) in c.fluid.iter().enumerate().take(k) {
            if overlap((&fb.min, &fb.max), (&other.min, &other.max), 1e-9) {
                return Err(CaseError::new(
                    file,
                    &field,
                    format!("overlaps fluid[{l}] ({})", other.name),
                    Some("fluid boxes must not overlap"),
                ));
            }
        }
    }
    if let Some(t) = &c.tank {
        let available = tsph_io::memory::available_memory_bytes().map(|b| b as f64);
        fits_in_memory(c, t, file, available)?;
    }
    for (k, ob) in c.obstacle.iter().enumerate() {
        let field = format!("obstacle[{k}] ({})", ob.name);
        boxed(file, &field, &ob.min, &ob.max, d)?;
        for fb in &c.fluid {
            if overlap((&fb.min, &fb.max), (&ob.min, &ob.max), 1e-9) {
                return Err(CaseError::new(
                    file,
                    &field,
                    format!("overlaps fluid box '{}'", fb.name),
                    Some("cut the fluid box around the obstacle"),
                ));
            }
        }
        for (l, other) in c.obstacle.iter().enumerate().take(k) {
            if overlap((&ob.min, &ob.max), (&other.min, &other.max), 1e-9) {
                return Err(CaseError::new(
                    file,
                    &field,
                    format!("overlaps obstacle[{l}] ({})", other.name),
                    Some("merge them into one box or separate them"),
                ));
            }
            if ob.name == other.name {
                return Err(CaseError::new(
                    file,
                    &field,
                    "has the same name as another obstacle",
                    None,
                ));
            }
        }
    }
    let gauges = c
        .probe
        .iter()
        .any(|p| matches!(p, Probe::SurfaceElevation(_)));
    let frame = match gauges {
        true => {
            let dir = model.as_ref().map(|m| m.dir.join("model"));
            crate::wave_tank::gauge::GaugeFrame::of(c, dir.as_deref(), rhi[d - 1])?
        }
        false => None,
    };
    let mut names: Vec<&str> = Vec::new();
    for (k, p) in c.probe.iter().enumerate() {
        let field = format!("probe[{k}] ({})", p.name());
        if names.contains(&p.name()) {
            return Err(CaseError::new(
                file,
                &field,
                "duplicate probe name",
                Some("give every probe its own name"),
            ));
        }
        names.push(p.name());
        match p {
            Probe::Pressure(pp) => {
                vector(file, &format!("{field}.position"), &pp.position, d)?;
                if !inside(&pp.position, &rlo, &rhi) {
                    return Err(CaseError::new(
                        file,
                        format!("{field}.position"),
                        format!("is outside {region}"),
                        Some(&format!("place probes within {rlo:?}..{rhi:?}")),
                    ));
                }
            }
            Probe::Level(lp) => {
                vector(file, &format!("{field}.position"), &lp.position, d)?;
                let top = *lp.position.last().unwrap();
                if !inside(&lp.position, &rlo, &rhi) || lp.top.is_nan() || lp.top <= top {
                    return Err(CaseError::new(
                        file,
                        &field,
                        format!("the line must start inside {region} and have top above its start"),
                        None,
                    ));
                }
                // The line is sampled every dx/4 at every step, so an infinite or huge top
                // (a long run of samples for nothing) is refused.
                let samples = (lp.top - top) / (0.25 * c.spacing);
                let few = samples <= MAX_LEVEL_SAMPLES;
                if !few {
                    return Err(CaseError::new(
                        file,
                        format!("{field}.top"),
                        format!(
                            "is {} m: the line from z = {top} m would take {samples:.3e} samples \
                             of dx/4 per step (at most {MAX_LEVEL_SAMPLES:.0e})",
                            lp.top
                        ),
                        Some("give a finite top a little above the highest water expected"),
                    ));
                }
            }
            Probe::Velocity(vp) => {
                vector(file, &format!("{field}.position"), &vp.position, d)?;
                if !inside(&vp.position, &rlo, &rhi) {
                    return Err(CaseError::new(
                        file,
                        format!("{field}.position"),
                        format!("is outside {region}"),
                        Some(&format!("place probes within {rlo:?}..{rhi:?}")),
                    ));
                }
            }
            Probe::SurfaceElevation(sp) => {
                crate::wave_tank::check::check_surface_probe(
                    c,
                    file,
                    &field,
                    sp,
                    frame.as_ref(),
                    (&rlo, &rhi),
                    MAX_LEVEL_SAMPLES,
                )?;
            }
            Probe::Force(fp) => {
                if fp.body == "tank" || !body_names.contains(&fp.body) {
                    return Err(CaseError::new(
                        file,
                        format!("{field}.body"),
                        format!("no obstacle or model body is named '{}'", fp.body),
                        Some("use the name of an [[obstacle]] or of a model.json body"),
                    ));
                }
            }
        }
    }
    crate::sites::check_sites(c, file, model.as_ref())?;
    crate::wave_tank::check::check_inlets(c, file)?;
    crate::loads::check(c, file)?;
    Ok(())
}

/// Apply command-line overrides (spacing, end time) and re-check the case.
pub fn apply_overrides(
    case: &mut Case,
    file: &str,
    spacing: Option<f64>,
    end_time: Option<f64>,
) -> Result<(), CaseError> {
    override_values(case, spacing, end_time);
    check_case(case, file).map_err(|e| after_overrides(e, spacing, end_time))
}

fn override_values(case: &mut Case, spacing: Option<f64>, end_time: Option<f64>) {
    if let Some(dx) = spacing {
        case.spacing = dx;
    }
    if let Some(t) = end_time {
        case.end_time = t;
    }
}

/// `e` saying that the overrides were applied, if there were any.
fn after_overrides(mut e: CaseError, spacing: Option<f64>, end_time: Option<f64>) -> CaseError {
    if spacing.is_some() || end_time.is_some() {
        e.message
            .push_str(" (after the --spacing/--t-end overrides)");
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "name = \"t\"\ndimension = 2\nend_time = 1.0\noutput_interval = 0.1\n";
    const BODY: &str = "[tank]\nmin = [0.0, 0.0]\nmax = [1.0, 1.0]\nwalls = [\"z_min\"]\n\n[[fluid]]\nname = \"w\"\nmin = [0.0, 0.0]\nmax = [0.5, 0.5]\n";

    fn err(text: &str) -> CaseError {
        parse_case(text, "case.toml").expect_err("must be refused")
    }

    #[test]
    fn type_errors_name_the_key() {
        let e = err(&format!("{HEAD}spacing = \"a\"\n{BODY}"));
        assert_eq!(e.field, "spacing", "{e}");
        assert!(e.message.contains("expected f64"), "{e}");
        let e = err(&format!(
            "{HEAD}spacing = 0.05\n[numerics]\nkernel = \"gauss\"\n{BODY}"
        ));
        assert_eq!(e.field, "numerics.kernel", "{e}");
        assert!(e.message.contains("gauss"), "{e}");
        let e = err(&format!(
            "{HEAD}spacing = 0.05\n[numerics]\nalfa = 0.1\n{BODY}"
        ));
        assert_eq!(e.field, "numerics.alfa", "{e}");
        assert!(e.message.contains("unknown field"), "{e}");
    }

    #[test]
    fn errors_inside_a_probe_table_name_the_probe_and_its_key() {
        // The error is in the second of two probes.
        let first = "[[probe]]\ntype = \"pressure\"\nname = \"p\"\nposition = [0.2, 0.0]\n\n";
        let probe = "[[probe]]\ntype = \"level\"\nname = \"gauge\"\nposition = [0.2, 0.0]\n";
        let case = |extra: &str| format!("{HEAD}spacing = 0.05\n{BODY}\n{first}{probe}{extra}");
        let e = err(&case("top = 0.8\nreading = \"top\"\n"));
        assert_eq!(e.field, "probe \"gauge\".reading", "{e}");
        assert!(e.message.contains("unknown variant `top`"), "{e}");
        let line = case("top = 0.8\nreading = \"top\"\n").lines().count();
        assert!(e.message.ends_with(&format!("(line {line})")), "{e}");
        let e = err(&case("top = \"high\"\n"));
        assert_eq!(e.field, "probe \"gauge\".top", "{e}");
        // Not the table above the probe (the fluid), whatever the message.
        let e = err(&case("top = 0.8\nspeed = 2.0\n"));
        assert_eq!(e.field, "probe \"gauge\".speed", "{e}");
        assert!(e.message.contains("speed"), "{e}");
    }

    #[test]
    fn the_failing_probe_is_found_among_several() {
        let probe = |name: &str, extra: &str| {
            format!("[[probe]]\ntype = \"level\"\nname = \"{name}\"\nposition = [0.2, 0.0]\ntop = 0.8\n{extra}\n")
        };
        let case = |probes: &str| format!("{HEAD}spacing = 0.05\n{BODY}\n{probes}");
        // A stray key in the second probe, which the first one has too (a valid `top`).
        let e = err(&case(&format!(
            "{}[[probe]] # a comment\ntype = \"pressure\"\nname = \"p1\"\nposition = [0.2, 0.1]\ntop = 0.5\n",
            probe("gauge", "")
        )));
        assert_eq!(e.field, "probe \"p1\".top", "{e}");
        // A bad value that equals an earlier probe's name.
        let e = err(&case(&format!(
            "{}{}",
            probe("top", ""),
            probe("g2", "reading = 'top'")
        )));
        assert_eq!(e.field, "probe \"g2\".reading", "{e}");
        // A probe's infinite top.
        let e = err(&case(
            "[[probe]]\ntype = \"level\"\nname = \"g\"\nposition = [0.2, 0.0]\ntop = inf\n",
        ));
        assert_eq!(e.field, "probe[0] (g).top", "{e}");
    }

    #[test]
    fn bad_load_filters_are_refused_with_the_key() {
        let case = |loads: &str| format!("{HEAD}spacing = 0.05\n{BODY}\n[loads]\n{loads}");
        let ok = parse_case(&case("patch_area = 2.0\nwindow = 0.05\n"), "case.toml").unwrap();
        assert_eq!((ok.loads.patch_area, ok.loads.window), (2.0, 0.05));
        let d = parse_case(&format!("{HEAD}spacing = 0.05\n{BODY}"), "case.toml").unwrap();
        assert_eq!((d.loads.patch_area, d.loads.window), (1.0, 0.1));
        for (text, field) in [
            ("patch_area = 0.0\n", "loads.patch_area"),
            ("patch_area = -1.0\n", "loads.patch_area"),
            ("window = nan\n", "loads.window"),
            ("window = inf\n", "loads.window"),
        ] {
            let e = err(&case(text));
            assert_eq!(e.field, field, "{e}");
            assert!(e.message.contains("above 0") && e.fix.is_some(), "{e}");
        }
        let e = err(&case("area = 1.0\n"));
        assert_eq!(e.field, "loads.area", "{e}");
        assert!(e.message.contains("unknown field"), "{e}");
    }

    #[test]
    fn header_lines_are_told_from_array_rows() {
        assert_eq!(header("[[probe]]  # gauge"), Some("probe"));
        assert_eq!(header("[numerics]"), Some("numerics"));
        assert_eq!(header("  [1.0, \"x\"],"), None);
        assert_eq!(header("[[a]] [[b]]"), None);
    }

    #[test]
    fn a_spacing_too_small_for_the_memory_is_refused_before_the_run() {
        let case = parse_case(&format!("{HEAD}spacing = 0.05\n{BODY}"), "c").unwrap();
        let tank = case.tank.clone().unwrap();
        // The tank case: 100 fluid and about 240 wall particles at 0.05 m.
        assert!(fits_in_memory(&case, &tank, "c", Some(1e6)).is_ok());
        assert!(fits_in_memory(&case, &tank, "c", None).is_ok());
        let e = fits_in_memory(&case, &tank, "c", Some(1e5)).unwrap_err();
        assert_eq!(e.field, "spacing", "{e}");
        assert!(e.message.contains("particles"), "{e}");
        // A spacing of 1e-6 m would need ~1e15 B on any machine.
        let e = err(&format!("{HEAD}spacing = 1e-6\n{BODY}"));
        assert_eq!(e.field, "spacing", "{e}");
    }

    #[test]
    fn a_model_names_a_folder_or_a_prepare_configuration_not_both() {
        let case = |model: &str| format!("{HEAD}spacing = 0.05\n{BODY}\n[model]\n{model}");
        let e = err(&case("path = \"prep\"\nprepare = \"prepare.toml\"\n"));
        assert_eq!(e.field, "model", "{e}");
        assert!(e.message.contains("both path"), "{e}");
        let e = err(&case("fluid = false\n"));
        assert_eq!(e.field, "model", "{e}");
        assert!(e.message.contains("needs path or prepare"), "{e}");
        // Not prepared: the solver refuses it and says who prepares it.
        let e = err(&case("prepare = \"prepare.toml\"\n"));
        assert_eq!(e.field, "model.prepare", "{e}");
        assert!(e.fix.as_deref().unwrap().contains("tsunamisph run"), "{e}");
    }

    #[test]
    fn settings_are_checked_before_the_model_is_prepared() {
        let dir = std::env::temp_dir().join(format!("tsph-settings-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("case.toml");
        let model = "[model]\nprepare = \"prepare.toml\"\n";
        std::fs::write(&path, format!("{HEAD}spacing = 0.05\n{BODY}\n{model}")).unwrap();
        // The prepare path comes back absolute, relative to the case file's folder.
        let c = load_settings(&path, None, None).unwrap();
        let m = c.model.as_ref().unwrap();
        assert_eq!(
            m.prepare.as_deref(),
            Some(dir.join("prepare.toml").to_str().unwrap())
        );
        assert!(m.path.is_none());
        // A bad number is found without the model, naming the override.
        let e = load_settings(&path, Some(-1.0), None).unwrap_err();
        assert_eq!(e.field, "spacing", "{e}");
        assert!(e.message.contains("overrides"), "{e}");
        // The prepared folder becomes the path, and `prepare` is gone from the case as run.
        let prepared = dir.join("prepared");
        let e = load_case_prepared(&path, Some(&prepared)).unwrap_err();
        assert_eq!(e.field, "model.path", "{e}");
        assert!(e.message.contains(prepared.to_str().unwrap()), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_wall_roughness_outside_the_log_law_is_refused_with_the_key() {
        let case = |physics: &str| format!("{HEAD}spacing = 0.05\n{BODY}\n[physics]\n{physics}");
        let ok = parse_case(&case("wall_roughness = 0.01\n"), "case.toml").unwrap();
        assert_eq!(ok.physics.wall_roughness, Some(0.01));
        let d = parse_case(&format!("{HEAD}spacing = 0.05\n{BODY}"), "case.toml").unwrap();
        assert_eq!(d.physics.wall_roughness, None);
        for text in [
            "wall_roughness = -0.01\n",
            "wall_roughness = 0.05\n",
            "wall_roughness = nan\n",
        ] {
            let e = err(&case(text));
            assert_eq!(e.field, "physics.wall_roughness", "{e}");
            assert!(
                e.message.contains("below the spacing") && e.fix.is_some(),
                "{e}"
            );
        }
    }

    #[test]
    fn shifting_and_position_correction_out_of_range_are_refused_with_the_key() {
        let case = |numerics: &str| format!("{HEAD}spacing = 0.05\n{BODY}\n[numerics]\n{numerics}");
        let ok = parse_case(&case("position_correction = 1.0\n"), "case.toml").unwrap();
        assert_eq!(ok.numerics.position_correction, 1.0);
        for (text, field) in [
            (
                "position_correction = -0.5\n",
                "numerics.position_correction",
            ),
            (
                "position_correction = 1.5\n",
                "numerics.position_correction",
            ),
            (
                "position_correction = nan\n",
                "numerics.position_correction",
            ),
            ("shifting = -1.0\n", "numerics.shifting"),
            ("shifting = inf\n", "numerics.shifting"),
        ] {
            let e = err(&case(text));
            assert_eq!(e.field, field, "{e}");
            assert!(e.fix.is_some(), "{e}");
        }
    }

    #[test]
    fn a_valid_case_passes_and_a_negative_spacing_does_not() {
        assert!(parse_case(&format!("{HEAD}spacing = 0.05\n{BODY}"), "c").is_ok());
        let e = err(&format!("{HEAD}spacing = -0.05\n{BODY}"));
        assert_eq!(e.field, "spacing");
    }
}
