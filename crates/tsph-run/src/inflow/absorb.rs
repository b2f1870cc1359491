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
//! the face; 2D: one): where the colour of the water, c(x) = sum_j (m_j / rho0) W(x - x_j) over
//! the fluid and buffer particles (1 inside a full lattice), crosses 1/2 on a vertical line in
//! the middle of the strip inside the face (s = -L dx / 2, L dx the buffer's thickness; 3D: at
//! the column's centre), sampled every [`LINE_STEP`] dx from the buffer's row floor up and read
//! as a level gauge's `column` reading (tsph_core::probes: the first crossing above the first wet
//! sample, interpolated between samples; a dry line reads the floor; a drop above the water
//! does not count). The particles' mirror images in the row floor and in the ends of the face
//! count (the lattice continued below the water and beyond a side wall), so the kernel's support
//! is not cut there: a shallow inlet (2.7 spacings at the Monai valley's 0.05 m) and the columns
//! next to a side wall read like the others (the ends are taken as walls: an inlet over part of
//! a face with water beyond its ends reads its end columns high). The kernel smooths over its support in every
//! direction, so the level moves continuously with the particles and hardly with their
//! arrangement along the flow (a top-particle reading moves in steps of dx, and u with it in
//! steps of sqrt(g / h) dx: 0.43 m/s at h = 0.135 m, dx = 0.05 m). eta_m is that level minus the
//! datum, the mean over the face of the same reading at t = 0
//! ([`OpenBoundaries::read_datums`]): still water as the lattice holds it, so still water
//! gives u = 0. No smoothing in time: the update stays a function of the particles and t
//! (resume is exact). On N ranks each rank sums the colour of its owned particles and their
//! images, and the sums are added over the ranks (the colour is additive), so every rank reads
//! the same levels.
//!
//! The buffer of an absorbing column holds the rows below the measured level (the water outside
//! the face continues the water inside it, whose surface is eta_I + eta_R), not below eta_I; new
//! buffer particles start from rho0 g (level - z).

use super::series::LongWave;
use super::{OpenBoundaries, ResolvedInlet};
use tsph_core::particles::Particles;
use tsph_core::probes::{level_of_sums, line_points, LevelLine, LevelReading};
use tsph_core::ranks::Ranks;
use tsph_core::Vec3;

