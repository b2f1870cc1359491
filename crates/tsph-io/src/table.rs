//! In-memory time-series tables (`probes.csv`, `steps.csv`).
//!
//! The first column is the time (or the step) used by [`Table::truncate_after`]. A table is
//! serializable so a checkpoint can carry the history and a resumed run rewrites exactly the rows
//! it had. CSV values are written with Rust's shortest round-trip formatting, so reading the file
//! back gives the same `f64` bits.

use crate::atomic::write_atomic_with;
use crate::invalid_data;
use serde::{Deserialize, Serialize};
use std::io;
use std::path::Path;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    pub fn new(columns: Vec<String>) -> Self {
        Self {
            columns,
            rows: Vec::new(),
        }
    }

    /// Append one row.
    ///
    /// # Panics
    /// If the row does not have one value per column.
    pub fn push_row(&mut self, row: Vec<f64>) {
        assert_eq!(
            row.len(),
            self.columns.len(),
            "row of {} values for {} columns",
            row.len(),
            self.columns.len()
        );
        self.rows.push(row);
    }

    /// Drop the rows whose first column is greater than `time`.
    pub fn truncate_after(&mut self, time: f64) {
        self.rows
            .retain(|r| !(r.first().is_some_and(|&t| t > time)));
    }

    /// Write as CSV (header line, then one line per row), atomically.
    pub fn write_csv(&self, path: &Path) -> io::Result<()> {
        write_atomic_with(path, |w| {
            let header: Vec<String> = self.columns.iter().map(|c| quote(c)).collect();
            writeln!(w, "{}", header.join(","))?;
            for row in &self.rows {
                for (j, v) in row.iter().enumerate() {
                    if j > 0 {
                        w.write_all(b",")?;
                    }
                    // `{:?}` of f64 is the shortest string that parses back to the same bits.
                    write!(w, "{v:?}")?;
                }
                w.write_all(b"\n")?;
            }
            Ok(())
        })
    }

    /// Read a CSV written by [`Table::write_csv`] (numeric rows, quoted header names allowed).
    pub fn read_csv(path: &Path) -> io::Result<Self> {
        let text = std::fs::read_to_string(path)?;
        let mut lines = text.lines().enumerate();
        let (_, header) = lines
            .next()
            .ok_or_else(|| invalid_data(path, "empty CSV, no header"))?;
        let columns =
            split_header(header).map_err(|e| invalid_data(path, format!("line 1: {e}")))?;
        let mut table = Table::new(columns);
        for (i, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let row = line
                .split(',')
                .map(|s| s.trim().parse::<f64>())
                .collect::<Result<Vec<f64>, _>>()
                .map_err(|e| invalid_data(path, format!("line {}: {e}", i + 1)))?;
            if row.len() != table.columns.len() {
                return Err(invalid_data(
                    path,
                    format!(
                        "line {}: {} values for {} columns",
                        i + 1,
                        row.len(),
                        table.columns.len()
                    ),
                ));
            }
            table.rows.push(row);
        }
        Ok(table)
    }
}

/// RFC 4180 quoting of a header name, only where needed.
fn quote(name: &str) -> String {
    if name.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_string()
    }
}

/// Split a header line, honouring RFC 4180 quotes.
fn split_header(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (false, ',') => out.push(std::mem::take(&mut cur)),
            (false, '"') if cur.is_empty() => quoted = true,
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                cur.push('"');
            }
            (true, '"') => quoted = false,
            (_, c) => cur.push(c),
        }
    }
    if quoted {
        return Err("unterminated quote in header".into());
    }
    out.push(cur);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Table {
        let mut t = Table::new(vec!["time".into(), "gauge, 1".into(), "f_\"x\"".into()]);
        t.push_row(vec![0.0, 1.0 / 3.0, -0.0]);
        t.push_row(vec![0.1 + 0.2, 1e-300, 6.02e23]);
        t.push_row(vec![0.5, f64::MIN_POSITIVE, f64::MAX]);
        t.push_row(vec![0.75, f64::NAN, f64::NEG_INFINITY]);
        t
    }

    fn bits(t: &Table) -> Vec<Vec<u64>> {
        t.rows
            .iter()
            .map(|r| r.iter().map(|v| v.to_bits()).collect())
            .collect()
    }

    #[test]
    fn csv_round_trip_is_exact() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("probes.csv");
        let t = sample();
        t.write_csv(&path).unwrap();
        let back = Table::read_csv(&path).unwrap();
        assert_eq!(back.columns, t.columns);
        assert_eq!(bits(&back), bits(&t));
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with("time,\"gauge, 1\",\"f_\"\"x\"\"\"\n0.0,"),
            "{text}"
        );
    }

    #[test]
    fn truncate_after_drops_later_rows() {
        let mut t = sample();
        t.truncate_after(0.5);
        assert_eq!(t.rows.len(), 3);
        assert_eq!(t.rows.last().unwrap()[0], 0.5);
        t.truncate_after(0.3);
        assert_eq!(t.rows.len(), 1, "0.1 + 0.2 > 0.3 is dropped");
        t.truncate_after(-1.0);
        assert!(t.rows.is_empty());
    }

    #[test]
    #[should_panic(expected = "row of 2 values for 3 columns")]
    fn push_row_checks_width() {
        sample().push_row(vec![1.0, 2.0]);
    }

    #[test]
    fn read_reports_line() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("bad.csv");
        std::fs::write(&path, "time,a\n0.0,1.0\n0.1,x\n").unwrap();
        let e = Table::read_csv(&path).unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
    }
}
