//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use tsph_run::case::Case;
use tsph_run::validate;

/// The repository root (two levels above this crate).
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// Load a case from `cases/`, with overrides.
pub fn case(name: &str, spacing: Option<f64>, t_end: Option<f64>) -> Case {
    let path = repo().join("cases").join(name);
    let mut c = validate::load_case(&path).unwrap_or_else(|e| panic!("{e}"));
    validate::apply_overrides(&mut c, name, spacing, t_end).unwrap();
    c
}

/// The figures a test measured, for the docs' tables: with `TSUNAMISPH_RESULTS=DIR` set (a
/// folder, relative to the repository root), `value` becomes entry `key` of
/// `DIR/check/metrics.json` with the test binary's build (`tsph_io::results::merge_metrics`;
/// rendered by validation/report.py); without it nothing is written.
pub fn save_results(check: &str, key: &str, value: serde_json::Value) {
    let Ok(dir) = std::env::var("TSUNAMISPH_RESULTS") else {
        return;
    };
    let path = repo().join(dir).join(check).join("metrics.json");
    tsph_io::results::merge_metrics(&path, key, value)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

pub fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tsph-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Column `name` of probes.csv as (time, value) pairs.
pub fn probe(dir: &Path, name: &str) -> Vec<(f64, f64)> {
    let t = tsph_io::Table::read_csv(&dir.join("probes.csv")).unwrap();
    let k = t
        .columns
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    t.rows.iter().map(|r| (r[0], r[k])).collect()
}

/// Write an (n, 3) float64 .npy file.
pub fn write_f64(path: &Path, rows: &[[f64; 3]]) {
    use npyz::WriterBuilder;
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&[rows.len() as u64, 3])
        .writer(f)
        .begin_nd()
        .unwrap();
    w.extend(rows.iter().flatten().copied()).unwrap();
    w.finish().unwrap();
}

/// Write an (n,) int32 .npy file.
pub fn write_i32(path: &Path, v: &[i32]) {
    use npyz::WriterBuilder;
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&[v.len() as u64])
        .writer(f)
        .begin_nd()
        .unwrap();
    w.extend(v.iter().copied()).unwrap();
    w.finish().unwrap();
}

