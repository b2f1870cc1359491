//! Where a surface-elevation gauge reads (docs/boundaries.md, "Wave tanks"): the vertical line
//! at its horizontal position from the bottom up to the top of the domain, and the still-water
//! level its reading is relative to (eta = level of the line - still-water level).
//!
//! The bottom is the `[bed]` profile, else the tank bottom; on a `[model]` it is the model's
//! ground in the land-grid cell holding the gauge (`model/ground.npy`, the grid the hazard maps
//! use, docs/formats.md). The top is the tank top, else (a model without a tank) the top of the
//! model's domain box.

use super::Bottom;
use crate::case::Case;
use crate::hazard::{load_land_grid, LandGrid};
use crate::validate::CaseError;
use std::path::Path;

/// The bottom under a gauge.
#[derive(Clone, Debug)]
enum Under {
    Tank(Bottom),
    /// A model's land grid and its ground elevation per cell (m, NaN outside the data).
    Ground(LandGrid, Vec<f64>),
}

/// The frame of a case's surface-elevation gauges.
#[derive(Clone, Debug)]
pub struct GaugeFrame {
    under: Under,
    /// Top of every gauge's line, z (m).
    pub top: f64,
    /// The still-water level (m).
    pub level: f64,
}

impl GaugeFrame {
    /// The frame of a case with `[still_water]` (None without it). `model_dir` is the model's
    /// `model/` folder for a case with a `[model]`, `domain_top` the top z of its domain box
    /// (used without a `[tank]`). A model without a land grid is an error naming the file.
    pub fn of(
        case: &Case,
        model_dir: Option<&Path>,
        domain_top: f64,
    ) -> Result<Option<GaugeFrame>, CaseError> {
        let Some(sw) = &case.still_water else {
            return Ok(None);
        };
        let top = case
            .tank
            .as_ref()
            .and_then(|t| t.max.last().copied())
            .unwrap_or(domain_top);
        let under = match model_dir {
            Some(dir) => match load_land_grid(dir)? {
                Some((grid, ground)) => Under::Ground(grid, ground),
                None => {
                    return Err(CaseError {
                        file: dir.join("land_grid.json").display().to_string(),
                        field: String::new(),
                        message: "is missing: surface-elevation gauges on a model read from \
                                  its ground (land_grid.json and ground.npy)"
                            .into(),
                        fix: Some("run `tsunamisph prepare` again (it writes both)".into()),
                    })
                }
            },
            None => match Bottom::of(case) {
                Some(b) => Under::Tank(b),
                None => return Ok(None),
            },
        };
        Ok(Some(GaugeFrame {
            under,
            top,
            level: sw.level,
        }))
    }

    /// The bottom z (m) under the horizontal position (x, y) (2D: y = 0); NaN where a model has
    /// no ground data.
    pub fn bottom(&self, x: f64, y: f64) -> f64 {
        match &self.under {
            Under::Tank(b) => b.height(x),
            Under::Ground(grid, z) => grid.cell_of(x, y).map_or(f64::NAN, |c| z[c]),
        }
    }

    /// Whether the bottom is a model's ground.
    pub fn on_model(&self) -> bool {
        matches!(self.under, Under::Ground(..))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gauge_on_a_model_stands_on_the_ground_of_its_cell() {
        // 2 x 2 cells of 0.5 m from (-0.25, -0.25); cell (1, 0) has no data.
        let grid = LandGrid {
            origin: [-0.25, -0.25],
            cell_size: 0.5,
            nx: 2,
            ny: 2,
        };
        let f = GaugeFrame {
            under: Under::Ground(grid, vec![-0.1, f64::NAN, -0.2, 0.05]),
            top: 0.3,
            level: 0.0,
        };
        assert_eq!(f.bottom(0.0, 0.0), -0.1);
        assert_eq!(f.bottom(0.5, 0.6), 0.05);
        assert_eq!(f.bottom(0.1, 0.5), -0.2);
        assert!(f.bottom(0.5, 0.0).is_nan());
        assert!(f.bottom(1.0, 0.0).is_nan(), "off the grid");
        assert!(f.on_model());
    }
}
