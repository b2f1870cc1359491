//! Numerical parameters of the stabilized ISPH step (SI units). The case file (tsph-run) fills
//! these; see `docs/case-reference.md` for the user-facing documentation.

use crate::dim::Dim;
use crate::kernel::{Kernel, KernelKind};
use crate::Vec3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Tangential velocity condition imposed on walls through the virtual marker, in the viscous
/// term. The divergence of the PPE source always takes the slip mirror (no penetration only;
/// step.rs, step 5), because at the spacings of violent flows the boundary layer is far below
/// dx and a reversed ghost velocity there is spurious divergence, not wall friction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum WallVelocity {
    /// u_d = 2 u_w - u_v (zero velocity on the wall surface).
    NoSlip,
    /// Tangential part of the marker velocity kept, normal part reflected.
    Slip,
}

/// Preconditioner of the BiCGSTAB solve of the PPE.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PpePreconditioner {
    /// diag(A): cheapest per iteration; the iteration count grows like 1/dx.
    Jacobi,
    /// Aggregation multigrid on 2 dx cells, one cycle per application (`multigrid/`).
    Multigrid,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SolverParams {
    pub dim: Dim,
    /// Particle spacing dx (m).
    pub dx: f64,
    /// Smoothing length over spacing, h/dx (-); the kernel support is 2h.
    pub h_over_dx: f64,
    pub kernel: KernelKind,
    /// Reference density rho0 (kg/m^3).
    pub rho0: f64,
    /// Kinematic viscosity nu (m^2/s).
    pub nu: f64,
    /// Gravity g (m/s^2), a 3-vector (2D: x-z plane).
    pub gravity: Vec3,
    /// Density-invariance relaxation alpha of the stabilized PPE (-).
    pub alpha: f64,
    /// Courant number C in dt <= C dx / u_max (-).
    pub cfl: f64,
    /// Viscous number C_v in dt <= C_v h^2 / nu (-).
    pub visc_number: f64,
    /// Force number C_f in dt <= C_f sqrt(h / |g|) (-).
    pub force_number: f64,
    /// Upper bound of the time step (s).
    pub dt_max: f64,
    /// Fixed time step (s): when set, the adaptive limits are not used.
    pub dt_fixed: Option<f64>,
    /// Relative residual |b - A p| / |b| at which the PPE solve stops (-).
    pub ppe_tolerance: f64,
    /// Iteration limit of the PPE solve.
    pub ppe_max_iterations: usize,
    /// Preconditioner of the PPE solve.
    pub ppe_preconditioner: PpePreconditioner,
    /// Free-surface threshold on rho_i / rho0 (-): fluid particles whose summation density
    /// (fluid and wall neighbours) is below it get the Dirichlet condition p = 0.
    pub free_surface_density: f64,
    pub wall_velocity: WallVelocity,
    /// Particle shifting coefficient A in D = A h |u| dt (-); 0 switches shifting off
    /// (`shifting.rs`).
    pub shifting: f64,
    /// Relaxation beta (-) of the position correction of compressed water
    /// (`compression.rs`); 0 switches it off.
    pub position_correction: f64,
    /// Sand roughness k_s (m) of the walls for the log-law wall friction
    /// (`wall_friction.rs`); None: no wall friction (the viscous term alone).
    pub wall_roughness: Option<f64>,
    /// Sound speed c (m/s) of the quasi-compressible PPE (`ppe.rs`); None: incompressible.
    #[serde(default)]
    pub sound_speed: Option<f64>,
}

impl SolverParams {
    pub fn h(&self) -> f64 {
        self.h_over_dx * self.dx
    }

    pub fn kernel(&self) -> Kernel {
        Kernel::new(self.kernel, self.h(), self.dim)
    }