/// Read an (n, 3) float64 .npy file.
pub fn read_rows(path: &Path) -> Vec<[f64; 3]> {
    let f = std::fs::File::open(path).unwrap();
    let v: Vec<f64> = npyz::NpyFile::new(std::io::BufReader::new(f))
        .unwrap()
        .into_vec()
        .unwrap();
    v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// The arrays of a prepared model folder (docs/formats.md), as `tsunamisph prepare` writes them.
#[derive(Default)]
pub struct ModelArrays {
    /// Boundary (wall) particle positions.
    pub pos: Vec<[f64; 3]>,
    /// Nearest point on the true wall surface of each boundary particle.
    pub surface_point: Vec<[f64; 3]>,
    /// Outward unit normal of the surface at that point.
    pub normal: Vec<[f64; 3]>,
    /// Index into model.json `bodies` of each boundary particle.
    pub body: Vec<i32>,
    /// Water particle positions (written with zero velocity).
    pub fluid: Vec<[f64; 3]>,
}

impl ModelArrays {
    pub fn push_wall(&mut self, x: [f64; 3], surface_point: [f64; 3], normal: [f64; 3], body: i32) {
        self.pos.push(x);
        self.surface_point.push(surface_point);
        self.normal.push(normal);
        self.body.push(body);
    }

    /// The wall particles of a box building on the lattice of spacing `dx` (sites at
    /// (i + 1/2) dx): the sites inside [b_min, b_max] from 3 layers below z = 0 to the roof,
    /// kept within 3 layers of a side wall or the roof, each with its nearest face point and
    /// that face's outward normal, as `body`.
    pub fn push_box_building(&mut self, b_min: [f64; 3], b_max: [f64; 3], dx: f64, body: i32) {
        let n = |v: f64| (v / dx).round() as i64;
        let c = |i: i64| (i as f64 + 0.5) * dx;
        for k in -3..n(b_max[2]) {
            for j in n(b_min[1])..n(b_max[1]) {
                for i in n(b_min[0])..n(b_max[0]) {
                    let x = [c(i), c(j), c(k)];
                    let faces = [
                        (x[0] - b_min[0], 0, -1.0),
                        (b_max[0] - x[0], 0, 1.0),
                        (x[1] - b_min[1], 1, -1.0),
                        (b_max[1] - x[1], 1, 1.0),
                        (b_max[2] - x[2], 2, 1.0),
                    ];
                    let (d, a, s) = faces
                        .iter()
                        .copied()
                        .min_by(|p, q| p.0.total_cmp(&q.0))
                        .unwrap();
                    if d > 3.0 * dx {
                        continue;
                    }
                    let mut q = x;
                    q[a] = if s > 0.0 { b_max[a] } else { b_min[a] };
                    let mut nv = [0.0; 3];
                    nv[a] = s;
                    self.push_wall(x, q, nv, body);
                }
            }
        }
    }
}

/// Write `dir/model/{boundary,fluid}/*.npy` and `dir/model/model.json`: `json` (an object) gets
/// the format, version, dimension 3, `n_boundary` and `n_fluid` filled in.
pub fn write_model_folder(dir: &Path, m: &ModelArrays, mut json: serde_json::Value) {
    let b = dir.join("model/boundary");
    let f = dir.join("model/fluid");
    std::fs::create_dir_all(&b).unwrap();
    std::fs::create_dir_all(&f).unwrap();
    write_f64(&b.join("position.npy"), &m.pos);
    write_f64(&b.join("surface_point.npy"), &m.surface_point);
    write_f64(&b.join("normal.npy"), &m.normal);
    write_i32(&b.join("body.npy"), &m.body);
    write_f64(&f.join("position.npy"), &m.fluid);
    write_f64(&f.join("velocity.npy"), &vec![[0.0; 3]; m.fluid.len()]);
    let o = json.as_object_mut().expect("model.json must be an object");
    o.insert("format".into(), "tsunamisph-model".into());
    o.insert("version".into(), 1.into());
    o.insert("dimension".into(), 3.into());
    o.insert("n_boundary".into(), m.pos.len().into());
    o.insert("n_fluid".into(), m.fluid.len().into());
    std::fs::write(dir.join("model/model.json"), json.to_string()).unwrap();
}

/// The snapshot files of a run folder, in time order.
pub fn snapshots(run: &Path) -> Vec<PathBuf> {
    snapshot_files(run, "vtu")
}

/// The files with extension `ext` in a run's snapshot folder (`"vtu"`: one rank's snapshots,
/// `"pvtu"`: the indexes of a decomposed run's), in time order.
pub fn snapshot_files(run: &Path, ext: &str) -> Vec<PathBuf> {
    let mut snaps: Vec<_> = std::fs::read_dir(run.join("snapshots"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    snaps.sort();
    snaps
}

/// A 2D tank 0.4 m long with still water `level` deep, open on x_min with a long-wave inlet of
/// constant elevation `eta` (z) there (`absorbing` as the inlet key), a wall on x_max; spacing
/// `dx`, one output at `end_time`.
pub fn long_wave_tank(dx: f64, level: f64, eta: f64, end_time: f64, absorbing: bool) -> String {
    format!(
        r#"
name = "long_wave_tank"
dimension = 2
spacing = {dx}
end_time = {end_time}
output_interval = {end_time}

[tank]
min = [0.0, 0.0]
max = [0.4, 0.25]
walls = ["z_min", "x_max"]

[still_water]
level = {level}

[[inlet]]
name = "offshore"
face = "x_min"
eta = {eta}
velocity = "long_wave"
absorbing = {absorbing}
"#
    )
}
