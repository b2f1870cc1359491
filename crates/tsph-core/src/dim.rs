//! Spatial dimension of a case.

use serde::{Deserialize, Serialize};

/// 2D cases live in the x-z plane (y = 0); 3D cases use x, y, z with z up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Dim {
    Two,
    Three,
}

impl Dim {
    pub fn from_usize(d: usize) -> Option<Dim> {
        match d {
            2 => Some(Dim::Two),
            3 => Some(Dim::Three),
            _ => None,
        }
    }

    pub fn as_usize(self) -> usize {
        match self {
            Dim::Two => 2,
            Dim::Three => 3,
        }
    }

    /// Particle volume dx^d.
    pub fn cell_volume(self, dx: f64) -> f64 {
        dx.powi(self.as_usize() as i32)
    }
}
