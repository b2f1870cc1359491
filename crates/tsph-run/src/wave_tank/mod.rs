//! Wave-tank tools (docs/boundaries.md, "Wave tanks"): a bed from a profile (`[bed]`), still
//! water over it (`[still_water]`), a solitary wave in the initial condition
//! (`[solitary_wave]`), surface-elevation gauges relative to still water (also on a prepared
//! model, where `[still_water]` only gives the level), the maximum run-up on the bed
//! (summary.json) and a piston wavemaker (`[wavemaker]`) driven by a displacement series or by
//! the solitary-wave signal.

pub mod bed;
pub mod check;
pub mod config;
pub mod fill;
pub mod gauge;
pub mod goring;
pub mod paddle_path;
pub mod runup;
pub mod solitary;
pub mod wavemaker;

use crate::build::vec3;
use crate::case::Case;
use bed::Profile;
use solitary::Solitary;
use tsph_core::Vec3;

/// The bottom of a tank case: the `[bed]` profile, else the tank's lower z face.
#[derive(Clone, Debug)]
pub enum Bottom {
    Bed(Profile),
    Flat(f64),
}

impl Bottom {
    /// The bottom of a checked case with a `[tank]` (None without one).
    pub fn of(case: &Case) -> Option<Bottom> {
        let t = case.tank.as_ref()?;
        let (lo, hi) = (vec3(&t.min), vec3(&t.max));
        Some(match &case.bed {
            Some(b) => Bottom::Bed(Profile::new(&b.points, lo.x, hi.x)),
            None => Bottom::Flat(lo.z),
        })
    }

    /// Bottom height at x (m).
    pub fn height(&self, x: f64) -> f64 {
        match self {
            Bottom::Bed(p) => p.height(x),
            Bottom::Flat(z) => *z,
        }
    }

    /// True where a lattice site may hold water: above the bottom (bed::Profile::is_water).
    pub fn is_water(&self, p: Vec3, dx: f64) -> bool {
        match self {
            Bottom::Bed(b) => b.is_water(p, dx),
            Bottom::Flat(z) => p.z > z + 1e-9 * dx,
        }
    }
}

/// The highest water surface at t = 0 (m): the still-water level plus a solitary wave's height
/// (None without `[still_water]`).
pub fn highest_surface(case: &Case) -> Option<f64> {
    let level = case.still_water.as_ref()?.level;
    Some(
        level
            + case
                .solitary_wave
                .as_ref()
                .map_or(0.0, |w| w.height.max(0.0)),
    )
}

/// Whether a point lies in (or on) one of the case's `[[obstacle]]` boxes: those sites are the
/// obstacle's, neither bed walls nor still water.
pub fn in_obstacle(case: &Case) -> impl Fn(Vec3) -> bool {
    let boxes: Vec<(Vec3, Vec3)> = case
        .obstacle
        .iter()
        .map(|o| (vec3(&o.min), vec3(&o.max)))
        .collect();
    move |p| {
        boxes
            .iter()
            .any(|(lo, hi)| p.cmpge(*lo).all() && p.cmple(*hi).all())
    }
}

/// The solitary wave of a checked case: depth d = still-water level - bottom height at x0.
pub fn solitary_wave(case: &Case) -> Option<Solitary> {
    let w = case.solitary_wave.as_ref()?;
    let level = case.still_water.as_ref()?.level;
    let bottom = Bottom::of(case)?;
    Some(Solitary {
        h: w.height,
        d: level - bottom.height(w.x0),
        x0: w.x0,
        sign: w.direction.sign(),
        g: case.physics.gravity,
    })
}
