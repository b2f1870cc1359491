//! What sets the CFL limit of a case: every K-th step, the fastest fluid particle (speed,
//! height, free-surface flag, particles within the kernel support 2.6 dx of it) and the speeds
//! of the 11th fastest and of the 99.9th and 99th percentiles, so that the share of the limit
//! due to a few particles is visible (docs/performance/solver.md, "The time step").
//!
//! `fastest_particles CASE STEPS [K]` (K = 5 by default).

use std::path::Path;
use tsph_core::particles::Kind;
use tsph_core::step::Solver;
use tsph_run::{build, validate};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = validate::load_case(Path::new(&args[1])).unwrap_or_else(|e| panic!("{e}"));
    let steps: usize = args[2].parse().expect("STEPS");
    let every: usize = args.get(3).map_or(5, |k| k.parse().expect("K"));
    let model = build::build(&case);
    let mut parts = model.particles;
    let dx = model.params.dx;
    let mut solver = Solver::new(model.params.clone());
    let mut t = 0.0;
    for k in 0..steps {
        let st = solver.step(&mut parts).unwrap_or_else(|e| panic!("{e:?}"));
        t += st.dt;
        if k % every != 0 {
            continue;
        }
        let mut sp: Vec<(f64, usize)> = (0..parts.len())
            .filter(|&i| parts.kind[i] == Kind::Fluid)
            .map(|i| (parts.vel[i].length(), i))
            .collect();
        if sp.len() < 11 {
            println!("step {k}: t {t:.3} s, {} fluid particles", sp.len());
            continue;
        }
        sp.sort_by(|a, b| b.0.total_cmp(&a.0));
        let (u0, i0) = sp[0];
        let r = 2.6 * dx;
        let nb = (0..parts.len())
            .filter(|&j| j != i0 && (parts.pos[j] - parts.pos[i0]).length() < r)
            .count();
        let p999 = sp[sp.len() / 1000].0;
        let p99 = sp[sp.len() / 100].0;
        println!(
            "step {k}: t {t:.3} s, dt {:.2e} s, fastest {u0:.2} m/s (z {:.3} m, surface {}, {nb} within 2.6 dx), 11th {:.2}, p99.9 {p999:.2}, p99 {p99:.2} m/s",
            st.dt, parts.pos[i0].z, parts.surface[i0], sp[10].0
        );
    }
}
