//! Thin PyO3 bindings: the Python package calls these; all logic lives in tsph-run/tsph-core.
//! Values cross the boundary as JSON strings so that the Python side stays free of Rust types.

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use std::path::Path;
use tsph_run::runner::{self, Progress, ProgressInfo};
use tsph_run::validate::{self, CaseError};

create_exception!(
    _core,
    CaseFileError,
    PyException,
    "A case file is invalid: args = (file, field, message, fix)."
);
create_exception!(
    _core,
    RunFailure,
    PyException,
    "A run could not be carried out (I/O, checkpoint)."
);

fn case_err(e: CaseError) -> PyErr {
    CaseFileError::new_err((e.file, e.field, e.message, e.fix))
}

/// Parse and check a case file (with the command-line overrides); returns the case as JSON.
/// `prepared`: the folder its `[model] prepare` configuration was prepared into.
#[pyfunction]
#[pyo3(signature = (path, spacing=None, t_end=None, prepared=None))]
fn load_case(
    path: &str,
    spacing: Option<f64>,
    t_end: Option<f64>,
    prepared: Option<&str>,
) -> PyResult<String> {
    let mut case =
        validate::load_case_prepared(Path::new(path), prepared.map(Path::new)).map_err(case_err)?;
    validate::apply_overrides(&mut case, path, spacing, t_end).map_err(case_err)?;
    serde_json::to_string(&case).map_err(|e| RunFailure::new_err(e.to_string()))
}

/// The checks of a case file that need no model (before its `[model] prepare` is prepared),
/// with the command-line overrides; returns the case as JSON, `[model]` paths absolute.
#[pyfunction]
#[pyo3(signature = (path, spacing=None, t_end=None))]
fn check_settings(path: &str, spacing: Option<f64>, t_end: Option<f64>) -> PyResult<String> {
    let case = validate::load_settings(Path::new(path), spacing, t_end).map_err(case_err)?;
    serde_json::to_string(&case).map_err(|e| RunFailure::new_err(e.to_string()))
}

/// The JSON schema of the case file.
#[pyfunction]
fn case_schema() -> String {
    let schema = schemars::schema_for!(tsph_run::case::Case);
    serde_json::to_string_pretty(&schema).expect("schema serialises")
}

struct PyProgress {
    callback: Option<PyObject>,
}

impl Progress for PyProgress {
    fn update(&mut self, info: &ProgressInfo) -> bool {
        let Some(cb) = &self.callback else {
            return true;
        };
        Python::with_gil(|py| {
            if let Err(e) = py.check_signals() {
                e.restore(py);
                return false;
            }
            let text = serde_json::to_string(info).unwrap_or_default();
            match cb.call1(py, (text,)) {
                Ok(v) => v.extract::<bool>(py).unwrap_or(true),
                Err(e) => {
                    e.restore(py);
                    false
                }
            }
        })
    }
}

/// Run a case (or resume a run folder). Returns summary.json's content. `prepared`: the folder
/// the case's `[model] prepare` configuration was prepared into.
#[pyfunction]
#[pyo3(signature = (case_path, out_dir, resume=false, spacing=None, t_end=None, threads=None, progress=None, prepared=None))]
#[allow(clippy::too_many_arguments)]
fn run_case(
    py: Python<'_>,
    case_path: &str,
    out_dir: &str,
    resume: bool,
    spacing: Option<f64>,
    t_end: Option<f64>,
    threads: Option<usize>,
    progress: Option<PyObject>,
    prepared: Option<&str>,
) -> PyResult<String> {
    let mut case = validate::load_case_prepared(Path::new(case_path), prepared.map(Path::new))
        .map_err(case_err)?;
    validate::apply_overrides(&mut case, case_path, spacing, t_end).map_err(case_err)?;
    let mut prog = PyProgress { callback: progress };
    let out = out_dir.to_string();
    let result = py.allow_threads(|| {
        runner::run_with_threads(&case, Path::new(&out), resume, threads, &mut prog)
    });
    // A Python exception raised in the callback (e.g. KeyboardInterrupt) takes precedence.
    if let Some(err) = PyErr::take(py) {
        if result.is_ok() {
            return Err(err);
        }
    }
    let summary = result.map_err(|e| RunFailure::new_err(e.to_string()))?;
    serde_json::to_string(&summary).map_err(|e| RunFailure::new_err(e.to_string()))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(load_case, m)?)?;
    m.add_function(wrap_pyfunction!(check_settings, m)?)?;
    m.add_function(wrap_pyfunction!(case_schema, m)?)?;
    m.add_function(wrap_pyfunction!(run_case, m)?)?;
    m.add("CaseFileError", m.py().get_type::<CaseFileError>())?;
    m.add("RunFailure", m.py().get_type::<RunFailure>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
