//! tsunamisph case files, model building and the run loop.

pub mod budget;
pub mod build;
pub mod case;
pub mod hazard;
pub mod inflow;
pub mod loads;
pub mod model;
pub mod probes;
pub mod runner;
pub mod sites;
pub mod validate;
pub mod wave_tank;
