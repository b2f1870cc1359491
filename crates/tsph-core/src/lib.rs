//! tsunamisph numerics.
//!
//! One implementation for 2D and 3D: positions are always 3-vectors; a 2D case lives in the
//! x-z plane (y = 0, gravity along -z) and only the kernel normalisation and the neighbour grid
//! (one cell thick in y) know the dimension. See `docs/architecture.md` for the flow of one step.

pub mod boundary;
pub mod comm;
pub mod comm_meter;
pub mod compression;
pub mod diagnostics;
pub mod dim;
pub mod dppe;
pub mod exchange;
pub mod halo;
pub mod kernel;
pub mod linalg;
pub mod moving_walls;
pub mod multigrid;
pub mod neighbours;
pub mod normals;
pub mod operators;
pub mod params;
pub mod particles;
pub mod partition;
pub mod penetration;
pub mod ppe;
pub mod probes;
pub mod projection;
pub mod ranks;
pub mod reduce;
pub mod sheets;
pub mod shifting;
pub mod sparse;
pub mod step;
/// Test helpers (an in-process communicator of N ranks); for other crates' tests with the
/// `testing` feature.
#[cfg(any(test, feature = "testing"))]
#[doc(hidden)]
pub mod testing;
pub mod wall_friction;

pub use glam::DVec3 as Vec3;
