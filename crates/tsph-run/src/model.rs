//! Reading a prepared analysis model (the `tsunamisph prepare` output, docs/formats.md) and
//! checking it against the case: model.json, the boundary arrays
//! `model/boundary/{position,surface_point,normal}.npy` (N, 3) float64 and `body.npy` (N,) int32,
//! and the water `model/fluid/{position,velocity}.npy` (M, 3) float64.
//!
//! Every problem is one [`CaseError`] whose `file` is the offending model file and whose `field`
//! names the key or the array row; nothing is run with a model that fails a check.

use crate::case::Case;
use crate::validate::CaseError;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use tsph_core::Vec3;

/// The parts of model.json the solver uses (other keys are ignored).
#[derive(Clone, Debug, Deserialize)]
pub struct ModelInfo {
    pub format: String,
    pub version: u32,
    /// Particle spacing dx (m).
    pub spacing: f64,
    pub dimension: usize,
    /// Wall thickness in particle layers.
    pub layers: i64,
    pub bodies: Vec<ModelBody>,
    #[serde(default)]
    pub n_boundary: Option<usize>,
    #[serde(default)]
    pub n_fluid: Option<usize>,
}

#[derive(Clone, Debug, Deserialize)]
pub struct ModelBody {
    pub id: i64,
    pub name: String,
    #[serde(default)]
    pub kind: String,
    /// Buildings: the ground elevation at the building (m, model coordinates), if given.
    #[serde(default)]
    pub ground: Option<f64>,
}

/// A model read into memory, all values checked finite.
#[derive(Clone, Debug)]
pub struct ModelData {
    /// The prepare output folder (absolute when the case was loaded from a file).
    pub dir: PathBuf,
    pub info: ModelInfo,
    /// Boundary particle positions (m), nearest wall-surface points (m), unit outward normals.
    pub wall_pos: Vec<Vec3>,
    pub wall_point: Vec<Vec3>,
    pub wall_normal: Vec<Vec3>,
    /// Index into `info.bodies`.
    pub wall_body: Vec<i32>,
    /// Water positions (m) and velocities (m/s); empty when `[model] fluid = false`.
    pub fluid_pos: Vec<Vec3>,
    pub fluid_vel: Vec<Vec3>,
}

impl ModelData {
    /// Box of all model particles (m).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f64::INFINITY);
        let mut hi = Vec3::splat(f64::NEG_INFINITY);
        for x in self.wall_pos.iter().chain(&self.fluid_pos) {
            lo = lo.min(*x);
            hi = hi.max(*x);
        }
        (lo, hi)
    }
}

/// The file or folder `path` of a `[model]` key, a relative path taken relative to the folder of
/// `case_file` (the case file's path as given; "" or a bare name means the current folder).
pub fn resolve_dir(path: &str, case_file: &str) -> PathBuf {
    let p = Path::new(path);
    if p.is_absolute() {
        return p.to_path_buf();
    }
    let base = Path::new(case_file)
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    base.join(p)
}

fn err(file: &Path, field: &str, message: impl Into<String>, fix: Option<&str>) -> CaseError {
    CaseError {
        file: file.display().to_string(),
        field: field.into(),
        message: message.into(),
        fix: fix.map(Into::into),
    }
}

const REPREPARE: &str =
    "run `tsunamisph prepare CONFIG --out DIR` again and point [model].path at DIR";

/// Read an .npy array of `cols` columns (`cols` = 0: a 1D array), returning its rows flattened
/// and the row count.
fn read_npy<T: npyz::Deserialize>(
    path: &Path,
    cols: u64,
    what: &str,
) -> Result<(Vec<T>, usize), CaseError> {
    let file = std::fs::File::open(path).map_err(|e| {
        err(
            path,
            "",
            format!("cannot open the model array: {e}"),
            Some(REPREPARE),
        )
    })?;
    let npy = npyz::NpyFile::new(std::io::BufReader::new(file)).map_err(|e| {
        err(
            path,
            "header",
            format!("not a readable .npy file: {e}"),
            Some(REPREPARE),
        )
    })?;
    let shape = npy.shape().to_vec();
    let expected = if cols == 0 {
        "(N,)".to_string()
    } else {
        format!("(N, {cols})")
    };
    let ok = if cols == 0 {
        shape.len() == 1
    } else {
        shape.len() == 2 && shape[1] == cols
    };
    if !ok {
        return Err(err(
            path,
            "shape",
            format!("has shape {shape:?}, expected {expected} ({what})"),
            Some(REPREPARE),
        ));
    }
    if npy.order() != npyz::Order::C {
        return Err(err(
            path,
            "order",
            "is stored in Fortran order, expected C order",
            Some("save it with numpy.ascontiguousarray"),
        ));
    }
    let dtype = npy.dtype().descr();
    let rows = shape[0] as usize;
    let data = npy.into_vec::<T>().map_err(|e| {
        err(
            path,
            "dtype",
            format!("cannot be read as {what}: {e} (dtype {dtype})"),
            Some(REPREPARE),
        )
    })?;
    Ok((data, rows))
}