    /// Default free-surface threshold on rho/rho0. The density test is used rather than
    /// div r < 1.5 (2D) / 2.4 (3D) (Lee et al. 2008) because at a wall that rises above the
    /// water the wall particles fill the support: on the initial lattice of the 2D still-water
    /// tank the top-row particle at the wall has div r = 1.60 (not flagged) but
    /// rho/rho0 = 0.82, while the second row has rho/rho0 = 0.99 (measured on that lattice).
    pub const DEFAULT_FREE_SURFACE_DENSITY: f64 = 0.95;

    /// Default relative residual of the PPE solve: at 1e-5 the still tanks and SPHERIC test 2
    /// give the figures of 1e-6 within their run-to-run scatter, for about one BiCGSTAB
    /// iteration less per step (`python -m validation.ppe_tolerance`,
    /// docs/validation/ppe-tolerance.md).
    pub const DEFAULT_PPE_TOLERANCE: f64 = 1.0e-5;

    /// Default density-invariance relaxation alpha: the corrected gradient of the corrector
    /// (step.rs) keeps no lattice order by itself, so the density term must hold the volume of
    /// violent flows. What matters is its relaxation time dt / alpha (10 ms at the default
    /// step of dx = 0.02 m, 26 ms at cfl 0.2 / force number 0.025 / alpha 0.05): 0.5 at the force-number step below holds the closed tanks
    /// and SPHERIC test 2 within 1 % of volume, where 0.2 let SPHERIC compress by 1.6-1.8 %
    /// (figures: docs/performance/solver.md, "The time step"; docs/validation/alpha.md).
    pub const DEFAULT_ALPHA: f64 = 0.5;

    /// Default Courant number, dt <= cfl dx / u_max: 0.4, as implicit solvers run (0.4-0.6);
    /// with the force number and alpha below it takes 2.2 times fewer steps than cfl 0.2 /
    /// force number 0.025 / alpha 0.05 on the violent-flow checks and holds what those held
    /// (figures: `python -m validation.time_step`, docs/performance/solver.md, "The time step").
    pub const DEFAULT_CFL: f64 = 0.4;

    /// Default force number, dt <= force_number sqrt(h / g): still water stays at rest at 0.1
    /// and the violent flows hold their volume there with alpha 0.5 (figures:
    /// docs/performance/solver.md, "The time step").
    pub const DEFAULT_FORCE_NUMBER: f64 = 0.1;

    /// Default particle shifting coefficient A (`shifting.rs`).
    pub const DEFAULT_SHIFTING: f64 = 2.0;

    /// Default relaxation of the position correction of compressed water (`compression.rs`):
    /// full (one Jacobi step of the density constraint) on the rows away from walls; it holds
    /// the closed-tank volumes within 1 % at the default step (docs/architecture.md, "Violent
    /// flows", position correction).
    pub const DEFAULT_POSITION_CORRECTION: f64 = 1.0;

    /// Defaults of the validated configuration for a given dimension and spacing.
    pub fn defaults(dim: Dim, dx: f64) -> SolverParams {
        let gravity = Vec3::new(0.0, 0.0, -9.81);
        SolverParams {
            dim,
            dx,
            h_over_dx: 1.3,
            kernel: KernelKind::CubicSpline,
            rho0: 1000.0,
            nu: 1.0e-6,
            gravity,
            alpha: Self::DEFAULT_ALPHA,
            cfl: Self::DEFAULT_CFL,
            visc_number: 0.125,
            force_number: Self::DEFAULT_FORCE_NUMBER,
            dt_max: 1.0e-2,
            dt_fixed: None,
            ppe_tolerance: Self::DEFAULT_PPE_TOLERANCE,
            ppe_max_iterations: 1000,
            ppe_preconditioner: PpePreconditioner::Multigrid,
            free_surface_density: Self::DEFAULT_FREE_SURFACE_DENSITY,
            wall_velocity: WallVelocity::NoSlip,
            shifting: Self::DEFAULT_SHIFTING,
            position_correction: Self::DEFAULT_POSITION_CORRECTION,
            wall_roughness: None,
            sound_speed: None,
        }
    }
}
