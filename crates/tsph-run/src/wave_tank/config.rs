//! The wave-tank sections of the case file: `[bed]`, `[still_water]`, `[solitary_wave]`
//! (docs/boundaries.md, "Wave tanks"). Unknown keys are rejected like everywhere else.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The tank bottom as a piecewise-linear profile z_b(x), built as wall particles of the tank
/// (body "tank"); in 3D it is extruded across the tank in y. The profile must span the tank in
/// x (it is cut at the tank's x faces) and lie within the tank in z. Wall particles are the
/// lattice sites at or below z_b(x) closer than the wall thickness to the profile, each with
/// its nearest profile point as surface point and the direction to it as outward normal.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Bed {
    /// Profile vertices [[x, z], ...] (m), at least 2, x strictly increasing; z_b is linear
    /// between them.
    pub points: Vec<Vec<f64>>,
}

/// Still water at t = 0: every lattice site of the tank at or below `level` and above the bed
/// (`[bed]`, else the tank bottom) is water, at rest, with hydrostatic pressure. `level` is also
/// the datum of `surface_elevation` probes, of long-wave inlets and of the run-up in
/// summary.json. With a `[model]` nothing is filled (the model brings its water): the section
/// only gives that datum.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StillWater {
    /// Still-water level, an elevation z (m).
    pub level: f64,
}

/// A solitary wave on the still water at t = 0 (Boussinesq profile, Synolakis 1987):
/// eta = H sech^2(gamma (x - x0) / d), gamma = sqrt(3 H / (4 d)), with d the still-water depth
/// under the crest; the water is filled up to `level` + eta(x) and moves with
/// u = eta sqrt(g / d) along `direction`, w from continuity (docs/boundaries.md). Needs
/// `[still_water]`.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SolitaryWave {
    /// Wave height H above the still-water level (m); H / d at most 0.78.
    pub height: f64,
    /// x of the crest (m), over water; d = still-water level - bed height there.
    pub x0: f64,
    /// Travel direction: "+x" or "-x".
    pub direction: WaveDirection,
}

/// Direction of travel of a solitary wave.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub enum WaveDirection {
    /// Towards increasing x.
    #[serde(rename = "+x")]
    PlusX,
    /// Towards decreasing x.
    #[serde(rename = "-x")]
    MinusX,
}

impl WaveDirection {
    /// +1 or -1.
    pub fn sign(self) -> f64 {
        match self {
            WaveDirection::PlusX => 1.0,
            WaveDirection::MinusX => -1.0,
        }
    }
}