fn read_vec3(path: &Path, what: &str) -> Result<Vec<Vec3>, CaseError> {
    let (data, rows) = read_npy::<f64>(path, 3, what)?;
    if let Some(k) = data.iter().position(|v| !v.is_finite()) {
        return Err(err(
            path,
            &format!("row {}", k / 3),
            format!("holds a non-finite value ({}) in {what}", data[k]),
            Some(REPREPARE),
        ));
    }
    Ok((0..rows)
        .map(|r| Vec3::new(data[3 * r], data[3 * r + 1], data[3 * r + 2]))
        .collect())
}

fn same_rows(path: &Path, n: usize, expected: usize, of: &str) -> Result<(), CaseError> {
    if n != expected {
        return Err(err(
            path,
            "shape",
            format!("has {n} rows but {of} has {expected}"),
            Some(REPREPARE),
        ));
    }
    Ok(())
}

/// Read and check the model of `case` (its `[model]` section must be present). `case_file`
/// names the case in messages and anchors a relative `[model].path`.
pub fn load(case: &Case, case_file: &str) -> Result<ModelData, CaseError> {
    let m = case.model.as_ref().expect("case has a [model]");
    let Some(path) = m.path.as_deref() else {
        return Err(crate::validate::unprepared(case_file));
    };
    let dir = resolve_dir(path, case_file);
    if !dir.is_dir() {
        return Err(CaseError {
            file: case_file.into(),
            field: "model.path".into(),
            message: format!("the model folder {} does not exist", dir.display()),
            fix: Some(
                "give the folder written by `tsunamisph prepare CONFIG --out DIR` \
                 (relative paths are relative to the case file)"
                    .into(),
            ),
        });
    }
    let json_path = dir.join("model").join("model.json");
    let text = std::fs::read_to_string(&json_path).map_err(|e| {
        err(
            &json_path,
            "",
            format!("cannot read the model description: {e}"),
            Some("[model].path must be a prepare output folder (it holds model/model.json)"),
        )
    })?;
    let info: ModelInfo = serde_json::from_str(&text).map_err(|e| {
        err(
            &json_path,
            "",
            format!("not a valid model description: {e}"),
            Some(REPREPARE),
        )
    })?;
    if info.format != "tsunamisph-model" || info.version != 1 {
        return Err(err(
            &json_path,
            "format",
            format!(
                "is '{}' version {}, expected 'tsunamisph-model' version 1",
                info.format, info.version
            ),
            Some(REPREPARE),
        ));
    }
    if info.dimension != case.dimension {
        return Err(err(
            &json_path,
            "dimension",
            format!(
                "the model is {}D but the case has dimension = {}",
                info.dimension, case.dimension
            ),
            Some("prepared models are 3D: set dimension = 3"),
        ));
    }
    if info.spacing.is_nan()
        || info.spacing <= 0.0
        || (info.spacing - case.spacing).abs() > 1e-9 * case.spacing
    {
        return Err(err(
            &json_path,
            "spacing",
            format!(
                "the model's spacing is {} m but the case's spacing is {} m; they must be equal \
                 (the wall particles sit on the model's lattice)",
                info.spacing, case.spacing
            ),
            Some(&format!(
                "set spacing = {} in the case (or prepare the model again with spacing = {})",
                info.spacing, case.spacing
            )),
        ));
    }
    let params = crate::build::solver_params(case);
    let need = crate::build::wall_layers(&params);
    if info.layers < need {
        return Err(err(
            &json_path,
            "layers",
            format!(
                "the model's walls are {} particle layers thick, the kernel support 2h = {:.2} dx \
                 needs {need}",
                info.layers,
                params.kernel().support() / params.dx
            ),
            Some(&format!(
                "prepare the model with [boundary] layers = {need}"
            )),
        ));
    }
    for (k, b) in info.bodies.iter().enumerate() {
        if info.bodies[..k].iter().any(|o| o.name == b.name) {
            return Err(err(
                &json_path,
                &format!("bodies[{k}].name"),
                format!("the body name '{}' is used twice", b.name),
                Some(REPREPARE),
            ));
        }
    }

    let bdir = dir.join("model").join("boundary");
    let p_pos = bdir.join("position.npy");
    let wall_pos = read_vec3(&p_pos, "boundary positions (m), float64")?;
    let n = wall_pos.len();
    if let Some(nb) = info.n_boundary {
        if nb != n {
            return Err(err(
                &p_pos,
                "shape",
                format!("has {n} rows but model.json says n_boundary = {nb}"),
                Some(REPREPARE),
            ));
        }
    }
    let p_sp = bdir.join("surface_point.npy");
    let wall_point = read_vec3(&p_sp, "nearest wall-surface points (m), float64")?;
    same_rows(&p_sp, wall_point.len(), n, "position.npy")?;
    let p_n = bdir.join("normal.npy");
    let wall_normal = read_vec3(&p_n, "unit outward normals, float64")?;
    same_rows(&p_n, wall_normal.len(), n, "position.npy")?;
    if let Some(k) = wall_normal
        .iter()
        .position(|v| (v.length() - 1.0).abs() > 1e-3)
    {
        return Err(err(
            &p_n,
            &format!("row {k}"),
            format!(
                "is not a unit vector (length {:.4})",
                wall_normal[k].length()
            ),
            Some(REPREPARE),
        ));
    }
    let p_b = bdir.join("body.npy");
    let (wall_body, nbody) = read_npy::<i32>(&p_b, 0, "body ids, int32")?;
    same_rows(&p_b, nbody, n, "position.npy")?;
    if let Some(k) = wall_body
        .iter()
        .position(|&b| b < 0 || b as usize >= info.bodies.len())
    {
        return Err(err(
            &p_b,
            &format!("row {k}"),
            format!(
                "body id {} is not an index into model.json's {} bodies",
                wall_body[k],
                info.bodies.len()
            ),
            Some(REPREPARE),
        ));
    }

    let (mut fluid_pos, mut fluid_vel) = (Vec::new(), Vec::new());
    if m.fluid {
        let fdir = dir.join("model").join("fluid");
        let f_pos = fdir.join("position.npy");
        let f_vel = fdir.join("velocity.npy");
        let absent_ok = info.n_fluid == Some(0) && !f_pos.exists() && !f_vel.exists();
        if !absent_ok {
            fluid_pos = read_vec3(&f_pos, "water positions (m), float64")?;
            fluid_vel = read_vec3(&f_vel, "water velocities (m/s), float64")?;
            same_rows(
                &f_vel,
                fluid_vel.len(),
                fluid_pos.len(),
                "fluid/position.npy",
            )?;
            if let Some(nf) = info.n_fluid {
                if nf != fluid_pos.len() {
                    return Err(err(
                        &f_pos,
                        "shape",
                        format!(
                            "has {} rows but model.json says n_fluid = {nf}",
                            fluid_pos.len()
                        ),
                        Some(REPREPARE),
                    ));
                }
            }
        }
    }
    Ok(ModelData {
        dir,
        info,
        wall_pos,
        wall_point,
        wall_normal,
        wall_body,
        fluid_pos,
        fluid_vel,
    })
}

/// Hydrostatic start of the model's water: p = rho0 g (z_top + dx/2 - z) with z_top the highest
/// water particle of the particle's lattice column (the free surface is half a spacing above the
/// top particle, as for the lattice blocks of the case's `[[fluid]]`).
pub fn hydrostatic_pressure(pos: &[Vec3], dx: f64, rho0: f64, g: f64) -> Vec<f64> {
    use std::collections::HashMap;
    let key = |x: &Vec3| ((x.x / dx).floor() as i64, (x.y / dx).floor() as i64);
    let mut top: HashMap<(i64, i64), f64> = HashMap::new();
    for x in pos {
        let t = top.entry(key(x)).or_insert(f64::NEG_INFINITY);
        *t = t.max(x.z);
    }
    pos.iter()
        .map(|x| rho0 * g * (top[&key(x)] + 0.5 * dx - x.z).max(0.0))
        .collect()
}
