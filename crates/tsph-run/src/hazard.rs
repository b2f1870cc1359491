//! Hazard products updated after every step (GeoClaw `fgmax` style), not only at snapshots.
//!
//! **Land grid.** `prepare` writes `model/land_grid.json` (`origin` = lower-left corner of cell
//! (0, 0) in model coordinates (m), `cell_size` (m), `nx`, `ny`) and `model/ground.npy`
//! ((ny, nx) float64 ground elevation z in model coordinates, row j from the south, NaN outside
//! the data). The cells are the pixels of `model/terrain.tif` (pixel centres = DEM nodes).
//!
//! **Per step, per cell** (cell centre c = origin + ((i + 1/2) s, (j + 1/2) s)):
//! a fluid particle at (x, y) stands for the lattice column of plan area dx x dx around it; a cell
//! takes the particles whose column covers its centre, x - dx/2 <= c_x < x + dx/2 (same in y), so
//! with s = dx every cell is sampled by exactly one lattice column, with s < dx a particle covers
//! several cells. Then
//!
//! * the standing water column: those particles sorted by z, from the lowest upwards as long
//!   as each is at most [`COLUMN_GAP_DX`] spacings above the one below, or above the ground if
//!   that is higher (so particles below the ground do not start a chain the column then breaks
//!   from); water separated from it by a wider gap (spray, a jet, a splash over a dry cell)
//!   does not count. (Unlike the level probes' `column` reading, which takes the first water
//!   met at any height, water more than the gap above a dry ground is not a column here.) A
//!   column whose top particle is not above the ground (eta <= ground) is no column either,
//! * surface eta = z of the column's top particle + dx/2 (the free surface is half a spacing
//!   above the top particle, as for the hydrostatic start),
//! * depth h = max(eta - ground, 0),
//! * speed U = max |u| of the column's particles (the largest speed in the column, not
//!   depth-averaged: an upper bound of the depth-averaged speed, on the safe side for hazard
//!   maps),
//! * momentum flux M = h U^2 (m^3/s^2), from the same step's h and U.
//!
//! Kept over the run: `max_depth`, `max_speed`, `max_momentum_flux` (0 where never wet, NaN
//! outside the data) and `arrival_time`, the first time with h > `arrival_threshold` (NaN: never).
//! The (cell, z, |u|) entries of all particles are sorted (a total order on the values), so the
//! result is exact and independent of the thread count.
//!
//! **Per building** (model bodies of kind "building"): the pressure force of the fluid on its wall
//! particles (the pairwise form of [`tsph_core::probes::body_force`], all bodies in one pass,
//! [`tsph_core::probes::body_loads`]) and the largest pressure of its wet wall particles (walls
//! with a fluid neighbour); kept: the largest horizontal force |(F_x, F_y)| and the largest wall
//! pressure, with their times (NaN until the building is first wet).
//!
//! Written atomically to `DIR/hazard/` at every snapshot and at the end: `max_depth.npy`,
//! `max_speed.npy`, `max_momentum_flux.npy`, `arrival_time.npy` ((ny, nx) float64) and
//! `buildings.csv`.

use crate::case::Case;
use crate::validate::CaseError;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use tsph_core::kernel::Kernel;
use tsph_core::neighbours::NeighbourList;
use tsph_core::particles::{Kind, Particles};
use tsph_core::probes::body_loads;

/// The land grid of a prepared model (`model/land_grid.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LandGrid {
    /// Lower-left corner of cell (0, 0), model coordinates (m).
    pub origin: [f64; 2],
    /// Cell edge (m).
    pub cell_size: f64,
    pub nx: usize,
    pub ny: usize,
}

/// Maxima on the land grid, row-major (ny, nx), row j from the south.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HazardGrid {
    pub grid: LandGrid,
    /// Ground elevation (m, model coordinates), NaN outside the data.
    pub ground: Vec<f64>,
    /// Particle spacing dx (m): the plan size of a particle's column.
    pub dx: f64,
    /// Depth above which a cell counts as reached (m).
    pub threshold: f64,
    pub max_depth: Vec<f64>,
    pub max_speed: Vec<f64>,
    pub max_momentum_flux: Vec<f64>,
    pub arrival_time: Vec<f64>,
}

