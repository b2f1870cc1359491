//! tsunamisph writers and readers for the `run` stage (see `docs/formats.md`).
//!
//! Every file is written atomically through [`atomic`]: a reader (ParaView, `post`, a resumed run)
//! never sees a half-written file, and a crash mid-write leaves the previous version in place.
//!
//! - [`atomic`]: write-to-temporary, fsync, rename.
//! - [`vtu`]: particle snapshots as VTK XML unstructured grids (and a reader for tests / post).
//! - [`pvd`]: the ParaView time-series index of the snapshots.
//! - [`pvtu`]: the parallel snapshot index naming one `.vtu` piece per rank.
//! - [`table`]: in-memory time-series tables (probes, steps) written as CSV.
//! - [`checkpoint`]: versioned, CRC-checked binary restart files.
//! - [`json`]: pretty-printed JSON (summaries, reports).
//! - [`memory`]: peak and current resident memory of this process.
//! - [`results`]: result records of the benches and tests for the docs' tables.

pub mod atomic;
pub mod checkpoint;
pub mod json;
pub mod memory;
pub mod pvd;
pub mod pvtu;
pub mod results;
pub mod table;
pub mod vtu;
mod xml;

pub use atomic::{write_atomic, write_atomic_with};
pub use checkpoint::CheckpointError;
pub use json::write_json_atomic;
pub use memory::{current_memory_bytes, peak_memory_bytes};
pub use pvd::Pvd;
pub use table::Table;
pub use vtu::{read_snapshot_arrays, write_snapshot, SnapshotData};

/// An `InvalidData` error whose message names the file.
pub(crate) fn invalid_data(path: &std::path::Path, msg: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::InvalidData,
        format!("{}: {msg}", path.display()),
    )
}
