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

/// A piston wavemaker: the tank's wall on `face` (an x face listed in `tank.walls`), from the
/// bottom to the tank top and across the tank in y, moved along x by a displacement X(t)
/// (docs/boundaries.md, "Piston wavemaker"). X is measured into the tank from the face
/// (X >= 0: towards the water, +x on x_min and -x on x_max) and is 0 at t = 0. Give
/// `displacement` (a file) or `solitary` (the signal generated from a wave height).
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Wavemaker {
    /// The paddle's face: "x_min" or "x_max", a wall of the tank.
    pub face: crate::case::Face,
    /// CSV file with the columns `time` (s) and `displacement` (m, X into the tank), a header
    /// naming them, one row per time (`#` lines and blank lines skipped; other columns
    /// ignored); it must start at t <= 0 with X = 0 and reach `end_time`. X(t) is the cubic
    /// Hermite interpolant with central-difference slopes. A relative path is relative to the
    /// case file's folder (stored absolute once loaded).
    #[serde(default)]
    pub displacement: Option<String>,
    /// Generate X(t) for a solitary wave (Goring 1978) instead of reading it.
    #[serde(default)]
    pub solitary: Option<WavemakerSolitary>,
}

/// The piston signal of a solitary wave of height H on the still water at the paddle
/// (Goring 1978): dX/dt = c eta(X, t) / (d + eta(X, t)) with the Boussinesq profile
/// eta = H sech^2(k (X - x_c(t))), k = sqrt(3 H / (4 d^3)), c = sqrt(g (d + H)), the crest at
/// x_c(t) = S / 2 + c (t - T / 2), stroke S = sqrt(16 H d / 3) and duration T: the paddle starts
/// with eta = 0.002 H at it and the crest leaves it at t = T / 2 (docs/boundaries.md). Needs
/// `[still_water]`; d = the still-water depth at the paddle.
#[derive(Clone, Debug, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WavemakerSolitary {
    /// Wave height H above the still-water level (m); H / d at most 0.78.
    pub height: f64,
}
