//! Per-building maxima of the loads, raw and filtered (see the module comment of `loads`).

use super::{wet_walls, Patches, WindowMeans};
use serde::{Deserialize, Serialize};
use tsph_core::kernel::Kernel;
use tsph_core::neighbours::NeighbourList;
use tsph_core::particles::Particles;
use tsph_core::probes::body_loads;
use tsph_core::ranks::Ranks;

/// A maximum over the run and when it happened; NaN until the building is first wet.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Peak {
    pub value: f64,
    pub time: f64,
}

impl Default for Peak {
    fn default() -> Self {
        Peak {
            value: f64::NAN,
            time: f64::NAN,
        }
    }
}

impl Peak {
    /// Keep `v` at `t` if it is the first value or larger than the kept one.
    fn offer(&mut self, v: f64, t: f64) {
        if self.value.is_nan() || v > self.value {
            *self = Peak { value: v, time: t };
        }
    }
}

/// Per-building maxima of the wall pressure and of the horizontal pressure force.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BuildingLoads {
    /// Solver body ids and model.json names.
    pub body: Vec<i32>,
    pub name: Vec<String>,
    /// `slot[body id]` = index into the lists above (-1: not a building).
    pub slot: Vec<i32>,
    /// Raw: the largest pressure of a single wet wall particle at a single step (Pa).
    pub pressure_raw: Vec<Peak>,
    /// Raw: the largest |(F_x, F_y)| of the pressure force at a single step (N).
    pub force_raw: Vec<Peak>,
    /// The largest patch pressure at a single step (Pa): averaged over the wall, not in time.
    pub pressure_patch: Vec<Peak>,
    /// Filtered: the largest window mean of a patch pressure (Pa), with the patch centroid (m).
    pub pressure: Vec<Peak>,
    pub pressure_at: Vec<[f64; 3]>,
    /// Filtered: the largest window mean of |(F_x, F_y)| (N).
    pub force: Vec<Peak>,
    /// Patch area A (m^2) and window T (s) as set in the case.
    pub patch_area: f64,
    pub window_length: f64,
    pub patches: Patches,
    /// Window means of the series: the patch pressures, then the buildings' |(F_x, F_y)|.
    pub window: WindowMeans,
    /// Whether a full window has been seen (before it, the filtered values are the means over
    /// the run so far and are replaced, not maximised).
    pub full: bool,
}

