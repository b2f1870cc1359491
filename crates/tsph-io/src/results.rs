//! Result files of the measuring tools outside Python (the bench examples and the
//! figure-printing tests of tsph-run), in the two forms that validation/report.py turns into the
//! tables of the docs: JSON lines appended to a file ([`append_json_line`]) and a check's
//! `metrics.json` holding one entry per measurement ([`merge_metrics`]). Each carries the build
//! that measured it ([`solver_build`]).

use serde_json::{json, Map, Value};
use sha2::{Digest, Sha256};
use std::io::{self, Write};
use std::path::Path;
use std::sync::Mutex;

/// The running executable as `{"file": name, "sha256": first 16 hex digits of its sha256}`: the
/// `solver_build` of a record, taken the way `tsunamisph bench` takes it of the Python extension
/// that runs its cases (python/tsunamisph/bench.py `solver_build`).
pub fn solver_build() -> io::Result<Value> {
    let exe = std::env::current_exe()?;
    let digest = Sha256::digest(std::fs::read(&exe)?);
    let hex: String = digest[..8].iter().map(|b| format!("{b:02x}")).collect();
    let file = exe.file_name().map(|f| f.to_string_lossy().into_owned());
    Ok(json!({"file": file, "sha256": hex}))
}

/// The 1-minute load average (`/proc/loadavg`; `None` where there is none).
pub fn load_average() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// Append `record` to `path` as one JSON line (the folder is created).
pub fn append_json_line(path: &Path, record: &Value) -> io::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)?;
    writeln!(f, "{record}")
}

/// One writer of a metrics file at a time within this process (the tests of one binary run in
/// threads).
static METRICS: Mutex<()> = Mutex::new(());

/// Set entry `key` of the JSON object in `path` (created with its folder if missing) to `value`
/// with `"solver_build"` added, keeping the other entries; written atomically.
pub fn merge_metrics(path: &Path, key: &str, mut value: Value) -> io::Result<()> {
    let _one = METRICS.lock().unwrap_or_else(|e| e.into_inner());
    let mut all: Map<String, Value> = match std::fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(&text).map_err(|e| crate::invalid_data(path, e))?,
        Err(e) if e.kind() == io::ErrorKind::NotFound => Map::new(),
        Err(e) => return Err(e),
    };
    if let Value::Object(o) = &mut value {
        o.insert("solver_build".into(), solver_build()?);
    }
    all.insert(key.into(), value);
    crate::write_json_atomic(path, &all)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_are_appended_and_entries_merged_with_the_build() {
        let d = tempfile::tempdir().unwrap();
        let lines = d.path().join("sub/records.jsonl");
        append_json_line(&lines, &json!({"a": 1})).unwrap();
        append_json_line(&lines, &json!({"a": 2})).unwrap();
        let text = std::fs::read_to_string(&lines).unwrap();
        assert_eq!(text, "{\"a\":1}\n{\"a\":2}\n");

        let m = d.path().join("check/metrics.json");
        merge_metrics(&m, "first", json!({"x": 1.5})).unwrap();
        merge_metrics(&m, "second", json!({"y": 2})).unwrap();
        merge_metrics(&m, "first", json!({"x": 2.5})).unwrap();
        let back: Value = serde_json::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
        assert_eq!(back["first"]["x"], 2.5);
        assert_eq!(back["second"]["y"], 2);
        let sha = back["first"]["solver_build"]["sha256"].as_str().unwrap();
        assert_eq!(sha.len(), 16);
        assert!(sha.chars().all(|c| c.is_ascii_hexdigit()));
    }
}
