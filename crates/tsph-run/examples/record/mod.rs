//! `--json FILE` of the bench examples: the run's figures appended to FILE as one JSON line
//! with the case, the threads, the load average before and after and the solver build (the
//! record form of `tsunamisph bench --json`; rendered by validation/report.py).
use serde_json::{json, Value};
use std::path::PathBuf;

pub struct JsonRecord {
    path: Option<PathBuf>,
    load_before: Option<f64>,
}

impl JsonRecord {
    /// Takes `--json FILE` out of `args` (the other arguments keep their positions) and reads
    /// the load average before the run.
    pub fn from_args(args: &mut Vec<String>) -> JsonRecord {
        let path = args.iter().position(|a| a == "--json").map(|k| {
            assert!(k + 1 < args.len(), "--json needs a FILE");
            let file = args.remove(k + 1);
            args.remove(k);
            PathBuf::from(file)
        });
        let load_before = tsph_io::results::load_average();
        JsonRecord { path, load_before }
    }

    /// Append `{"bench": bench, "case_file": case, "threads", ...fields, "load_average",
    /// "solver_build"}` to the file (nothing without `--json`).
    pub fn write(&self, bench: &str, case: &str, fields: Value) {
        let Some(path) = &self.path else { return };
        let mut record = json!({
            "bench": bench,
            "case_file": case,
            "threads": rayon::current_num_threads(),
        });
        let o = record.as_object_mut().unwrap();
        o.extend(fields.as_object().expect("an object").clone());
        o.insert(
            "load_average".into(),
            json!([self.load_before, tsph_io::results::load_average()]),
        );
        o.insert(
            "solver_build".into(),
            tsph_io::results::solver_build().expect("the executable's build"),
        );
        tsph_io::results::append_json_line(path, &record)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        println!("record appended to {}", path.display());
    }
}