impl BuildingLoads {
    /// The loads of the buildings `body` (solver body ids), their patches built from the wall
    /// particles of `parts` ([`Patches::build`]: spacing `dx`, `two_d`, `ground(building, x, y)`) for the
    /// patch area `patch_area` (m^2), and the time window `window` (s).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        body: Vec<i32>,
        name: Vec<String>,
        parts: &Particles,
        dx: f64,
        two_d: bool,
        patch_area: f64,
        window: f64,
        ground: impl Fn(u32, f64, f64) -> f64,
    ) -> BuildingLoads {
        let n = body.len();
        let slot = slots(&body);
        let patches = Patches::build(
            parts,
            |b| building_of(&slot, b),
            dx,
            two_d,
            patch_area,
            ground,
        );
        let series = patches.len() + n;
        BuildingLoads {
            body,
            name,
            slot,
            pressure_raw: vec![Peak::default(); n],
            force_raw: vec![Peak::default(); n],
            pressure_patch: vec![Peak::default(); n],
            pressure: vec![Peak::default(); n],
            pressure_at: vec![[f64::NAN; 3]; n],
            force: vec![Peak::default(); n],
            patch_area,
            window_length: window,
            patches,
            window: WindowMeans::new(series, window),
            full: false,
        }
    }

    /// Update with the state at time `t` (one rank).
    pub fn update(&mut self, parts: &Particles, nl: &NeighbourList, kernel: &Kernel, t: f64) {
        self.update_on(parts, nl, kernel, t, &Ranks::One)
    }

    /// [`Self::update`] on the rank of `ranks` whose local set (owned particles and halo copies)
    /// is `parts`: each fluid-wall pair counts on the rank that owns the fluid particle, the
    /// forces are summed over the ranks, the largest wall pressures and the members' wet
    /// pressures maximised; every rank then keeps the same maxima. Collective.
    pub fn update_on(
        &mut self,
        parts: &Particles,
        nl: &NeighbourList,
        kernel: &Kernel,
        t: f64,
        ranks: &Ranks,
    ) {
        let nb = self.body.len();
        let owned = |i: usize| ranks.owns(i);
        let loads = body_loads(parts, nl, kernel, &self.slot, nb, owned);
        let slot = &self.slot;
        let is_building = |d: usize| {
            let b = parts.body[d];
            b >= 0 && slot.get(b as usize).is_some_and(|&s| s >= 0)
        };
        let wet = wet_walls(parts, nl, is_building, owned);
        let members = ranks.max_vec(&self.patches.member_pressures(parts, &wet, is_building));
        let mut series = self.patches.means(&members);
        // Per building: (F_x, F_y) summed over the ranks, the largest wet wall pressure
        // maximised (-inf: dry on this rank).
        let force: Vec<f64> = loads.iter().flat_map(|l| [l.force.x, l.force.y]).collect();
        let force = ranks.sum_vec(&force);
        let pmax: Vec<f64> = loads
            .iter()
            .map(|l| l.max_wall_pressure.unwrap_or(f64::NEG_INFINITY))
            .collect();
        let pmax = ranks.max_vec(&pmax);
        let mut wet_building = vec![false; nb];
        for k in 0..nb {
            if pmax[k] == f64::NEG_INFINITY {
                series.push(0.0);
                continue;
            }
            wet_building[k] = true;
            let (fx, fy) = (force[2 * k], force[2 * k + 1]);
            let fh = (fx * fx + fy * fy).sqrt();
            self.pressure_raw[k].offer(pmax[k], t);
            self.force_raw[k].offer(fh, t);
            series.push(fh);
        }
        let np = self.patches.len();
        for (&k, &p) in self.patches.building.iter().zip(&series) {
            if wet_building[k as usize] {
                self.pressure_patch[k as usize].offer(p, t);
            }
        }
        let Some(means) = self.window.push(t, &series) else {
            return;
        };
        // Before the first full window the values are the means over the run so far: replace.
        let replace = !means.full || !self.full;
        self.full |= means.full;
        let mut best: Vec<Option<(f64, usize)>> = vec![None; nb];
        for (q, (&k, &m)) in self.patches.building.iter().zip(&means.values).enumerate() {
            let b = &mut best[k as usize];
            if b.is_none_or(|(v, _)| m > v) {
                *b = Some((m, q));
            }
        }
        for (k, (&f, best)) in means.values[np..].iter().zip(&best).enumerate() {
            if replace {
                self.force[k] = Peak { value: f, time: t };
            } else {
                self.force[k].offer(f, t);
            }
            if let Some((m, q)) = *best {
                if replace || m > self.pressure[k].value || self.pressure[k].value.is_nan() {
                    self.pressure[k] = Peak { value: m, time: t };
                    self.pressure_at[k] = self.patches.centre[q];
                }
            }
        }
    }

    /// Columns of `hazard/buildings.csv` (docs/formats.md).
    pub const COLUMNS: [&'static str; 20] = [
        "body",
        "name",
        "max_pressure_pa",
        "t_max_pressure_s",
        "x_max_pressure_m",
        "y_max_pressure_m",
        "z_max_pressure_m",
        "max_horizontal_force_n",
        "t_max_force_s",
        "max_pressure_raw_pa",
        "t_max_pressure_raw_s",
        "max_horizontal_force_raw_n",
        "t_max_force_raw_s",
        "max_pressure_patch_pa",
        "t_max_pressure_patch_s",
        "patches",
        "patch_area_m2",
        "patch_side_m",
        "window_s",
        "wet",
    ];

    pub fn csv(&self) -> String {
        let mut s = Self::COLUMNS.join(",");
        s.push('\n');
        let mut n_patches = vec![0u32; self.body.len()];
        for &k in &self.patches.building {
            n_patches[k as usize] += 1;
        }
        for (k, n_patches) in n_patches.iter().enumerate() {
            // The filtered values only once the building was wet (they are 0 before).
            let wet = !self.pressure_raw[k].value.is_nan();
            let or_nan = |p: Peak| if wet { p } else { Peak::default() };
            let (p, f) = (or_nan(self.pressure[k]), or_nan(self.force[k]));
            let at = if wet {
                self.pressure_at[k]
            } else {
                [f64::NAN; 3]
            };
            let row: Vec<String> = vec![
                self.body[k].to_string(),
                self.name[k].clone(),
                p.value.to_string(),
                p.time.to_string(),
                at[0].to_string(),
                at[1].to_string(),
                at[2].to_string(),
                f.value.to_string(),
                f.time.to_string(),
                self.pressure_raw[k].value.to_string(),
                self.pressure_raw[k].time.to_string(),
                self.force_raw[k].value.to_string(),
                self.force_raw[k].time.to_string(),
                self.pressure_patch[k].value.to_string(),
                self.pressure_patch[k].time.to_string(),
                n_patches.to_string(),
                self.patch_area.to_string(),
                self.patches.side.to_string(),
                self.window_length.to_string(),
                (wet as u8).to_string(),
            ];
            s.push_str(&row.join(","));
            s.push('\n');
        }
        s
    }
}

/// `slot[body id]` = index into `body` (-1: not listed).
fn slots(body: &[i32]) -> Vec<i32> {
    let top = body.iter().copied().max().unwrap_or(-1);
    let mut slot = vec![-1; (top + 1).max(0) as usize];
    for (k, &b) in body.iter().enumerate() {
        slot[b as usize] = k as i32;
    }
    slot
}

/// The building index of body `b` in `slot` (None: not a building).
pub fn building_of(slot: &[i32], b: i32) -> Option<u32> {
    if b < 0 {
        return None;
    }
    slot.get(b as usize)
        .copied()
        .filter(|&s| s >= 0)
        .map(|s| s as u32)
}