/// The sample step of the face's level lines, in spacings.
pub const LINE_STEP: f64 = 0.25;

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
    /// over the particles with `keep[i]` (on a rank of several: its owned ones; the colour sums
    /// are added over the ranks, so every rank reads the same levels, those of one rank up to
    /// the order of the additions). Collective.
    pub(super) fn face_levels(
        &self,
        inl: &ResolvedInlet,
        parts: &Particles,
        keep: &[bool],
        ranks: &Ranks,
    ) -> Vec<f64> {
        let lines = self.face_lines(inl);
        let local = self.face_sums(inl, &lines, parts, keep);
        let sums = ranks.sum_vec(&local);
        let mut at = 0;
        lines
            .iter()
            .map(|line| {
                let n = line_points(line).len();
                at += n;
                level_of_sums(line, self.rho0, &sums[at - n..at])
            })
            .collect()
    }

    /// The distance outside the face of the level lines: the middle of the strip inside it.
    fn s_line(&self) -> f64 {
        -0.5 * self.layers as f64 * self.dx
    }

    /// The vertical line of every lattice column of an inlet on which its level is read: in the
    /// middle of the buffer's strip (s = -L dx / 2), from the row floor to the top of the face.
    fn face_lines(&self, inl: &ResolvedInlet) -> Vec<LevelLine> {
        let (dx, a) = (self.dx, inl.side_axis());
        (0..self.columns(inl))
            .map(|c| {
                let mut bottom = inl.at_s(inl.lo, self.s_line());
                if self.three_d() {
                    bottom[a] = inl.lo[a] + (c as f64 + 0.5) * dx;
                }
                bottom.z = self.row_floor(inl);
                LevelLine {
                    bottom,
                    top: inl.hi.z,
                    dz: LINE_STEP * dx,
                    reading: LevelReading::Column,
                }
            })
            .collect()
    }

    /// sum_j m_j W at the points of every line of `lines` (column after column) over the
    /// particles with `keep[i]` and their mirror images.
    fn face_sums(
        &self,
        inl: &ResolvedInlet,
        lines: &[LevelLine],
        parts: &Particles,
        keep: &[bool],
    ) -> Vec<f64> {
        let (dx, n) = (self.dx, self.columns(inl));
        let kernel = self.kernel.expect("an inlet's boundaries carry the kernel");
        let r = kernel.support();
        let a = inl.side_axis();
        let floor = self.row_floor(inl);
        let s_line = self.s_line();
        let (side_lo, side_hi) = (inl.lo[a], inl.lo[a] + n as f64 * dx);
        // The water within the kernel's reach of each column's line, with its mirror images
        // in the floor and (3D) in the ends of the face: (position, mass).
        let mut near: Vec<Vec<(Vec3, f64)>> = vec![Vec::new(); n];
        for (i, (&x, &kind)) in parts.pos.iter().zip(&parts.kind).enumerate() {
            if !keep[i] || !kind.moves() || (inl.s(x) - s_line).abs() >= r || x.z < inl.lo.z {
                continue;
            }
            let m = parts.mass[i];
            let mut images = vec![x];
            if x.z - floor < r {
                images.push(Vec3::new(x.x, x.y, 2.0 * floor - x.z));
            }
            if !self.three_d() {
                near[0].extend(images.into_iter().map(|y| (y, m)));
                continue;
            }
            for k in 0..images.len() {
                let y = images[k];
                // Only water over the face is mirrored (none lies beyond a wall).
                let inside = y[a] >= side_lo && y[a] <= side_hi;
                for (end, near_end) in [
                    (side_lo, inside && y[a] - side_lo < r),
                    (side_hi, inside && side_hi - y[a] < r),
                ] {
                    if near_end {
                        let mut z = y;
                        z[a] = 2.0 * end - y[a];
                        images.push(z);
                    }
                }
            }
            for y in images {
                let u = (y[a] - side_lo) / dx - 0.5;
                let lo = (u - r / dx).ceil().max(0.0);
                let hi = (u + r / dx).floor().min(n as f64 - 1.0);
                let mut c = lo;
                while c <= hi {
                    near[c as usize].push((y, m));
                    c += 1.0;
                }
            }
        }
        // sum_j m_j W at each point: rho0 times the colour of the water (buffer included;
        // summed here, not by probes::colour_sums, which takes the fluid particles from the
        // cell grid and would miss the buffer and the images).
        near.iter()
            .zip(lines)
            .flat_map(|(water, line)| {
                line_points(line).into_iter().map(move |x| {
                    water
                        .iter()
                        .map(|&(y, m)| {
                            let d = (y - x).length();
                            if d < r {
                                m * kernel.w(d)
                            } else {
                                0.0
                            }
                        })
                        .sum::<f64>()
                })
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
            let levels = self.face_levels(&self.inlets[k], parts, &keep, &Ranks::One);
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
    use crate::build::{particle_mass, solver_params};
    use crate::validate::parse_case;

    const DX: f64 = 0.01;

    /// A 3D tank 0.3 x 0.1 m with an absorbing inlet on x_min (10 columns along y), and the
    /// particle mass of its lattice.
    fn open() -> (OpenBoundaries, f64) {
        let text = format!(
            "name = \"t\"\ndimension = 3\nspacing = {DX}\nend_time = 0.1\noutput_interval = 0.1\n\
             [tank]\nmin = [0.0, 0.0, 0.0]\nmax = [0.3, 0.1, 0.25]\n\
             walls = [\"z_min\", \"x_max\", \"y_min\", \"y_max\"]\n\
             [still_water]\nlevel = 0.1\n\
             [[inlet]]\nname = \"a\"\nface = \"x_min\"\neta = 0.1\n\
             velocity = \"long_wave\"\nabsorbing = true\n"
        );
        let case = parse_case(&text, "t.toml").unwrap();
        let params = solver_params(&case);
        let mass = particle_mass(&params);
        (
            OpenBoundaries::new(&case, &params, mass, 0.0).unwrap(),
            mass,
        )
    }

    /// A lattice of `rows` rows over 0 < y < 0.1 from x = 0 to 0.1, shifted by sx along x.
    fn lattice(rows: usize, sx: f64, mass: f64) -> Particles {
        let mut p = Particles::default();
        for k in 0..rows {
            for j in 0..10 {
                for i in 0..10 {
                    let x = Vec3::new(i as f64 + 0.5 + sx, j as f64 + 0.5, k as f64 + 0.5);
                    p.push_fluid(x * DX, Vec3::ZERO, 1000.0, mass);
                }
            }
        }
        p
    }

    fn levels(ob: &OpenBoundaries, p: &Particles) -> Vec<f64> {
        ob.face_levels(&ob.inlets[0], p, &vec![true; p.len()], &Ranks::One)
    }

    /// Where the moving particle of the test is at step k (in spacings).
    fn x_end(k: usize) -> f64 {
        1.0 + 0.02 * k as f64
    }

    fn spread(l: &[f64]) -> f64 {
        l.iter().fold(f64::MIN, |a, &b| a.max(b)) - l.iter().fold(f64::MAX, |a, &b| a.min(b))
    }

    #[test]
    fn the_face_level_follows_the_rows_and_moves_continuously() {
        let (ob, mass) = open();
        // Seven rows stand for 0.07 m; the colour's crossing of 1/2 lies within a fifth of a
        // spacing of it in every column, the side columns too (the mirror images).
        let seven = levels(&ob, &lattice(7, 0.0, mass));
        assert!(
            seven.iter().all(|&l| (l - 0.07).abs() < 0.2 * DX),
            "{seven:?}"
        );
        assert!(spread(&seven) < 1e-9, "{seven:?}");
        // A row more reads a spacing more (the absorber's eta_m is this difference).
        let eight = levels(&ob, &lattice(8, 0.0, mass));
        for (a, b) in eight.iter().zip(&seven) {
            assert!((a - b - DX).abs() < 0.05 * DX, "{a} - {b}");
        }
        // The water moved along the flow by a fraction of a spacing reads the same level
        // (a volume under a window across the strip moved by up to 0.6 dx there).
        for sx in [0.2, -0.3] {
            let l = levels(&ob, &lattice(7, sx, mass));
            for (a, b) in l.iter().zip(&seven) {
                assert!((a - b).abs() < 0.02 * DX, "sx {sx}: {a} against {b}");
            }
        }
        // A particle on the water moving in from the line to beyond its reach, and from one
        // column to the next: every step of 0.02 dx changes the level by less than 0.05 dx,
        // and by some 0.1-0.5 dx in all (reading the top particle of the strip, it jumps by
        // 0.8 dx as the particle leaves the strip).
        let reach = ob.kernel.unwrap().support() / DX + 0.5 * ob.layers as f64;
        let (mut prev, mut biggest, mut total) = (None::<Vec<f64>>, 0.0f64, 0.0f64);
        for k in 0..=170 {
            let mut p = lattice(7, 0.0, mass);
            let x = x_end(k);
            let y = 6.5 - 0.02 * k as f64;
            p.push_fluid(Vec3::new(x, y, 7.3) * DX, Vec3::ZERO, 1000.0, mass);
            let now = levels(&ob, &p);
            if let Some(b) = &prev {
                let jump = now
                    .iter()
                    .zip(b)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                biggest = biggest.max(jump);
            }
            total = total.max(spread(&[now[6], seven[6]]));
            prev = Some(now);
        }
        assert!(
            x_end(170) > reach,
            "the particle ends beyond the line's reach"
        );
        assert!(biggest < 0.05 * DX, "largest step {biggest}");
        assert!(
            total > 0.1 * DX && total < 0.5 * DX,
            "largest change {total}"
        );
        // A drop well above the water does not count.
        let mut p = lattice(7, 0.0, mass);
        p.push_fluid(Vec3::new(1.5, 4.5, 13.5) * DX, Vec3::ZERO, 1000.0, mass);
        let l = levels(&ob, &p);
        for (a, b) in l.iter().zip(&seven) {
            assert!((a - b).abs() < 1e-12, "{a} against {b}");
        }
    }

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