/// The widest vertical gap (in particle spacings dx) within the standing water column of a cell,
/// and between the ground and its lowest particle. Quasi-regular SPH particles are about one
/// spacing apart in a column of plan dx x dx; 4 dx is 1.5 kernel supports at h/dx = 1.3, so
/// water across such a gap has no SPH interaction with the column.
pub const COLUMN_GAP_DX: f64 = 4.0;

/// Order-preserving map f64 -> u64 (a < b <=> key(a) < key(b) for non-NaN values); 0 is below
/// every key of a real value and serves as "empty".
fn key(f: f64) -> u64 {
    let b = f.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b | (1 << 63)
    }
}

fn unkey(k: u64) -> f64 {
    if k >> 63 == 1 {
        f64::from_bits(k & !(1 << 63))
    } else {
        f64::from_bits(!k)
    }
}

impl HazardGrid {
    pub fn new(grid: LandGrid, ground: Vec<f64>, dx: f64, threshold: f64) -> HazardGrid {
        let n = grid.nx * grid.ny;
        assert_eq!(ground.len(), n);
        // Cells are indexed by u32 in the per-step sort (`bin`).
        assert!(
            n <= u32::MAX as usize,
            "land grid of {n} cells: at most 2^32"
        );
        let zero_or_nan = |g: &f64| if g.is_nan() { f64::NAN } else { 0.0 };
        HazardGrid {
            max_depth: ground.iter().map(zero_or_nan).collect(),
            max_speed: ground.iter().map(zero_or_nan).collect(),
            max_momentum_flux: ground.iter().map(zero_or_nan).collect(),
            arrival_time: vec![f64::NAN; n],
            grid,
            ground,
            dx,
            threshold,
        }
    }

    /// Cell index range [a, b) along one axis whose centres c satisfy x - dx/2 <= c < x + dx/2.
    fn range(&self, x: f64, o: f64, n: usize) -> std::ops::Range<usize> {
        let s = self.grid.cell_size;
        let e = 1e-9;
        let a = ((x - 0.5 * self.dx - o) / s - 0.5 - e).ceil().max(0.0);
        let b = ((x + 0.5 * self.dx - o) / s - 0.5 - e)
            .ceil()
            .clamp(0.0, n as f64);
        (a as usize).min(n)..b as usize
    }

    /// This step's (z of the top particle of the standing column, largest speed in it) per cell:
    /// `None` where no fluid particle covers the cell, the ground is NaN or no column stands on
    /// the ground (module comment).
    pub fn bin(&self, parts: &Particles) -> Vec<Option<(f64, f64)>> {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let [ox, oy] = self.grid.origin;
        // (cell, key(z), |u| bits) for every fluid particle and cell it covers; |u| >= 0, so
        // its bit pattern orders like the value and the sort is a total order.
        let mut entries: Vec<(u32, u64, u64)> = (0..parts.len())
            .into_par_iter()
            .filter(|&p| parts.kind[p] == Kind::Fluid)
            .flat_map_iter(|p| {
                let x = parts.pos[p];
                let (kz, ku) = (key(x.z), parts.vel[p].length().to_bits());
                let cols = self.range(x.x, ox, nx);
                self.range(x.y, oy, ny)
                    .flat_map(move |j| cols.clone().map(move |i| ((j * nx + i) as u32, kz, ku)))
            })
            .collect();
        entries.par_sort_unstable();
        let gap = COLUMN_GAP_DX * self.dx;
        let mut out = vec![None; nx * ny];
        for run in entries.chunk_by(|a, b| a.0 == b.0) {
            let c = run[0].0 as usize;
            let g = self.ground[c];
            if g.is_nan() {
                continue;
            }
            let (mut top, mut speed) = (None, 0.0f64);
            for &(_, kz, ku) in run {
                let z = unkey(kz);
                if z > top.map_or(g, |t: f64| t.max(g)) + gap {
                    break;
                }
                top = Some(z);
                speed = speed.max(f64::from_bits(ku));
            }
            out[c] = top.filter(|t| t + 0.5 * self.dx > g).map(|t| (t, speed));
        }
        out
    }

