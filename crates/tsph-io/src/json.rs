//! Pretty-printed JSON files (`summary.json`, reports), written atomically.

use crate::atomic::write_atomic_with;
use serde::Serialize;
use std::io;
use std::path::Path;

/// Write `value` as pretty-printed JSON with a trailing newline, atomically.
pub fn write_json_atomic<T: Serialize + ?Sized>(path: &Path, value: &T) -> io::Result<()> {
    write_atomic_with(path, |w| {
        serde_json::to_writer_pretty(&mut *w, value).map_err(io::Error::other)?;
        w.write_all(b"\n")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_pretty_json() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("summary.json");
        let v = serde_json::json!({"steps": 10, "volume_drift": 1e-4, "status": "ok"});
        write_json_atomic(&path, &v).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.contains("\n  \"steps\": 10") && text.ends_with("}\n"),
            "{text}"
        );
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, v);
    }

    #[test]
    fn serialize_error_keeps_old_file() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("s.json");
        write_json_atomic(&path, &1.5).unwrap();
        // serde_json writes NaN as null rather than failing; a map with non-string keys fails.
        let bad: std::collections::HashMap<(u8, u8), u8> = [((1, 2), 3)].into();
        assert!(write_json_atomic(&path, &bad).is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "1.5\n");
    }
}
