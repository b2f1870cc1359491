//! Where does the noise of a still-water tank start? (issue 2, "particles stay put")
//!
//! `cargo run --release -p tsph-run --example still_diag -- CASE [T_END] [INTERVAL]`
//!
//! Steps the case without outputs and prints, every INTERVAL seconds (default 0.25 s), per group
//! of fluid particles (grouped by their position at t = 0):
//!
//! - `top`: the top two lattice rows away from the side walls; `corner`: the top two rows within
//!   three spacings of a side wall; `side`: within three spacings of a side wall below that;
//!   `floor`: the two rows on the floor; `inner`: the rest;
//!
//! the mean speed (m/s) and the mean displacement from t = 0 (in dx), and for the whole fluid:
//! the number of free-surface particles, the flag flips per step (a particle whose free-surface
//! flag differs from the previous step's, split into the top two rows / deeper), the particles
//! whose summation density lies within 2 % of the threshold (the flicker band), the fastest
//! particle's group, and rho/rho0 of the second row (non-surface particles of the top two rows:
//! the alpha term sees their truncated-support density deficit as a compression error).
//!
//! With `DUMP=DIR` every report also writes `DIR/f_<t>.txt` (x y z u v w p of the fluid), for
//! pictures of where the noise is (docs/validation/still-water.md).
use std::collections::HashMap;
use tsph_core::particles::Kind;
use tsph_core::step::Solver;
use tsph_run::{build, validate};

const GROUPS: [&str; 5] = ["top", "corner", "side", "floor", "inner"];

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case =
        validate::load_case(std::path::Path::new(&args[1])).unwrap_or_else(|e| panic!("{e}"));
    let t_end: f64 = args.get(2).map_or(2.0, |s| s.parse().unwrap());
    let every: f64 = args.get(3).map_or(0.25, |s| s.parse().unwrap());
    let m = build::build(&case);
    let mut parts = m.particles;
    let dx = m.params.dx;
    let mut solver = Solver::new(m.params.clone());
    solver.refresh(&mut parts);
    let fluid = |p: &tsph_core::particles::Particles| -> Vec<usize> {
        (0..p.len()).filter(|&i| p.kind[i] == Kind::Fluid).collect()
    };
    // Extent of the water at t = 0.
    let f0 = fluid(&parts);
    let lo = f0
        .iter()
        .fold(tsph_core::Vec3::splat(1e9), |a, &i| a.min(parts.pos[i]));
    let hi = f0
        .iter()
        .fold(tsph_core::Vec3::splat(-1e9), |a, &i| a.max(parts.pos[i]));
    let two_d = m.params.dim == tsph_core::dim::Dim::Two;
    let group = |x: tsph_core::Vec3| -> usize {
        let near_side = x.x - lo.x < 3.0 * dx
            || hi.x - x.x < 3.0 * dx
            || (!two_d && (x.y - lo.y < 3.0 * dx || hi.y - x.y < 3.0 * dx));
        let top = hi.z - x.z < 1.5 * dx;
        match (top, near_side) {
            (true, false) => 0,
            (true, true) => 1,
            (false, true) => 2,
            _ if x.z - lo.z < 1.5 * dx => 3,
            _ => 4,
        }
    };
    let start: HashMap<u64, (tsph_core::Vec3, usize)> = f0
        .iter()
        .map(|&i| (parts.id[i], (parts.pos[i], group(parts.pos[i]))))
        .collect();
    let mut count = [0usize; 5];
    for (_, g) in start.values() {
        count[*g] += 1;
    }
    println!("fluid {} per group {:?} ({GROUPS:?})", f0.len(), count);
    let mut flags: HashMap<u64, bool> = f0
        .iter()
        .map(|&i| (parts.id[i], parts.surface[i]))
        .collect();
    let thr = m.params.free_surface_density;
    let (mut flips_top, mut flips_deep, mut nsteps) = (0usize, 0usize, 0usize);
    let mut next = 0.0;
    println!(
        "{:>5} {:>5} {:>4} {:>6} {:>6} {:>5} | mean speed (mm/s) {:?} | mean displacement (dx) | fastest (group, m/s) | 2nd row rho/rho0 mean min",
        "t", "steps", "surf", "flip_t", "flip_d", "band", GROUPS
    );
    loop {
        if solver.time >= next - 1e-12 {
            let f = fluid(&parts);
            let (mut sp, mut ds) = ([0.0f64; 5], [0.0f64; 5]);
            let mut fastest = (0usize, 0.0f64);
            let (mut r2, mut r2min, mut n2) = (0.0, f64::INFINITY, 0usize);
            let mut band = 0;
            for &i in &f {
                let (x0, g) = start[&parts.id[i]];
                let s = parts.vel[i].length();
                sp[g] += s;
                ds[g] += (parts.pos[i] - x0).length() / dx;
                if s > fastest.1 {
                    fastest = (g, s);
                }
                let ratio = parts.rho[i] / m.params.rho0;
                if (ratio - thr).abs() < 0.02 {
                    band += 1;
                }
                if g <= 1 && !parts.surface[i] {
                    r2 += ratio;
                    r2min = f64::min(r2min, ratio);
                    n2 += 1;
                }
            }
            let per = |a: [f64; 5], k: f64| -> String {
                (0..5)
                    .map(|g| format!("{:6.2}", k * a[g] / count[g].max(1) as f64))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            let ns = nsteps.max(1) as f64;
            println!(
                "{:5.2} {:5} {:4} {:6.2} {:6.2} {:5} | {} | {} | {:>6} {:.3} | {:.4} {:.4}",
                solver.time,
                solver.step,
                f.iter().filter(|&&i| parts.surface[i]).count(),
                flips_top as f64 / ns,
                flips_deep as f64 / ns,
                band,
                per(sp, 1000.0),
                per(ds, 1.0),
                GROUPS[fastest.0],
                fastest.1,
                r2 / n2.max(1) as f64,
                r2min
            );
            if let Ok(dir) = std::env::var("DUMP") {
                let mut out = String::new();
                for &i in &f {
                    let x = parts.pos[i];
                    let u = parts.vel[i];
                    out += &format!(
                        "{} {} {} {} {} {} {}\n",
                        x.x, x.y, x.z, u.x, u.y, u.z, parts.p[i]
                    );
                }
                std::fs::write(format!("{dir}/f_{:.2}.txt", solver.time), out).unwrap();
            }
            (flips_top, flips_deep, nsteps) = (0, 0, 0);
            next += every;
        }
        if solver.time >= t_end - 1e-12 {
            break;
        }
        solver.dt_limit = t_end - solver.time;
        if let Err(e) = solver.step(&mut parts) {
            println!("{e}");
            break;
        }
        nsteps += 1;
        for i in 0..parts.len() {
            if parts.kind[i] == Kind::Fluid {
                let id = parts.id[i];
                let old = flags.insert(id, parts.surface[i]).unwrap_or(false);
                if old != parts.surface[i] {
                    if start[&id].1 <= 1 {
                        flips_top += 1;
                    } else {
                        flips_deep += 1;
                    }
                }
            }
        }
    }
}
