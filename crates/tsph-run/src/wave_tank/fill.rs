//! The still water of `[still_water]`, with the solitary wave of `[solitary_wave]` on it, as
//! fluid sites of the case's lattice: every site of the tank whose centre is at or below the
//! surface s(x) = level + eta(x) (eta = 0 without a wave; as for a `[[fluid]]` box, the surface
//! is thus represented to the nearest spacing) and above the bottom (the bed cuts the lattice:
//! crate::wave_tank::bed).
//! Sites inside an `[[obstacle]]` box are the obstacle's. Pressure hydrostatic below the local
//! surface, p = rho0 g (s(x) - z); velocity 0, or the wave's (crate::wave_tank::solitary).

use super::{highest_surface, in_obstacle, solitary_wave, Bottom};
use crate::build::vec3;
use crate::case::Case;
use tsph_core::Vec3;

/// A water particle at t = 0: position (m), velocity (m/s), pressure (Pa).
#[derive(Clone, Copy, Debug)]
pub struct WaterSite {
    pub pos: Vec3,
    pub vel: Vec3,
    pub p: f64,
}

/// The box whose lattice sites are the candidates (m): the tank in x and y, from its bottom
/// up to the highest surface (level + H). None without still water, and with a `[model]` (its
/// `[still_water]` only gives the level).
pub fn candidate_box(case: &Case) -> Option<(Vec3, Vec3)> {
    if case.model.is_some() {
        return None;
    }
    let t = case.tank.as_ref()?;
    let top = highest_surface(case)?;
    let (mut lo, mut hi) = (vec3(&t.min), vec3(&t.max));
    if let Some(Bottom::Bed(b)) = Bottom::of(case) {
        lo.z = lo.z.min(b.z_range().0);
    }
    hi.z = top;
    Some((lo, hi))
}

/// The water among the lattice `sites` of [`candidate_box`] (empty without `[still_water]`).
pub fn water_sites(case: &Case, sites: &[Vec3]) -> Vec<WaterSite> {
    let (Some(sw), Some(bottom)) = (case.still_water.as_ref(), Bottom::of(case)) else {
        return Vec::new();
    };
    let dx = case.spacing;
    let rho_g = case.physics.rho0 * case.physics.gravity;
    let wave = solitary_wave(case);
    let in_obstacle = in_obstacle(case);
    sites
        .iter()
        .filter_map(|&p| {
            let surface = sw.level + wave.map_or(0.0, |w| w.eta(p.x));
            if p.z > surface + 1e-9 * dx || !bottom.is_water(p, dx) || in_obstacle(p) {
                return None;
            }
            let vel = wave.map_or(Vec3::ZERO, |w| w.velocity(p, bottom.height(p.x)));
            Some(WaterSite {
                pos: p,
                vel,
                p: rho_g * (surface - p.z).max(0.0),
            })
        })
        .collect()
}
