//! The ParaView time-series index (`particles.pvd`): one `DataSet` per snapshot with its simulated
//! time and its file name relative to the `.pvd`.

use crate::atomic::write_atomic;
use crate::{invalid_data, xml};
use serde::{Deserialize, Serialize};
use std::io;
use std::path::Path;

/// A VTK `Collection` file: `(time, relative file)` entries in the order pushed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pvd {
    pub entries: Vec<(f64, String)>,
}

impl Pvd {
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a snapshot at simulated time `time` (s); `relative_file` is relative to the `.pvd`.
    pub fn push(&mut self, time: f64, relative_file: impl Into<String>) {
        self.entries.push((time, relative_file.into()));
    }

    /// Drop the entries later than `time` (a resumed run rewrites them).
    pub fn truncate_after(&mut self, time: f64) {
        // Through `partial_cmp`, so an entry with a NaN time is kept, not silently lost.
        self.entries
            .retain(|(t, _)| t.partial_cmp(&time) != Some(std::cmp::Ordering::Greater));
    }

    /// Write the collection atomically. Times are written with round-trip precision.
    pub fn write(&self, path: &Path) -> io::Result<()> {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n\
             <VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  \
             <Collection>\n",
        );
        for (t, file) in &self.entries {
            s.push_str(&format!(
                "    <DataSet timestep=\"{t:?}\" group=\"\" part=\"0\" file=\"{}\"/>\n",
                xml::escape(file)
            ));
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        write_atomic(path, s.as_bytes())
    }

    /// Read a collection (as written by [`Pvd::write`]; other attributes are ignored).
    pub fn read(path: &Path) -> io::Result<Self> {
        let text = std::fs::read_to_string(path)?;
        let bad = |msg: String| invalid_data(path, msg);
        let head = xml::tags(&text, "VTKFile").map_err(bad)?;
        if head.first().and_then(|t| t.get("type")) != Some("Collection") {
            return Err(bad("not a VTKFile of type Collection".into()));
        }
        let mut pvd = Pvd::new();
        for tag in xml::tags(&text, "DataSet").map_err(bad)? {
            let t = tag.get("timestep").unwrap_or("0");
            let t: f64 = t.parse().map_err(|_| bad(format!("bad timestep {t:?}")))?;
            let file = tag
                .get("file")
                .ok_or_else(|| bad("DataSet without file".into()))?;
            pvd.push(t, file);
        }
        Ok(pvd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_read_round_trip() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("particles.pvd");
        let mut pvd = Pvd::new();
        pvd.push(0.0, "snapshots/snap_000000.vtu");
        pvd.push(0.1 + 0.2, "snapshots/snap_000010.vtu");
        pvd.push(1e-7, "odd & <name>\".vtu");
        pvd.write(&path).unwrap();
        assert_eq!(Pvd::read(&path).unwrap(), pvd);

        pvd.truncate_after(0.2);
        assert_eq!(pvd.entries.len(), 2);
        assert_eq!(pvd.entries[1].0, 1e-7);
    }

    #[test]
    fn rejects_other_files() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("x.pvd");
        std::fs::write(&path, "<VTKFile type=\"UnstructuredGrid\"></VTKFile>").unwrap();
        assert_eq!(
            Pvd::read(&path).unwrap_err().kind(),
            io::ErrorKind::InvalidData
        );
    }
}
