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
//! * column depth h = max(eta - ground, 0),
//! * water depth h_w = min(h, n dx), n the number of particles in the column: the water the
//!   column holds per plan area (each particle is dx^3 of water over dx^2 of plan), the depth of
//!   a depth-averaged model, h = int alpha dz; the voids of a broken column (particles up to
//!   4 dx apart: a breaking front, a sheet thrown up a wall) are not water,
//! * speed U = max |u| of the column's particles (the largest speed in the column, not
//!   depth-averaged: an upper bound of the depth-averaged speed, on the safe side for hazard
//!   maps),
//! * flow speed u_f = |mean of the column's (u_x, u_y)|: the depth-averaged horizontal velocity
//!   (every particle is the same volume of water), the u of a depth-averaged model and of the
//!   design guides' h u^2,
//! * momentum flux M = h U^2 (raw, the single-step upper bound) and M_w = h_w u_f^2 (m^3/s^2),
//!   from the same step's values.
//!
//! Kept over the run (0 where never wet, NaN outside the data):
//!
//! * `max_depth` and `max_momentum_flux`, the inundation products: max over t of the mean of
//!   h_w (of M_w) over [t - T, t], T = `[loads] window` (the window of the building loads, exact
//!   as there: [`crate::loads::WindowMeans`]); a state that lasts less than T (a splash, a jet, a
//!   particle passing) counts with its duration over T only;
//! * `max_depth_raw` and `max_momentum_flux_raw`: the largest single-step h and M (the products
//!   before the filter; their splashes against walls reach several times the flow depth);
//! * `max_speed`: the largest single-step U;
//! * `arrival_time`, the first time with h_w > `arrival_threshold` (NaN: never; not filtered,
//!   so that the window does not delay it).
//!
//! The (cell, z, particle) entries of all particles are sorted (a total order), so the result is
//! exact and independent of the thread count.
//!
//! **Per building**: [`crate::loads`].
//!
//! Written atomically to `DIR/hazard/` at every snapshot and at the end: `max_depth.npy`,
//! `max_depth_raw.npy`, `max_speed.npy`, `max_momentum_flux.npy`, `max_momentum_flux_raw.npy`,
//! `arrival_time.npy` ((ny, nx) float64) and `buildings.csv`.

use crate::case::Case;
use crate::validate::CaseError;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use tsph_core::comm::Comm;
use tsph_core::kernel::Kernel;
use tsph_core::neighbours::NeighbourList;
use tsph_core::particles::{Kind, Particles};
use tsph_core::ranks::Ranks;

use crate::loads::WindowMeans;

pub use crate::loads::BuildingLoads;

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

impl LandGrid {
    /// Row-major index (row j from the south) of the cell holding (x, y); None off the grid.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<usize> {
        let s = self.cell_size;
        let i = ((x - self.origin[0]) / s).floor();
        let j = ((y - self.origin[1]) / s).floor();
        if i < 0.0 || j < 0.0 || i >= self.nx as f64 || j >= self.ny as f64 {
            return None;
        }
        Some(j as usize * self.nx + i as usize)
    }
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
    /// Filtered maxima (max over t of the window means of h_w and M_w).
    pub max_depth: Vec<f64>,
    pub max_momentum_flux: Vec<f64>,
    /// Single-step maxima of h, M and U.
    pub max_depth_raw: Vec<f64>,
    pub max_momentum_flux_raw: Vec<f64>,
    pub max_speed: Vec<f64>,
    pub arrival_time: Vec<f64>,
    /// Window means of h_w (cells 0..n) and M_w (n..2n).
    pub window: WindowMeans,
    /// Whether a full window has been seen (before, the means over the run so far are kept).
    pub full: bool,
}

