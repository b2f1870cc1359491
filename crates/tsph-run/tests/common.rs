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
