//! Single operator passes of one case, each timed as the best of 10 (robust on a shared
//! machine; run it with RAYON_NUM_THREADS=1 for per-core figures): `cargo run --release -p
//! tsph-run --example ops_bench -- CASE.toml [--json FILE]`. The state is the one after one
//! step. `--json FILE` appends the pass times (ms) as one JSON line (`record`; the table of
//! docs/performance/step.md).
mod record;

use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;
use tsph_core::boundary::Markers;
use tsph_core::linalg::{LinearOperator, Preconditioner};
use tsph_core::multigrid::{FineMap, Hierarchy, Multigrid, MultigridOptions};
use tsph_core::operators::PairContext;
use tsph_core::ppe::{PpeInputs, PpeSystem};
use tsph_core::step::Solver;
use tsph_run::{build, validate};

fn best<T>(n: usize, mut f: impl FnMut() -> T) -> f64 {
    let mut b = f64::INFINITY;
    for _ in 0..n {
        let t = Instant::now();
        std::hint::black_box(f());
        b = b.min(t.elapsed().as_secs_f64());
    }
    b * 1e3
}

fn main() {
    let mut args: Vec<String> = std::env::args().collect();
    let out = record::JsonRecord::from_args(&mut args);
    let case = validate::load_case(Path::new(&args[1])).unwrap();
    let model = build::build(&case);
    let mut parts = model.particles;
    let mut solver = Solver::new(model.params.clone());
    solver.step(&mut parts).unwrap();
    solver.refresh(&mut parts);
    let prm = solver.params.clone();
    let k = prm.kernel();
    let support = k.support();
    let reps = 10;
    let t_nb = best(reps, || {
        let mut nb = std::mem::take(&mut solver.nb);
        nb.update(&mut parts, support, &prm);
        solver.nb = nb;
    });
    let dim = prm.dim;
    let t_sort = best(reps, || {
        tsph_core::neighbours::CellGrid::sort_order(&parts.pos, support, dim)
    });
    let t_grid = best(reps, || {
        tsph_core::neighbours::CellGrid::build(&parts.pos, support, dim)
    });
    let t_nl = best(reps, || {
        let kind = &parts.kind;
        solver
            .nb
            .fluid
            .rebuild(&solver.nb.grid, &parts.pos, support, |i| kind[i].moves())
    });
    println!("ms: sort {t_sort:.1} grid {t_grid:.1} nl {t_nl:.1}");
    // The refresh of a step, piece by piece, from a moved (no longer sorted) state: the
    // positions advanced by dt u (what the step's move does), restored before each repetition.
    let dt = tsph_core::step::choose_dt(&parts, &prm);
    let mut moved = parts.clone();
    for i in 0..moved.len() {
        if moved.kind[i].moves() {
            let v = moved.vel[i];
            moved.pos[i] += v * dt;
        }
    }
    let (mut r_sort, mut r_perm, mut r_grid, mut r_nl, mut r_den) = [f64::INFINITY; 5].into();
    for _ in 0..reps.min(5) {
        let mut p = moved.clone();
        let t = Instant::now();
        let perm = tsph_core::neighbours::CellGrid::sort_order(&p.pos, support, dim);
        r_sort = r_sort.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        p.permute(&perm);
        drop(perm);
        r_perm = r_perm.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        solver.nb.grid = tsph_core::neighbours::CellGrid::build(&p.pos, support, dim);
        r_grid = r_grid.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let kind = &p.kind;
        solver
            .nb
            .fluid
            .rebuild(&solver.nb.grid, &p.pos, support, |i| kind[i].moves());
        r_nl = r_nl.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        tsph_core::step::update_density_and_surface(&mut p, &solver.nb, &prm);
        r_den = r_den.min(t.elapsed().as_secs_f64());
    }
    println!(
        "refresh ms (moved state): sort {:.1} permute {:.1} grid {:.1} nl {:.1} density+surface {:.1}",
        r_sort * 1e3,
        r_perm * 1e3,
        r_grid * 1e3,
        r_nl * 1e3,
        r_den * 1e3
    );
    // The whole refresh as the step runs it (the density summed while the lists are built).
    let mut r_all = f64::INFINITY;
    for _ in 0..reps.min(5) {
        let mut p = moved.clone();
        solver.invalidate();
        let t = Instant::now();
        solver.refresh(&mut p);
        r_all = r_all.min(t.elapsed().as_secs_f64());
    }
    println!(
        "refresh ms (moved state): Solver::refresh {:.1}",
        r_all * 1e3
    );
    solver.invalidate();
    solver.refresh(&mut parts);
    let nb = &solver.nb;
    let ctx = PairContext::of(&parts, &nb.fluid, &k);
    let t_den = best(reps, || ctx.density());
    let t_lc = best(reps, || ctx.laplacian_coefficients());
    let lap = ctx.laplacian_coefficients();
    let t_div = best(reps, || ctx.divergence(&lap, &parts.vel));
    let t_lap = best(reps, || ctx.laplacian_vec_with(&lap, &parts.vel));
    let t_gb = best(reps, || ctx.gradient_b(&lap, &parts.p));
    let two_d = prm.dim == tsph_core::dim::Dim::Two;
    let t_cg = best(reps, || {
        ctx.corrected_gradients(&lap, &parts.p, two_d, |_| true)
    });
    // As the step builds them: only the rows near walls look for wall neighbours.
    let near = nb
        .grid
        .ranges_near(|j| parts.kind[j] == tsph_core::particles::Kind::Wall);
    let t_mk = best(reps, || {
        Markers::build_in(&parts, &nb.grid, &nb.fluid, &k, prm.rho0, &near)
    });
    println!("ms: nb {t_nb:.1} density {t_den:.1} div {t_div:.1} lap_vec {t_lap:.1} grad_b {t_gb:.1} corrected_grad {t_cg:.1} markers {t_mk:.1} lapcoef {t_lc:.1}");
    // Particle shifting as the step runs it: the free-surface zone, then the shifts.
    let t_zone = best(reps, || tsph_core::step::surface_zone(&parts, &nb.fluid));
    let zone = tsph_core::step::surface_zone(&parts, &nb.fluid);
    let t_shift = best(reps, || {
        tsph_core::shifting::shifts(&ctx, &lap, &parts.kind, &parts.vel, &zone, &prm, dt)
    });
    let t_comp = best(reps, || {
        tsph_core::compression::compression_shifts_with(&ctx, &lap, &parts, &prm, |_| {})
    });
    println!(
        "shifting ms: surface zone {t_zone:.1} shifts {t_shift:.1} position correction {t_comp:.1}"
    );
    // The PPE's pieces: one matrix product, one preconditioner application, one hierarchy
    // build, one fine-row mapping (a kept-hierarchy step), one vector pass.
    let markers = Markers::build(&parts, &nb.grid, &nb.fluid, &k, prm.rho0);
    let dt = tsph_core::step::choose_dt(&parts, &prm);
    let div = ctx.divergence(&lap, &parts.vel);
    let sys = PpeSystem::assemble(PpeInputs {
        parts: &parts,
        ctx,
        markers: &markers,
        div_u_star: &div,
        laplacian: lap,
        dt,
        rho0: prm.rho0,
        alpha: prm.alpha,
        compressibility: 0.0,
        gravity: prm.gravity,
        surface_pressure: vec![0.0; parts.len()],
    });
    let n = parts.len();
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
    let mut y = vec![0.0; n];
    let t_spmv = best(reps, || sys.apply(&x, &mut y));
    let opts = MultigridOptions::default();
    let t_build = best(3, || {
        Hierarchy::build(&sys, &parts.pos, prm.dx, prm.dim, opts)
    });
    let hier = Hierarchy::build(&sys, &parts.pos, prm.dx, prm.dim, opts);
    let t_map = best(3, || FineMap::of(&sys, &hier, &parts.pos));
    let mg = Multigrid::new(&sys, &hier, &parts.pos);
    let t_pc = best(reps, || mg.apply(&x, &mut y));
    eprintln!(
        "multigrid levels (rows, fine first): {:?}",
        mg.level_sizes()
    );
    let t_axpy = best(reps, || {
        y.par_iter_mut()
            .zip(x.par_iter())
            .for_each(|(y, x)| *y += 0.5 * x)
    });
    // The memory-bandwidth reference: the matrix values and indices streamed once, vectorised.
    let fl = &nb.fluid;
    let t_stream = best(reps, || {
        let (v, w) = (&sys.fluid_vals, &fl.idx);
        v.par_chunks(1 << 16)
            .zip(w.par_chunks(1 << 16))
            .map(|(c, d)| {
                let mut acc = [0.0f32; 16];
                for (q, e) in c.chunks_exact(16).zip(d.chunks_exact(16)) {
                    for l in 0..16 {
                        acc[l] += q[l] + e[l] as f32;
                    }
                }
                acc.iter().sum::<f32>()
            })
            .sum::<f32>()
    });
    let n_markers = markers.nl.idx.len();
    out.write(
        "ops_bench",
        &args[1],
        serde_json::json!({
            "particles": n,
            "n_fluid": parts.count(tsph_core::particles::Kind::Fluid),
            "repetitions": reps,
            "fluid_pairs_per_particle": nb.fluid.idx.len() as f64 / n as f64,
            "marker_pairs_per_particle": n_markers as f64 / n as f64,
            "ppe_fluid_values": sys.fluid_vals.len(),
            "pass_ms": {
                "sort": t_sort, "grid": t_grid, "neighbour_lists": t_nl,
                "neighbour_update": t_nb, "refresh": r_all * 1e3,
                "refresh_sort": r_sort * 1e3, "refresh_permute": r_perm * 1e3,
                "refresh_grid": r_grid * 1e3, "refresh_lists": r_nl * 1e3,
                "refresh_density_surface": r_den * 1e3,
                "density": t_den, "laplacian_coefficients": t_lc, "divergence": t_div,
                "viscous": t_lap, "gradient_b": t_gb, "corrected_gradient": t_cg,
                "markers": t_mk, "surface_zone": t_zone, "shifts": t_shift,
                "position_correction": t_comp,
                "ppe_product": t_spmv, "preconditioner": t_pc, "hierarchy_build": t_build,
                "fine_map": t_map, "axpy": t_axpy, "stream": t_stream,
            },
        }),
    );
    println!(
        "PPE ms: spmv {t_spmv:.1} precond {t_pc:.1} hierarchy build {t_build:.1} fine map {t_map:.1} axpy {t_axpy:.2}; values+indices streamed ({} MB) {t_stream:.1} (nnz fluid {}, {:.1} per particle)",
        sys.fluid_vals.len() * 8 / 1_000_000,
        sys.fluid_vals.len(),
        sys.fluid_vals.len() as f64 / n as f64
    );
}
