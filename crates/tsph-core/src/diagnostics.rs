//! Blow-up detection: a step that produced non-finite values or whose pressure solve failed
//! badly is refused with a diagnosis (which check, step, time, where) instead of being applied.

use crate::linalg::SolveStats;
use crate::particles::Particles;
use crate::Vec3;
use serde::{Deserialize, Serialize};

/// A PPE solve whose final relative residual exceeds this is a blow-up even if the caller
/// tolerates non-converged steps (the pressure field would be garbage).
pub const PPE_RESIDUAL_FAILURE: f64 = 1e-2;

#[derive(Clone, Debug, Serialize, Deserialize, thiserror::Error)]
#[error("blow-up at step {step} (t = {time:.6} s): {check}: {detail}")]
pub struct BlowUp {
    pub step: u64,
    pub time: f64,
    /// Which check fired: "non-finite velocity", "non-finite pressure", "ppe diverged",
    /// "time step collapsed",
    /// "particles left the domain", "ppe not converging".
    pub check: String,
    pub detail: String,
    /// Where (a particle position), when it applies.
    pub location: Option<[f64; 3]>,
}

/// A natural time step below this fraction of the force-number step C_f sqrt(h / |g|) is a
/// runaway: it means u_max > (cfl / C_f) / this sqrt(|g| h) dx / h (with the defaults about
/// 700 sqrt(g dx): 130 m/s at dx = 3.65 mm, 3,000 m/s at dx = 2 m), far above any flow
/// the model resolves. A run whose velocities grow without bound otherwise takes ever shorter
/// steps and never ends (the 2D dam break did 100,000 steps of 1e-20 s and less).
pub const DT_COLLAPSE: f64 = 1e-2;

/// Refuse a step whose natural length `dt` (before landing on an end time) has collapsed
/// below [`DT_COLLAPSE`] of the force-number step, with the fastest particle of the rows
/// `owned(i)` as the place (`dt` is global on a rank of several: every rank refuses).
pub fn check_time_step(
    parts: &Particles,
    params: &crate::params::SolverParams,
    dt: f64,
    step: u64,
    time: f64,
    owned: impl Fn(usize) -> bool,
) -> Result<(), BlowUp> {
    let g = params.gravity.length();
    if g <= 0.0 || params.force_number <= 0.0 || params.dt_fixed.is_some() {
        return Ok(());
    }
    let dt_f = params.force_number * (params.h() / g).sqrt();
    if dt >= DT_COLLAPSE * dt_f {
        return Ok(());
    }
    let (mut fastest, mut speed) = (0, -1.0);
    for i in 0..parts.len() {
        let s = parts.vel[i].length();
        if parts.kind[i].moves() && owned(i) && s > speed {
            (fastest, speed) = (i, s);
        }
    }
    Err(BlowUp {
        step,
        time,
        check: "time step collapsed".into(),
        detail: format!(
            "dt = {dt:.3e} s, below {DT_COLLAPSE} of the force-number step {dt_f:.3e} s: \
             particle id {} moves at {speed:.3e} m/s (a runaway, not a flow)",
            parts.id[fastest]
        ),
        location: Some(parts.pos[fastest].to_array()),
    })
}

/// Refuse a step whose PPE diverged or whose pressures or velocities on the rows `owned(i)`
/// are not finite (on a rank of several the caller makes the verdict global, ranks.rs).
pub fn check_step(
    parts: &Particles,
    p: &[f64],
    vel: &[Vec3],
    ppe: &SolveStats,
    step: u64,
    time: f64,
    owned: impl Fn(usize) -> bool,
) -> Result<(), BlowUp> {
    let blow = |check: &str, detail: String, location: Option<[f64; 3]>| BlowUp {
        step,
        time,
        check: check.into(),
        detail,
        location,
    };
    if !ppe.residual.is_finite() || ppe.residual > PPE_RESIDUAL_FAILURE {
        return Err(blow(
            "ppe diverged",
            format!(
                "relative residual {:.3e} after {} iterations (limit {PPE_RESIDUAL_FAILURE:.0e}); \
                 try a smaller time step (cfl) or more ppe_max_iterations",
                ppe.residual, ppe.iterations
            ),
            None,
        ));
    }
    if let Some(i) = (0..p.len()).position(|i| owned(i) && !p[i].is_finite()) {
        return Err(blow(
            "non-finite pressure",
            format!("particle id {}", parts.id[i]),
            Some(parts.pos[i].to_array()),
        ));
    }
    if let Some(i) = (0..vel.len()).position(|i| owned(i) && !vel[i].is_finite()) {
        return Err(blow(
            "non-finite velocity",
            format!("particle id {}", parts.id[i]),
            Some(parts.pos[i].to_array()),
        ));
    }
    Ok(())
}

/// The blow-up a rank reports when another rank's check of `what` fired (ranks.rs: all ranks
/// stop together).
pub fn elsewhere(what: &str, step: u64, time: f64) -> BlowUp {
    BlowUp {
        step,
        time,
        check: "blow-up on another rank".into(),
        detail: format!("{what} was refused by another rank"),
        location: None,
    }
}