/// One cell's standing column at a step ([`HazardGrid::bin`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Column {
    /// z of the column's top particle (m).
    pub top: f64,
    /// The largest particle speed in the column (m/s).
    pub speed: f64,
    /// The depth-averaged horizontal flow speed |mean of the particles' (u_x, u_y)| (m/s).
    pub flow_speed: f64,
    /// Particles in the column.
    pub count: u32,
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
    /// The grid's maxima, all 0 (NaN outside the data); `window` = T (s).
    pub fn new(
        grid: LandGrid,
        ground: Vec<f64>,
        dx: f64,
        threshold: f64,
        window: f64,
    ) -> HazardGrid {
        let n = grid.nx * grid.ny;
        assert_eq!(ground.len(), n);
        // Cells are indexed by u32 in the per-step sort (`bin`).
        assert!(
            n <= u32::MAX as usize,
            "land grid of {n} cells: at most 2^32"
        );
        let zero_or_nan = |g: &f64| if g.is_nan() { f64::NAN } else { 0.0 };
        let zeros: Vec<f64> = ground.iter().map(zero_or_nan).collect();
        HazardGrid {
            max_depth: zeros.clone(),
            max_momentum_flux: zeros.clone(),
            max_depth_raw: zeros.clone(),
            max_momentum_flux_raw: zeros.clone(),
            max_speed: zeros,
            arrival_time: vec![f64::NAN; n],
            window: WindowMeans::new(2 * n, window),
            full: false,
            grid,
            ground,
            dx,
            threshold,
        }
    }

    /// The ground elevation of the cell holding (x, y) (m); NaN outside the grid or the data.
    pub fn ground_at(&self, x: f64, y: f64) -> f64 {
        self.grid.cell_of(x, y).map_or(f64::NAN, |c| self.ground[c])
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

    /// This step's standing column per cell (module comment): `None` where no fluid particle
    /// covers the cell, the ground is NaN or no column stands on the ground.
    pub fn bin(&self, parts: &Particles) -> Vec<Option<Column>> {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let [ox, oy] = self.grid.origin;
        // (cell, key(z), key(x), key(y), particle) for every fluid particle and cell it
        // covers: a total order by the particles' positions (ties in z by x and y), so the
        // columns' sums do not depend on the order of the particles (thread count, ranks).
        let mut entries: Vec<(u32, u64, u64, u64, u32)> = (0..parts.len())
            .into_par_iter()
            .filter(|&p| parts.kind[p] == Kind::Fluid)
            .flat_map_iter(|p| {
                let x = parts.pos[p];
                let (kz, kx, ky) = (key(x.z), key(x.x), key(x.y));
                let cols = self.range(x.x, ox, nx);
                self.range(x.y, oy, ny).flat_map(move |j| {
                    cols.clone()
                        .map(move |i| ((j * nx + i) as u32, kz, kx, ky, p as u32))
                })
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
            let (mut top, mut speed, mut count) = (None, 0.0f64, 0u32);
            let mut sum = [0.0f64; 2];
            for &(_, kz, _, _, p) in run {
                let z = unkey(kz);
                if z > top.map_or(g, |t: f64| t.max(g)) + gap {
                    break;
                }
                let u = parts.vel[p as usize];
                top = Some(z);
                speed = speed.max(u.length());
                sum[0] += u.x;
                sum[1] += u.y;
                count += 1;
            }
            let mean = [sum[0] / count.max(1) as f64, sum[1] / count.max(1) as f64];
            let flow_speed = mean[0].hypot(mean[1]);
            out[c] = top.filter(|t| t + 0.5 * self.dx > g).map(|top| Column {
                top,
                speed,
                flow_speed,
                count,
            });
        }
        out
    }

    /// Update the maxima with the state at time `t`.
    pub fn update(&mut self, parts: &Particles, t: f64) {
        let n = self.ground.len();
        self.update_cells(parts, t, 0..n)
    }

    /// [`Self::update`] of the cells `own` only (a rank's block of the grid, [`cell_block`]):
    /// the other cells keep their values, whatever `parts` holds there.
    pub fn update_cells(&mut self, parts: &Particles, t: f64, own: std::ops::Range<usize>) {
        let cells = self.bin(parts);
        let n = cells.len();
        let (dx, thr) = (self.dx, self.threshold);
        let ground = &self.ground;
        // This step's (h_w, M_w) per cell, for the window; 0 where there is no column.
        let mut series = vec![0.0; 2 * n];
        let (hw, mw) = series.split_at_mut(n);
        (
            &mut self.max_depth_raw,
            &mut self.max_speed,
            &mut self.max_momentum_flux_raw,
            &mut self.arrival_time,
            hw,
            mw,
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(c, (md, ms, mf, at, hw, mw))| {
                let (Some(col), g) = (cells[c], ground[c]) else {
                    return;
                };
                if g.is_nan() || !own.contains(&c) {
                    return;
                }
                let h = (col.top + 0.5 * dx - g).max(0.0);
                let u2 = col.speed * col.speed;
                *md = md.max(h);
                *ms = ms.max(col.speed);
                *mf = mf.max(h * u2);
                *hw = h.min(col.count as f64 * dx);
                *mw = *hw * col.flow_speed * col.flow_speed;
                if *hw > thr && at.is_nan() {
                    *at = t;
                }
            });
        let Some(means) = self.window.push(t, &series) else {
            return;
        };
        // Before the first full window the means over the run so far are replaced, not kept.
        let replace = !means.full || !self.full;
        self.full |= means.full;
        let (mh, mm) = means.values.split_at(n);
        (&mut self.max_depth, &mut self.max_momentum_flux)
            .into_par_iter()
            .enumerate()
            .for_each(|(c, (md, mf))| {
                if md.is_nan() {
                    return;
                }
                *md = if replace { mh[c] } else { md.max(mh[c]) };
                *mf = if replace { mm[c] } else { mf.max(mm[c]) };
            });
    }

    /// The written grids, by file stem.
    fn products(&self) -> [(&'static str, &Vec<f64>); 6] {
        [
            ("max_depth", &self.max_depth),
            ("max_depth_raw", &self.max_depth_raw),
            ("max_speed", &self.max_speed),
            ("max_momentum_flux", &self.max_momentum_flux),
            ("max_momentum_flux_raw", &self.max_momentum_flux_raw),
            ("arrival_time", &self.arrival_time),
        ]
    }

    /// Write the grids as .npy files into `dir` (atomically each).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let shape = [self.grid.ny, self.grid.nx];
        for (name, v) in self.products() {
            tsph_io::write_atomic(&dir.join(format!("{name}.npy")), &npy_f64(v, &shape))?;
        }
        Ok(())
    }

    /// [`Self::write`] of the grids of a decomposed run (rank r holds the cells of its
    /// [`cell_block`]): every rank sends its block to rank 0, which writes. Collective.
    fn write_gathered(&self, dir: &Path, comm: &dyn Comm) -> std::io::Result<()> {
        let (n, size, rank) = (self.ground.len(), comm.size(), comm.rank());
        let own = cell_block(n, size, rank);
        let mut send = vec![Vec::new(); size];
        send[0] = self
            .products()
            .iter()
            .flat_map(|(_, v)| v[own.clone()].iter().copied())
            .collect();
        let got = comm.all_to_all_f64(&send);
        if rank != 0 {
            return Ok(());
        }
        let shape = [self.grid.ny, self.grid.nx];
        for (k, (name, _)) in self.products().iter().enumerate() {
            let mut v = Vec::with_capacity(n);
            for (r, block) in got.iter().enumerate() {
                let len = cell_block(n, size, r).len();
                v.extend_from_slice(&block[k * len..(k + 1) * len]);
            }
            tsph_io::write_atomic(&dir.join(format!("{name}.npy")), &npy_f64(&v, &shape))?;
        }
        Ok(())
    }

    /// The state of a decomposed run at time `t` (collective): each rank's owned fluid
    /// particles go to the ranks whose [`cell_block`] holds a cell they cover, and each rank
    /// updates its block from what it received, so every standing column is binned whole on
    /// one rank and the grids are those of one rank.
    fn update_decomposed(&mut self, parts: &Particles, t: f64, ranks: &Ranks, comm: &dyn Comm) {
        let (n, size) = (self.ground.len(), comm.size());
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let [ox, oy] = self.grid.origin;
        let mut send = vec![Vec::new(); size];
        for i in 0..parts.len() {
            if parts.kind[i] != Kind::Fluid || !ranks.owns(i) {
                continue;
            }
            let (x, u) = (parts.pos[i], parts.vel[i]);
            let (cols, rows) = (self.range(x.x, ox, nx), self.range(x.y, oy, ny));
            if cols.is_empty() || rows.is_empty() {
                continue;
            }
            let first = rows.start * nx + cols.start;
            let last = (rows.end - 1) * nx + cols.end - 1;
            let (a, b) = (cell_owner(n, size, first), cell_owner(n, size, last));
            for to in &mut send[a..=b] {
                to.extend_from_slice(&[x.x, x.y, x.z, u.x, u.y, u.z]);
            }
        }
        let got = comm.all_to_all_f64(&send);
        let mut columns = Particles::default();
        for v in got.iter().flat_map(|b| b.chunks_exact(6)) {
            columns.push_fluid(
                tsph_core::Vec3::new(v[0], v[1], v[2]),
                tsph_core::Vec3::new(v[3], v[4], v[5]),
                1.0,
                1.0,
            );
        }
        self.update_cells(&columns, t, cell_block(n, size, comm.rank()));
    }
}

/// The cells [r n / N, (r + 1) n / N) of the row-major land grid of n cells that rank r of N
/// bins in a decomposed run (contiguous rows: a particle's column covers one or two blocks).
pub fn cell_block(n: usize, n_ranks: usize, r: usize) -> std::ops::Range<usize> {
    let at = |r: usize| (r as u128 * n as u128 / n_ranks as u128) as usize;
    at(r)..at(r + 1)
}

/// The rank whose [`cell_block`] holds cell c.
fn cell_owner(n: usize, n_ranks: usize, c: usize) -> usize {
    let mut r = (c as u128 * n_ranks as u128 / n.max(1) as u128) as usize;
    r = r.min(n_ranks - 1);
    while r > 0 && cell_block(n, n_ranks, r).start > c {
        r -= 1;
    }
    while cell_block(n, n_ranks, r).end <= c && r + 1 < n_ranks {
        r += 1;
    }
    r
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

/// Everything the run keeps for the hazard products (part of the checkpoint).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Hazard {
    pub grid: Option<HazardGrid>,
    pub buildings: BuildingLoads,
}

impl Hazard {
    /// The hazard state of a case with a `[model]`: the land grid when the model has
    /// `model/land_grid.json` (a model without it gets building loads only), and the wall
    /// patches of the buildings from the initial particles `parts`. None without a model.
    pub fn for_case(case: &Case, parts: &Particles) -> Result<Option<Hazard>, CaseError> {
        let Some(m) = &case.model else {
            return Ok(None);
        };
        let Some(path) = m.path.as_deref() else {
            return Err(crate::validate::unprepared(&case.name));
        };
        let dir = crate::model::resolve_dir(path, &case.name).join("model");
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
        let (mut body, mut name, mut level) = (Vec::new(), Vec::new(), Vec::new());
        for (k, b) in info.bodies.iter().enumerate() {
            if b.kind == "building" {
                body.push(offset + k as i32);
                name.push(b.name.clone());
                level.push(b.ground.unwrap_or(f64::NAN));
            }
        }
        let grid = load_land_grid(&dir)?.map(|(g, ground)| {
            HazardGrid::new(
                g,
                ground,
                case.spacing,
                case.hazard.arrival_threshold,
                case.loads.window,
            )
        });
        // The ground under a wall's surface point: the land grid's, else the building's level
        // from model.json (NaN: none, nothing is cut).
        let ground = |k: u32, x: f64, y: f64| {
            let g = grid.as_ref().map_or(f64::NAN, |g| g.ground_at(x, y));
            if g.is_nan() {
                level[k as usize]
            } else {
                g
            }
        };
        let buildings = BuildingLoads::new(
            body,
            name,
            parts,
            case.spacing,
            case.dimension == 2,
            case.loads.patch_area,
            case.loads.window,
            ground,
        );
        Ok(Some(Hazard { grid, buildings }))
    }

    pub fn update(&mut self, parts: &Particles, nl: &NeighbourList, kernel: &Kernel, t: f64) {
        self.update_on(parts, nl, kernel, t, &Ranks::One)
    }

    /// [`Self::update`] on the rank of `ranks` whose local set is `parts` (owned particles and
    /// halo copies): the grids by blocks of cells ([`cell_block`]), the building loads reduced
    /// over the ranks ([`BuildingLoads::update_on`]). Collective.
    pub fn update_on(
        &mut self,
        parts: &Particles,
        nl: &NeighbourList,
        kernel: &Kernel,
        t: f64,
        ranks: &Ranks,
    ) {
        if let Some(g) = self.grid.as_mut() {
            match ranks {
                Ranks::One => g.update(parts, t),
                Ranks::Many(d) => g.update_decomposed(parts, t, ranks, d.comm()),
            }
        }
        self.buildings.update_on(parts, nl, kernel, t, ranks);
    }

    /// Write `dir/hazard/*` atomically.
    pub fn write(&self, run_dir: &Path) -> std::io::Result<()> {
        self.write_on(run_dir, &Ranks::One)
    }

    /// [`Self::write`] of a decomposed run: the grids gathered on rank 0, which writes them
    /// and the building loads (the same on every rank). Collective.
    pub fn write_on(&self, run_dir: &Path, ranks: &Ranks) -> std::io::Result<()> {
        let dir = run_dir.join("hazard");
        if let Some(g) = &self.grid {
            match ranks {
                Ranks::One => g.write(&dir)?,
                Ranks::Many(d) => g.write_gathered(&dir, d.comm())?,
            }
        }
        if ranks.rank() != 0 {
            return Ok(());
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
    fn the_cell_blocks_partition_the_grid_and_every_cell_has_its_owner() {
        for (n, ranks) in [(1usize, 1usize), (7, 2), (10, 3), (1000, 7), (3, 5)] {
            let mut next = 0;
            for r in 0..ranks {
                let b = cell_block(n, ranks, r);
                assert_eq!(b.start, next, "n {n}, {ranks} ranks");
                next = b.end;
                for c in b {
                    assert_eq!(cell_owner(n, ranks, c), r, "cell {c} of {n}, {ranks} ranks");
                }
            }
            assert_eq!(next, n);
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
        let mut h = HazardGrid::new(grid(3, 2, 1.0), ground, 1.0, 0.1, 0.1);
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
        assert_eq!(h.max_depth_raw[0], 2.0); // 1.5 + 0.5
        assert_eq!(h.max_speed[0], 2.0);
        assert_eq!(h.max_momentum_flux_raw[0], 8.0);
        assert_eq!(h.max_depth_raw[1], 1.0);
        assert_eq!(h.max_momentum_flux_raw[1], 9.0);
        assert_eq!(h.max_depth_raw[2], 0.0); // never wet
        assert!(h.arrival_time[2].is_nan());
        assert!(h.max_depth_raw[3].is_nan()); // outside the data
        assert_eq!(h.max_depth_raw[4], 0.0); // the wall particle does not count
        assert_eq!(h.max_depth_raw[5], 0.0); // water below the ground: depth 0
        assert!(h.arrival_time[5].is_nan());
        assert_eq!(h.arrival_time[0], 0.25);
        // A later, shallower state keeps the maxima and the first arrival.
        parts.pos[1].z = -10.0;
        h.update(&parts, 0.5);
        assert_eq!(h.max_depth_raw[0], 2.0);
        assert_eq!(h.arrival_time[0], 0.25);
    }

    #[test]
    fn water_above_a_gap_does_not_count() {
        // 1 x 1 cells of 1 m, dx = 1 m, ground 0. Cell 0: a column at z = 0.5 .. 3.5 and a
        // fast jet 5 dx above its top (z = 8.5); cell 1: a particle 3.5 dx above the column
        // top (within the gap: counts); cell 2: dry ground with spray at z = 6.
        let mut h = HazardGrid::new(grid(3, 1, 1.0), vec![0.0; 3], 1.0, 0.1, 0.1);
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
        assert_eq!((h.max_depth_raw[0], h.max_speed[0]), (4.0, 1.0));
        assert_eq!((h.max_depth_raw[1], h.max_speed[1]), (7.5, 2.0));
        assert_eq!((h.max_depth_raw[2], h.max_speed[2]), (0.0, 0.0));
        assert!(h.arrival_time[2].is_nan());
    }

    #[test]
    fn particles_below_the_ground_neither_break_nor_make_a_column() {
        // Cell 0: ground 0, a leaked particle 5 dx below it and a column at z = 0.5 .. 3.5
        // (the column counts); cell 1: ground 10, a column at z = 0.5 .. 3.5 under it (dry:
        // no depth, no speed).
        let mut ground = vec![0.0; 2];
        ground[1] = 10.0;
        let mut h = HazardGrid::new(grid(2, 1, 1.0), ground, 1.0, 0.1, 0.1);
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
        assert_eq!((h.max_depth_raw[0], h.max_speed[0]), (4.0, 1.0));
        assert_eq!((h.max_depth_raw[1], h.max_speed[1]), (0.0, 0.0));
    }

    #[test]
    fn a_particle_covers_several_small_cells() {
        // Cells of 0.5 m, dx = 1 m: the particle at (0.5, 0.5) covers the 2 x 2 cells of its
        // column [0, 1) x [0, 1), not the cells beyond.
        let mut h = HazardGrid::new(grid(4, 4, 0.5), vec![0.0; 16], 1.0, 0.1, 0.1);
        let mut parts = Particles::default();
        parts.push_fluid(Vec3::new(0.5, 0.5, 0.5), Vec3::ZERO, 1000.0, 1.0);
        h.update(&parts, 1.0);
        let wet: Vec<usize> = (0..16).filter(|&c| h.max_depth_raw[c] > 0.0).collect();
        assert_eq!(wet, vec![0, 1, 4, 5]);
    }

    /// Fluid particles of a lattice column at (x, 0.5) with bottom z0, `n` particles `step` dx
    /// apart (dx = 1 m).
    fn column(parts: &mut Particles, x: f64, z0: f64, n: usize, step: f64) {
        for k in 0..n {
            let z = z0 + step * k as f64;
            parts.push_fluid(Vec3::new(x, 0.5, z), Vec3::new(2.0, 0.0, 0.0), 1000.0, 1.0);
        }
    }

    #[test]
    fn the_inundation_depth_keeps_standing_water_and_averages_a_splash_away() {
        // Cell 0: a 3 m column throughout, for one step of 8 ms a dense 12 m sheet (a splash
        // up a wall); cell 1: a 2 m column throughout with, for 0.05 s, particles 3 dx apart up
        // to 12.5 m (a broken column: its water is 6 particles, not 13 m). dx = 1 m, T = 0.1 s.
        let (t_win, dt) = (0.1, 0.008);
        let mut h = HazardGrid::new(grid(2, 1, 1.0), vec![0.0; 2], 1.0, 0.1, t_win);
        let state = |splash: bool, broken: bool| {
            let mut p = Particles::default();
            column(&mut p, 0.5, 0.5, if splash { 12 } else { 3 }, 1.0);
            column(&mut p, 1.5, 0.5, 2, 1.0);
            if broken {
                column(&mut p, 1.5, 3.5, 4, 3.0);
            }
            p
        };
        let mut t = 0.0;
        for k in 0..60 {
            h.update(&state(k == 30, (25..31).contains(&k)), t);
            t += dt;
        }
        // Raw: the single-step maxima.
        assert_eq!(h.max_depth_raw[0], 12.0);
        assert_eq!(h.max_depth_raw[1], 12.5 + 0.5);
        // Filtered: the standing water, plus the splash over its duration only; the broken
        // column holds 6 particles (6 m of water) for 6 steps.
        let splash = 3.0 + (12.0 - 3.0) * dt / t_win;
        assert!((h.max_depth[0] - splash).abs() < 1e-9, "{}", h.max_depth[0]);
        let broken = 2.0 + (6.0 - 2.0) * 6.0 * dt / t_win;
        assert!((h.max_depth[1] - broken).abs() < 1e-9, "{}", h.max_depth[1]);
        // The momentum flux likewise (U = 2 m/s everywhere).
        assert!((h.max_momentum_flux[0] - 4.0 * splash).abs() < 1e-9);
        assert_eq!(h.max_momentum_flux_raw[0], 4.0 * 12.0);
        for c in 0..2 {
            assert!(h.max_depth[c] <= h.max_depth_raw[c]);
        }
        // A run shorter than the window reports the mean over the run: the column depth.
        let mut short = HazardGrid::new(grid(2, 1, 1.0), vec![0.0; 2], 1.0, 0.1, 10.0);
        for k in 0..5 {
            short.update(&state(false, false), k as f64 * dt);
        }
        assert!((short.max_depth[0] - 3.0).abs() < 1e-12);
        assert!((short.max_depth[1] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_momentum_flux_takes_the_depth_averaged_velocity() {
        // A 4 m column whose particles move at +3 and -1 m/s along x in turn: the largest
        // particle speed is 3 m/s, the depth-averaged velocity 1 m/s.
        let mut h = HazardGrid::new(grid(1, 1, 1.0), vec![0.0], 1.0, 0.1, 0.1);
        let mut parts = Particles::default();
        for k in 0..4 {
            let u = if k % 2 == 0 { 3.0 } else { -1.0 };
            let x = Vec3::new(0.5, 0.5, 0.5 + k as f64);
            parts.push_fluid(x, Vec3::new(u, 0.0, 0.0), 1000.0, 1.0);
        }
        for k in 0..30 {
            h.update(&parts, 0.01 * k as f64);
        }
        assert_eq!(h.max_speed[0], 3.0);
        assert_eq!(h.max_momentum_flux_raw[0], 4.0 * 9.0);
        assert!(
            (h.max_momentum_flux[0] - 4.0).abs() < 1e-12,
            "{}",
            h.max_momentum_flux[0]
        );
    }

    #[test]
    fn npy_header_is_aligned() {
        let b = npy_f64(&[1.0, 2.0], &[1, 2]);
        let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        assert_eq!(b.len(), 10 + hl + 16);
    }
}
