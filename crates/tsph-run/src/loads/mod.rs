//! Building loads a user acts on: the wall pressure averaged over patches of wall and over a
//! time window, and the time-filtered horizontal force (docs/post.md, "Building loads").
//!
//! **Patches.** The surface particles of a building are its wall particles within one spacing
//! of the wall surface, |x - x_w| < dx (`wall_point` x_w), whose surface point lies above the
//! ground under it (the land grid's, else the building's model.json `ground`: the buried foot of
//! a wall faces the terrain, not the water). They are grouped
//! into faces by orientation (roof: n_z >= 1/2; underside: n_z <= -1/2; walls: the azimuth of the
//! horizontal normal rounded to whole degrees) and by the offset x_w . n rounded to whole
//! spacings. A face smaller than one patch, or a wall narrower than L along it (the column of
//! sites at a re-entrant corner, whose normals point at the corner, a short wall between two
//! corners), joins the face of the same building and kind whose normal is closest (then the
//! nearest offset). Each face is cut into a grid of bins on its surface
//! coordinates (walls: the horizontal coordinate along the face and z; roofs: x and y), n =
//! max(1, floor(S / L)) bins of width S / n over its extent S on each axis, so that bins are at
//! least L wide (or the whole face); a bin holding less than half a patch (a corner of a roof of
//! an irregular footprint) joins the nearest patch (by centroid) of its face.
//!
//! Patch side: L = max(sqrt(A), 2 dx), A = `[loads] patch_area`: a patch is never smaller than
//! 4 dx^2 in 3D (2 dx of wall in 2D, where the "area" is per unit width), the smallest area over
//! which the SPH wall pressure is a mean over several particles.
//!
//! **Patch pressure** at a step: p_P = (1 / n_P) sum_{d in P, d wet} p_d over the n_P members
//! of patch P, wet = the wall particle has a fluid neighbour (as for the raw maximum); dry
//! members count 0. Every surface particle stands for the same wall area (dx^2 in 3D: a slab of
//! thickness dx of a lattice of spacing dx holds on average one site per dx^2 of its face), so
//! the area-weighted mean is the mean over members: the mean pressure on that piece of wall.
//!
//! **Time window** ([`WindowMeans`]): the filtered value at t is the mean over [t - T, t],
//! m(t) = (I(t) - I(t - T)) / T with the running integral I(t_k) = I(t_(k-1)) + v_k (t_k -
//! t_(k-1)) (each step's value held over the step that ends with it), kept at the samples of the
//! window and interpolated linearly at t - T: exact for that piecewise-constant signal. Windows
//! start once t - t0 >= T (t0 the first sample), so every instant of the run is inside some
//! full window; a run shorter than T reports the mean over the whole run [t0, t].
//!
//! **Per building** ([`BuildingLoads`]): the pressure force F of the fluid on its wall particles
//! and the largest pressure of a wet wall particle ([`tsph_core::probes::body_loads`]); kept:
//! the raw single-step maxima of |(F_x, F_y)| and of that pressure, the largest single-step patch
//! pressure, and the filtered maxima: max_t max_P of the window mean of p_P (with the patch's
//! centroid) and max_t of the window mean of |(F_x, F_y)|, with their times (the window's end).

mod building;
mod patches;
#[cfg(test)]
mod tests;
mod window;

pub use building::{building_of, BuildingLoads, Peak};
pub use patches::{patch_side, Patches};
pub use window::{Means, WindowMeans, WINDOW_SAMPLES};

use crate::case::Case;
use crate::validate::CaseError;
use rayon::prelude::*;
use tsph_core::neighbours::NeighbourList;
use tsph_core::particles::{Kind, Particles};

/// Wall particles with a fluid neighbour among the fluid rows with `rows(i)` (indexed like the
/// particles), among those with `counts(d)` true.
pub fn wet_walls(
    parts: &Particles,
    nl: &NeighbourList,
    counts: impl Fn(usize) -> bool + Sync,
    rows: impl Fn(usize) -> bool + Sync,
) -> Vec<bool> {
    let hit: Vec<u32> = (0..parts.len())
        .into_par_iter()
        .filter(|&i| parts.kind[i] == Kind::Fluid && rows(i))
        .flat_map_iter(|i| {
            nl.of(i)
                .iter()
                .copied()
                .filter(|&d| parts.kind[d as usize] == Kind::Wall && counts(d as usize))
        })
        .collect();
    let mut wet = vec![false; parts.len()];
    for d in hit {
        wet[d as usize] = true;
    }
    wet
}

/// Check the `[loads]` values: one message naming the key, the value and the fix.
pub fn check(c: &Case, file: &str) -> Result<(), CaseError> {
    let l = &c.loads;
    let keys = [
        (
            "loads.patch_area",
            l.patch_area,
            "an area (m^2)",
            "give the wall area to average the pressure over, e.g. 1.0 at field scale (patches \
             are never smaller than 4 dx^2 anyway)",
        ),
        (
            "loads.window",
            l.window,
            "a duration (s)",
            "give the time window of the filtered maxima, e.g. 0.1 at field scale (the raw \
             single-step maxima are written beside them)",
        ),
    ];
    for (field, v, what, fix) in keys {
        if !(v.is_finite() && v > 0.0) {
            return Err(CaseError {
                file: file.into(),
                field: field.into(),
                message: format!("must be {what} above 0, got {v}"),
                fix: Some(fix.into()),
            });
        }
    }
    Ok(())
}