    /// Update the maxima with the state at time `t`.
    pub fn update(&mut self, parts: &Particles, t: f64) {
        let cells = self.bin(parts);
        let half = 0.5 * self.dx;
        let thr = self.threshold;
        let ground = &self.ground;
        (
            &mut self.max_depth,
            &mut self.max_speed,
            &mut self.max_momentum_flux,
            &mut self.arrival_time,
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(c, (md, ms, mf, at))| {
                let (Some((z, u)), g) = (cells[c], ground[c]) else {
                    return;
                };
                if g.is_nan() {
                    return;
                }
                let h = (z + half - g).max(0.0);
                *md = md.max(h);
                *ms = ms.max(u);
                *mf = mf.max(h * u * u);
                if h > thr && at.is_nan() {
                    *at = t;
                }
            });
    }

    /// Write the four grids as .npy files into `dir` (atomically each).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let shape = [self.grid.ny, self.grid.nx];
        for (name, v) in [
            ("max_depth", &self.max_depth),
            ("max_speed", &self.max_speed),
            ("max_momentum_flux", &self.max_momentum_flux),
            ("arrival_time", &self.arrival_time),
        ] {
            tsph_io::write_atomic(&dir.join(format!("{name}.npy")), &npy_f64(v, &shape))?;
        }
        Ok(())
    }
}

/// A NumPy .npy (format 1.0) image of a C-order little-endian float64 array.
pub fn npy_f64(v: &[f64], shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|s| s.to_string()).collect();
    let tuple = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {tuple}, }}");
    // magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * v.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}

/// Per-building maxima of the wall pressure and the horizontal pressure force.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BuildingLoads {
    /// Solver body ids and model.json names.
    pub body: Vec<i32>,
    pub name: Vec<String>,
    /// Largest pressure of a wet wall particle (Pa) and its time (s); NaN until wet.
    pub max_pressure: Vec<f64>,
    pub t_max_pressure: Vec<f64>,
    /// Largest |(F_x, F_y)| of the pressure force (N) and its time (s); NaN until wet.
    pub max_force: Vec<f64>,
    pub t_max_force: Vec<f64>,
    /// `slot[body id]` = index into the lists above (-1: not a building).
    pub slot: Vec<i32>,
}

impl BuildingLoads {
    pub fn new(body: Vec<i32>, name: Vec<String>) -> BuildingLoads {
        let n = body.len();
        let top = body.iter().copied().max().unwrap_or(-1);
        let mut slot = vec![-1; (top + 1).max(0) as usize];
        for (k, &b) in body.iter().enumerate() {
            slot[b as usize] = k as i32;
        }
        BuildingLoads {
            body,
            name,
            max_pressure: vec![f64::NAN; n],
            t_max_pressure: vec![f64::NAN; n],
            max_force: vec![f64::NAN; n],
            t_max_force: vec![f64::NAN; n],
            slot,
        }
    }

    pub fn update(&mut self, parts: &Particles, nl: &NeighbourList, kernel: &Kernel, t: f64) {
        let loads = body_loads(parts, nl, kernel, &self.slot, self.body.len());
        for (k, l) in loads.iter().enumerate() {
            let Some(pmax) = l.max_wall_pressure else {
                continue;
            };
            let fh = (l.force.x * l.force.x + l.force.y * l.force.y).sqrt();
            if self.max_force[k].is_nan() || fh > self.max_force[k] {
                self.max_force[k] = fh;
                self.t_max_force[k] = t;
            }
            if self.max_pressure[k].is_nan() || pmax > self.max_pressure[k] {
                self.max_pressure[k] = pmax;
                self.t_max_pressure[k] = t;
            }
        }
    }

