//! Active absorption at a long-wave inlet (`absorbing = true`; docs/boundaries.md, "Absorbing
//! inlet"): the inlet sends the incident wave in and lets a wave that comes back to its face
//! out.
//!
//! Shallow-water active absorption (Schäffer & Klopman 2000, "Review of multidirectional active
//! wave absorption methods", J. Waterway Port Coastal Ocean Eng. 126(2), 88-97; the form of
//! IHFOAM's shallow-water absorption, Higuera, Lara & Losada 2013, Coastal Eng. 71, 102-118):
//! the elevation at the face is the incident plus the reflected one, eta_m = eta_I + eta_R, and
//! each is a progressive long wave carrying its discharge, the incident one in and the reflected
//! one out: h u = c (eta_I - eta_R), c = sqrt(g h). Eliminating eta_R,
//!
//!   u = sqrt(g / h) (2 eta_I(t) - eta_m),
//!
//! h = level - floor, eta_I the incident elevation above the still level (the series' eta -
//! level; 0 after the last time of a hydrograph: pure absorption, u = -sqrt(g / h) eta_m), eta_m
//! the elevation measured at the face ([`OpenBoundaries::face_levels`] minus the datum).
//! Limits: linear (|eta| << h); shallow water: a wave of phase speed c_k = sqrt(g tanh(kh) / k)
//! is reflected with R = (c - c_k) / (c + c_k) (2.0 % at kh = 0.5, 6.8 % at kh = 1); normal
//! incidence: a wave at angle theta to the normal is reflected with R = (1 - cos theta) /
//! (1 + cos theta) (Schäffer & Klopman 2000).
//!
//! The measured level, per lattice column of the face (3D: the buffer's columns, dx wide along
//! the face; 2D: one): the fluid particles in the strip just inside the face, -L dx <= s < 0
//! (the buffer's thickness; buffer particles that crossed the face count, they are being
//! injected), sorted by z. Walking up from the inlet floor, the water of the column ends at the
//! first gap of more than [`GAP`] dx between consecutive particles (a drop above the water does
//! not count), and the level is its top particle's z + dx/2: a column of n lattice rows reads
//! floor + n dx, the level its rows stand for (the convention of the hydrostatic start of a
//! model's water); a dry column reads the floor. eta_m is that level minus the datum, the mean
//! over the face of the same reading at t = 0 ([`OpenBoundaries::read_datums`]): still water as
//! the lattice holds it, within dx/2 of `[still_water] level`, so still water gives u = 0. No
//! smoothing in time: the update stays a function of the particles and t (resume is exact).
//!
//! The buffer of an absorbing column holds the rows below the measured level (the water outside
//! the face continues the water inside it, whose surface is eta_I + eta_R), not below eta_I; new
//! buffer particles start from rho0 g (level - z).

use super::series::LongWave;
use super::{OpenBoundaries, ResolvedInlet};
use tsph_core::particles::{Kind, Particles};

/// Largest vertical gap between consecutive particles of a column's water, in spacings.
pub const GAP: f64 = 2.0;

/// The absorption rule of an inlet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Absorbing {
    /// The inlet's long-wave rule (still level, depth h, g).
    pub long_wave: LongWave,
    /// The face's level read at t = 0 (m, z): the datum of eta_m.
    pub datum: f64,
}

impl Absorbing {
    /// u = sqrt(g / h) (2 eta_i - eta_m) (m/s, into the domain), eta_i and eta_m elevations
    /// above still water (m).
    pub fn velocity(&self, eta_i: f64, eta_m: f64) -> f64 {
        (self.long_wave.g / self.long_wave.depth).sqrt() * (2.0 * eta_i - eta_m)
    }
}

impl OpenBoundaries {
    /// The level (m, z) at the face of every lattice column of an inlet (see the module doc),
    /// over the particles with `keep[i]`.
    pub(super) fn face_levels(
        &self,
        inl: &ResolvedInlet,
        parts: &Particles,
        keep: &[bool],
    ) -> Vec<f64> {
        let n = self.columns(inl);
        let l = self.layers as f64 * self.dx;
        let a = inl.side_axis();
        let mut zs: Vec<Vec<f64>> = vec![Vec::new(); n];
        for ((&x, &kind), &kept) in parts.pos.iter().zip(&parts.kind).zip(keep) {
            let s = inl.s(x);
            let inside = !self.three_d() || (x[a] >= inl.lo[a] && x[a] <= inl.hi[a]);
            if kept
                && matches!(kind, Kind::Fluid | Kind::Inflow)
                && (-l..0.0).contains(&s)
                && x.z >= inl.lo.z
                && inside
            {
                zs[self.column(inl, x)].push(x.z);
            }
        }
        zs.into_iter()
            .map(|mut z| {
                z.sort_by(f64::total_cmp);
                let mut top = None;
                let mut below = inl.lo.z;
                for zk in z {
                    if zk - below > GAP * self.dx {
                        break;
                    }
                    top = Some(zk);
                    below = zk;
                }
                top.map_or(inl.lo.z, |t| t + 0.5 * self.dx)
            })
            .collect()
    }

    /// Set every absorbing inlet's datum: the mean over its face of the level read on the
    /// particles at t = 0 (the model before its buffers are built).
    pub fn read_datums(&mut self, parts: &Particles) {
        let keep = vec![true; parts.len()];
        for k in 0..self.inlets.len() {
            if self.inlets[k].absorbing.is_none() {
                continue;
            }
            let levels = self.face_levels(&self.inlets[k], parts, &keep);
            let datum = levels.iter().sum::<f64>() / levels.len() as f64;
            if let Some(a) = self.inlets[k].absorbing.as_mut() {
                a.datum = datum;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_absorbing_velocity_lets_the_reflected_wave_out() {
        let a = Absorbing {
            long_wave: LongWave {
                level: 0.1,
                depth: 0.1,
                g: 9.81,
            },
            datum: 0.1,
        };
        let c_over_h = (9.81f64 / 0.1).sqrt();
        // Only the incident wave at the face (eta_m = eta_I): the long-wave velocity.
        assert!((a.velocity(0.02, 0.02) - 0.02 * c_over_h).abs() < 1e-12);
        // Pure absorption: an elevation at the face leaves at the long-wave velocity.
        assert!((a.velocity(0.0, 0.01) + 0.01 * c_over_h).abs() < 1e-12);
        // Incident 0.02 and reflected 0.01: eta_m = 0.03, h u = c (0.02 - 0.01).
        assert!((a.velocity(0.02, 0.03) - 0.01 * c_over_h).abs() < 1e-12);
    }
}
