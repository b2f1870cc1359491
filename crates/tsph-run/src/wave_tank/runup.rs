//! The maximum run-up on the bed: the highest point of the bed profile that water touched,
//! as an elevation above the still-water level, over the whole run (summary.json `max_runup`,
//! `max_runup_at`; cases with a `[bed]` and `[still_water]`).
//!
//! After every step (and at t = 0) each fluid particle that is on the bed and part of the water
//! marks the bed as wet at its foot, the nearest point of the profile:
//! - on the bed: closer than one spacing to the profile (the first water layer is within a
//!   spacing of it);
//! - part of the water: at least [`MIN_NEIGHBOURS`] other fluid particles within its kernel
//!   support, so a single drop or a pair of spray particles landing ahead of the front does not
//!   count; a film one particle thick does.
//!
//! The run-up is the largest z_foot - level. Still water on a gentle slope reads about half a
//! spacing below the still shoreline: the top water row sits half a spacing below the level and
//! its last site at the shore is just above the bed (the wedge of water thinner than half a
//! spacing at the shore holds no lattice site; on a 1:20 beach it is 10 spacings long).

use super::{bed::Profile, Bottom};
use crate::case::Case;
use serde::{Deserialize, Serialize};
use tsph_core::neighbours::NeighbourList;
use tsph_core::particles::{Kind, Particles};
use tsph_core::ranks::Ranks;
use tsph_core::Vec3;

/// Fluid neighbours a particle needs to count as water on the bed.
pub const MIN_NEIGHBOURS: usize = 2;

/// The highest wet bed point so far: its elevation above still water (m) and the point (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunupMax {
    pub height: f64,
    pub at: Vec3,
}

/// What the run-up is measured against: the bed and the still-water level.
#[derive(Clone, Debug)]
pub struct RunupGauge {
    profile: Profile,
    level: f64,
    dx: f64,
}

impl RunupGauge {
    /// The gauge of a checked case with a `[bed]` and `[still_water]`; None otherwise.
    pub fn for_case(case: &Case) -> Option<RunupGauge> {
        let level = case.still_water.as_ref()?.level;
        match Bottom::of(case)? {
            Bottom::Bed(profile) => Some(RunupGauge {
                profile,
                level,
                dx: case.spacing,
            }),
            Bottom::Flat(_) => None,
        }
    }

    /// Raise `max` to the highest wet bed point of this state (`fluid_nl`: the solver's fluid
    /// neighbour lists of `parts`, within the kernel support).
    pub fn update(&self, max: &mut Option<RunupMax>, parts: &Particles, fluid_nl: &NeighbourList) {
        self.update_on(max, parts, fluid_nl, &Ranks::One)
    }

    /// [`Self::update`] on the rank of `ranks` whose local set (owned particles and halo
    /// copies) is `parts`: each rank raises `max` over its owned particles (an owned
    /// particle's neighbour list holds all its neighbours), then every rank takes the highest
    /// of the ranks' points (the lowest rank's on a tie). Collective.
    pub fn update_on(
        &self,
        max: &mut Option<RunupMax>,
        parts: &Particles,
        fluid_nl: &NeighbourList,
        ranks: &Ranks,
    ) {
        let before = *max;
        self.raise(max, parts, fluid_nl, |i| ranks.owns(i));
        let Ranks::Many(d) = ranks else {
            return;
        };
        let comm = d.comm();
        let mine = max.map_or([f64::NAN; 4], |m| [m.height, m.at.x, m.at.y, m.at.z]);
        let all = comm.all_gather_f64(&mine, &vec![4; comm.size()]);
        *max = before;
        for v in all.chunks_exact(4) {
            if !v[0].is_nan() && max.is_none_or(|m| v[0] > m.height) {
                *max = Some(RunupMax {
                    height: v[0],
                    at: Vec3::new(v[1], v[2], v[3]),
                });
            }
        }
    }

    /// [`Self::update`] over the fluid particles with `rows(i)`.
    fn raise(
        &self,
        max: &mut Option<RunupMax>,
        parts: &Particles,
        fluid_nl: &NeighbourList,
        rows: impl Fn(usize) -> bool,
    ) {
        let dx = self.dx;
        for i in 0..parts.len() {
            let x = parts.pos[i];
            if parts.kind[i] != Kind::Fluid || !rows(i) {
                continue;
            }
            // The foot is within dx of the particle: it cannot beat the best unless z + dx does.
            if max.is_some_and(|m| x.z + dx - self.level <= m.height) {
                continue;
            }
            if x.z <= self.profile.height(x.x) {
                continue;
            }
            let Some(foot) = self.profile.nearest_within(x.x, x.z, dx) else {
                continue;
            };
            let height = foot.z - self.level;
            if foot.dist >= dx || max.is_some_and(|m| height <= m.height) {
                continue;
            }
            let neighbours = fluid_nl
                .of(i)
                .iter()
                .filter(|&&j| j as usize != i && parts.kind[j as usize] == Kind::Fluid)
                .count();
            if neighbours >= MIN_NEIGHBOURS {
                *max = Some(RunupMax {
                    height,
                    at: Vec3::new(foot.x, x.y, foot.z),
                });
            }
        }
    }
}