    pub fn csv(&self) -> String {
        let mut s = String::from(
            "body,name,max_pressure_pa,t_max_pressure_s,max_horizontal_force_n,t_max_force_s\n",
        );
        for k in 0..self.body.len() {
            s.push_str(&format!(
                "{},{},{},{},{},{}\n",
                self.body[k],
                self.name[k],
                self.max_pressure[k],
                self.t_max_pressure[k],
                self.max_force[k],
                self.t_max_force[k]
            ));
        }
        s
    }
}

/// Everything the run keeps for the hazard products (part of the checkpoint).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Hazard {
    pub grid: Option<HazardGrid>,
    pub buildings: BuildingLoads,
}

impl Hazard {
    /// The hazard state of a case with a `[model]`: the land grid when the model has
    /// `model/land_grid.json` (older models without it get building loads only). None without a
    /// model.
    pub fn for_case(case: &Case) -> Result<Option<Hazard>, CaseError> {
        let Some(m) = &case.model else {
            return Ok(None);
        };
        let dir = crate::model::resolve_dir(m, &case.name).join("model");
        let info_path = dir.join("model.json");
        let info: crate::model::ModelInfo = std::fs::read_to_string(&info_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or_else(|| CaseError {
                file: info_path.display().to_string(),
                field: String::new(),
                message: "cannot read the model description".into(),
                fix: None,
            })?;
        let offset = crate::build::model_body_offset(case);
        let (mut body, mut name) = (Vec::new(), Vec::new());
        for (k, b) in info.bodies.iter().enumerate() {
            if b.kind == "building" {
                body.push(offset + k as i32);
                name.push(b.name.clone());
            }
        }
        let grid = load_land_grid(&dir)?.map(|(g, ground)| {
            HazardGrid::new(g, ground, case.spacing, case.hazard.arrival_threshold)
        });
        Ok(Some(Hazard {
            grid,
            buildings: BuildingLoads::new(body, name),
        }))
    }

    pub fn update(&mut self, parts: &Particles, nl: &NeighbourList, kernel: &Kernel, t: f64) {
        if let Some(g) = self.grid.as_mut() {
            g.update(parts, t);
        }
        self.buildings.update(parts, nl, kernel, t);
    }

    /// Write `dir/hazard/*` atomically.
    pub fn write(&self, run_dir: &Path) -> std::io::Result<()> {
        let dir = run_dir.join("hazard");
        if let Some(g) = &self.grid {
            g.write(&dir)?;
        }
        tsph_io::write_atomic(&dir.join("buildings.csv"), self.buildings.csv().as_bytes())
    }
}

fn land_err(path: &Path, message: String) -> CaseError {
    CaseError {
        file: path.display().to_string(),
        field: String::new(),
        message,
        fix: Some(
            "run `tsunamisph prepare` again (it writes land_grid.json and ground.npy)".into(),
        ),
    }
}

/// Read `model/land_grid.json` and `model/ground.npy` (None when the model has no land grid).
pub fn load_land_grid(model_dir: &Path) -> Result<Option<(LandGrid, Vec<f64>)>, CaseError> {
    let path = model_dir.join("land_grid.json");
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).map_err(|e| land_err(&path, e.to_string()))?;
    let g: LandGrid = serde_json::from_str(&text)
        .map_err(|e| land_err(&path, format!("not a valid land grid: {e}")))?;
    if g.cell_size.is_nan() || g.cell_size <= 0.0 || g.nx == 0 || g.ny == 0 {
        return Err(land_err(
            &path,
            "cell_size, nx and ny must be positive".into(),
        ));
    }
    let gpath = model_dir.join("ground.npy");
    let file = std::fs::File::open(&gpath).map_err(|e| land_err(&gpath, e.to_string()))?;
    let npy = npyz::NpyFile::new(std::io::BufReader::new(file))
        .map_err(|e| land_err(&gpath, format!("not a readable .npy file: {e}")))?;
    if npy.shape() != [g.ny as u64, g.nx as u64] {
        return Err(land_err(
            &gpath,
            format!(
                "has shape {:?}, expected (ny, nx) = ({}, {})",
                npy.shape(),
                g.ny,
                g.nx
            ),
        ));
    }
    let ground: Vec<f64> = npy
        .into_vec()
        .map_err(|e| land_err(&gpath, format!("cannot be read as float64: {e}")))?;
    Ok(Some((g, ground)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tsph_core::Vec3;

    fn grid(nx: usize, ny: usize, cell: f64) -> LandGrid {
        LandGrid {
            origin: [0.0, 0.0],
            cell_size: cell,
            nx,
            ny,
        }
    }

    #[test]
    fn key_orders_like_floats() {
        let v = [-1e9, -2.5, -0.0, 0.0, 1e-300, 3.0, f64::INFINITY];
        for w in v.windows(2) {
            assert!(key(w[0]) <= key(w[1]));
            assert!(key(w[0]) > 0);
        }
        for x in v {
            assert_eq!(unkey(key(x)), x);
        }
        assert!(key(f64::NEG_INFINITY) > 0);
    }

    #[test]
    fn binning_on_a_tiny_grid() {
        // 3 x 2 cells of 1 m, ground 0 except cell (2, 1) at 5 m; dx = 1 m.
        let mut ground = vec![0.0; 6];
        ground[5] = 5.0;
        ground[3] = f64::NAN;
        let mut h = HazardGrid::new(grid(3, 2, 1.0), ground, 1.0, 0.1);
        let mut parts = Particles::default();
        // Column over cell (0, 0): particles at z = 0.5 and 1.5, speeds 1 and 2.
        parts.push_fluid(
            Vec3::new(0.5, 0.5, 0.5),
            Vec3::new(1.0, 0.0, 0.0),
            1000.0,
            1.0,
        );
        parts.push_fluid(
            Vec3::new(0.5, 0.5, 1.5),
            Vec3::new(0.0, 2.0, 0.0),
            1000.0,
            1.0,
        );
        // Cell (1, 0): one particle at z = 0.5, speed 3; cell (2, 1): below its ground.
        parts.push_fluid(
            Vec3::new(1.5, 0.5, 0.5),
            Vec3::new(0.0, 0.0, 3.0),
            1000.0,
            1.0,
        );
        parts.push_fluid(Vec3::new(2.5, 1.5, 1.0), Vec3::ZERO, 1000.0, 1.0);
        // A particle over the no-data cell (0, 1) and a wall particle (ignored).
        parts.push_fluid(Vec3::new(0.5, 1.5, 0.5), Vec3::ZERO, 1000.0, 1.0);
        parts.push_wall(
            Vec3::new(1.5, 1.5, 9.0),
            Vec3::ZERO,
            Vec3::Z,
            1,
            1000.0,
            1.0,
        );
        h.update(&parts, 0.25);
        assert_eq!(h.max_depth[0], 2.0); // 1.5 + 0.5
        assert_eq!(h.max_speed[0], 2.0);
        assert_eq!(h.max_momentum_flux[0], 8.0);
        assert_eq!(h.max_depth[1], 1.0);
        assert_eq!(h.max_momentum_flux[1], 9.0);
        assert_eq!(h.max_depth[2], 0.0); // never wet
        assert!(h.arrival_time[2].is_nan());
        assert!(h.max_depth[3].is_nan()); // outside the data
        assert_eq!(h.max_depth[4], 0.0); // the wall particle does not count
        assert_eq!(h.max_depth[5], 0.0); // water below the ground: depth 0
        assert!(h.arrival_time[5].is_nan());
        assert_eq!(h.arrival_time[0], 0.25);
        // A later, shallower state keeps the maxima and the first arrival.
        parts.pos[1].z = -10.0;
        h.update(&parts, 0.5);
        assert_eq!(h.max_depth[0], 2.0);
        assert_eq!(h.arrival_time[0], 0.25);
    }

    #[test]
    fn water_above_a_gap_does_not_count() {
        // 1 x 1 cells of 1 m, dx = 1 m, ground 0. Cell 0: a column at z = 0.5 .. 3.5 and a
        // fast jet 5 dx above its top (z = 8.5); cell 1: a particle 3.5 dx above the column
        // top (within the gap: counts); cell 2: dry ground with spray at z = 6.
        let mut h = HazardGrid::new(grid(3, 1, 1.0), vec![0.0; 3], 1.0, 0.1);
        let mut parts = Particles::default();
        let fluid = |parts: &mut Particles, x: f64, z: f64, u: f64| {
            parts.push_fluid(Vec3::new(x, 0.5, z), Vec3::new(u, 0.0, 0.0), 1000.0, 1.0);
        };
        for k in 0..4 {
            fluid(&mut parts, 0.5, 0.5 + k as f64, 1.0);
            fluid(&mut parts, 1.5, 0.5 + k as f64, 1.0);
        }
        fluid(&mut parts, 0.5, 8.5, 9.0);
        fluid(&mut parts, 1.5, 7.0, 2.0);
        fluid(&mut parts, 2.5, 6.0, 5.0);
        h.update(&parts, 1.0);
        assert_eq!((h.max_depth[0], h.max_speed[0]), (4.0, 1.0));
        assert_eq!((h.max_depth[1], h.max_speed[1]), (7.5, 2.0));
        assert_eq!((h.max_depth[2], h.max_speed[2]), (0.0, 0.0));
        assert!(h.arrival_time[2].is_nan());
    }

    #[test]
    fn particles_below_the_ground_neither_break_nor_make_a_column() {
        // Cell 0: ground 0, a leaked particle 5 dx below it and a column at z = 0.5 .. 3.5
        // (the column counts); cell 1: ground 10, a column at z = 0.5 .. 3.5 under it (dry:
        // no depth, no speed).
        let mut ground = vec![0.0; 2];
        ground[1] = 10.0;
        let mut h = HazardGrid::new(grid(2, 1, 1.0), ground, 1.0, 0.1);
        let mut parts = Particles::default();
        parts.push_fluid(
            Vec3::new(0.5, 0.5, -5.0),
            Vec3::new(0.1, 0.0, 0.0),
            1000.0,
            1.0,
        );
        for k in 0..4 {
            for x in [0.5, 1.5] {
                let z = 0.5 + k as f64;
                parts.push_fluid(Vec3::new(x, 0.5, z), Vec3::new(1.0, 0.0, 0.0), 1000.0, 1.0);
            }
        }
        h.update(&parts, 1.0);
        assert_eq!((h.max_depth[0], h.max_speed[0]), (4.0, 1.0));
        assert_eq!((h.max_depth[1], h.max_speed[1]), (0.0, 0.0));
    }

    #[test]
    fn a_particle_covers_several_small_cells() {
        // Cells of 0.5 m, dx = 1 m: the particle at (0.5, 0.5) covers the 2 x 2 cells of its
        // column [0, 1) x [0, 1), not the cells beyond.
        let mut h = HazardGrid::new(grid(4, 4, 0.5), vec![0.0; 16], 1.0, 0.1);
        let mut parts = Particles::default();
        parts.push_fluid(Vec3::new(0.5, 0.5, 0.5), Vec3::ZERO, 1000.0, 1.0);
        h.update(&parts, 1.0);
        let wet: Vec<usize> = (0..16).filter(|&c| h.max_depth[c] > 0.0).collect();
        assert_eq!(wet, vec![0, 1, 4, 5]);
    }

    #[test]
    fn npy_header_is_aligned() {
        let b = npy_f64(&[1.0, 2.0], &[1, 2]);
        let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        assert_eq!(b.len(), 10 + hl + 16);
    }
}
