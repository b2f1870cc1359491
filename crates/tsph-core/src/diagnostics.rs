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
    /// "particles left the domain", "ppe not converging".
    pub check: String,
    pub detail: String,
    /// Where (a particle position), when it applies.
    pub location: Option<[f64; 3]>,
}

pub fn check_step(
    parts: &Particles,
    p: &[f64],
    vel: &[Vec3],
    ppe: &SolveStats,
    step: u64,
    time: f64,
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
    if let Some(i) = p.iter().position(|v| !v.is_finite()) {
        return Err(blow(
            "non-finite pressure",
            format!("particle id {}", parts.id[i]),
            Some(parts.pos[i].to_array()),
        ));
    }
    if let Some(i) = vel.iter().position(|v| !v.is_finite()) {
        return Err(blow(
            "non-finite velocity",
            format!("particle id {}", parts.id[i]),
            Some(parts.pos[i].to_array()),
        ));
    }
    Ok(())
}
