//! The piston wavemaker of a wave tank (`[wavemaker]`, docs/boundaries.md, "Piston
//! wavemaker"): which wall particles are the paddle, its displacement X(t) (from a file,
//! paddle_path.rs, or generated for a solitary wave, goring.rs), and the moving wall the solver
//! moves (tsph_core::moving_walls).
//!
//! The paddle is the part of the tank's wall on its x face from the bottom at the face (the
//! bed's height there, else the tank bottom) to the tank top, across the tank in y: the same
//! lattice sites and layers as every tank wall (build.rs), with the face's surface points and
//! normal, as its own body [`BODY_NAME`]. The wall sites below the bottom and beyond the tank's
//! y faces stay with the tank. The paddle slides over the bottom, which must be flat under its
//! travel (check.rs).

use super::goring::Goring;
use super::paddle_path::{read_csv, PaddlePath};
use super::Bottom;
use crate::build::vec3;
use crate::case::{Case, Face, Wavemaker};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tsph_core::moving_walls::MovingWall;
use tsph_core::Vec3;

/// The paddle's body name (force probes, summary).
pub const BODY_NAME: &str = "wavemaker";

/// A paddle resolved against its tank.
#[derive(Clone, Debug)]
pub struct Paddle {
    /// x of the face at rest (m).
    pub plane: f64,
    /// +1 on x_min (into the tank is +x), -1 on x_max.
    pub inward: f64,
    /// z of the bottom at the face (m): the paddle's sites are above it.
    pub bottom: f64,
    /// The tank's corners (m).
    pub lo: Vec3,
    pub hi: Vec3,
    /// X(t), into the tank (m).
    pub path: PaddlePath,
    /// The solver body id of its wall particles.
    pub body: i32,
}

/// The solver body id of the paddle: after the tank and the obstacles (a wavemaker case has no
/// model).
pub fn body_id(case: &Case) -> i32 {
    1 + case.obstacle.len() as i32
}

/// (+1 or -1 into the tank, x of the face) of an x face; None for another face.
pub fn face_side(face: Face, lo: Vec3, hi: Vec3) -> Option<(f64, f64)> {
    match face {
        Face::XMin => Some((1.0, lo.x)),
        Face::XMax => Some((-1.0, hi.x)),
        _ => None,
    }
}

/// The still-water depth at the paddle (m), for the generated signal (None without still
/// water).
pub fn depth_at_paddle(case: &Case) -> Option<f64> {
    let w = case.wavemaker.as_ref()?;
    let t = case.tank.as_ref()?;
    let (_, plane) = face_side(w.face, vec3(&t.min), vec3(&t.max))?;
    let level = case.still_water.as_ref()?.level;
    Some(level - Bottom::of(case)?.height(plane))
}

/// A refusal of a wavemaker's signal: the key at fault, the message and the fix.
pub type SignalError = (&'static str, String, String);

/// X(t) of the wavemaker `w` of `case`: the displacement file read, or the solitary signal
/// generated to the end of the run.
pub fn signal(case: &Case, w: &Wavemaker) -> Result<PaddlePath, SignalError> {
    match (&w.displacement, &w.solitary) {
        (Some(file), None) => {
            let (t, x) = read_csv(Path::new(file)).map_err(|(m, f)| ("displacement", m, f))?;
            Ok(PaddlePath::from_samples(t, x))
        }
        (None, Some(s)) => {
            let d = depth_at_paddle(case).ok_or((
                "solitary",
                "needs [still_water]: the wave's depth is the still water's at the paddle".into(),
                "add [still_water] level = <z of the still water, m>".into(),
            ))?;
            let g = Goring {
                h: s.height,
                d,
                g: case.physics.gravity,
            };
            Ok(g.path(case.end_time))
        }
        _ => Err((
            "",
            "give either `displacement` (a file) or `[wavemaker.solitary]`, not both or neither"
                .into(),
            "displacement = \"paddle.csv\" (columns time, displacement), or [wavemaker.solitary] \
             height = <m>"
                .into(),
        )),
    }
}

impl Paddle {
    /// The paddle of a checked case (None without `[wavemaker]`).
    pub fn of(case: &Case) -> Option<Paddle> {
        let w = case.wavemaker.as_ref()?;
        let t = case.tank.as_ref()?;
        let (lo, hi) = (vec3(&t.min), vec3(&t.max));
        let (inward, plane) = face_side(w.face, lo, hi).expect("checked: an x face");
        let path = signal(case, w).unwrap_or_else(|e| panic!("the case's wavemaker: {}", e.1));
        Some(Paddle {
            plane,
            inward,
            bottom: Bottom::of(case)?.height(plane),
            lo,
            hi,
            path,
            body: body_id(case),
        })
    }

    /// Whether the tank wall site `x` (spacing `dx`) belongs to the paddle: beyond its face,
    /// above the bottom there, not above the tank top, within the tank in y (3D).
    pub fn holds(&self, x: Vec3, dx: f64, three_d: bool) -> bool {
        let e = 1e-9 * dx;
        (x.x - self.plane) * self.inward < 0.0
            && x.z > self.bottom + e
            && x.z <= self.hi.z + e
            && (!three_d || (x.y >= self.lo.y - e && x.y <= self.hi.y + e))
    }

    /// The moving wall the solver moves: the paddle's body along its inward x.
    pub fn moving_wall(&self) -> MovingWall {
        MovingWall {
            body: self.body,
            direction: Vec3::X * self.inward,
            path: Arc::new(self.path.clone()),
        }
    }
}

/// The moving walls of a checked case (the paddle, if any).
pub fn moving_walls(case: &Case) -> Vec<MovingWall> {
    Paddle::of(case)
        .map(|p| p.moving_wall())
        .into_iter()
        .collect()
}

/// Make the displacement file's path absolute (a relative path is relative to the case file).
pub fn resolve_path(case: &mut Case, file: &str) {
    let dir = Path::new(file)
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    if let Some(f) = case
        .wavemaker
        .as_mut()
        .and_then(|w| w.displacement.as_mut())
    {
        let p = PathBuf::from(&*f);
        if p.is_relative() {
            let full = dir.join(&p);
            *f = full.canonicalize().unwrap_or(full).display().to_string();
        }
    }
}
