//! Single operator passes of one case, each timed as the best of 10 (robust on a shared
//! machine; run it with RAYON_NUM_THREADS=1 for per-core figures): `cargo run --release -p
//! tsph-run --example ops_bench -- CASE.toml`. The state is the one after one step.
use std::path::Path;
use std::time::Instant;
use tsph_core::boundary::Markers;
use tsph_core::operators::PairContext;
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
    let args: Vec<String> = std::env::args().collect();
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
    let t_div = best(reps, || ctx.divergence(&parts.vel));
    let t_lc = best(reps, || ctx.laplacian_coefficients());
    let lap = ctx.laplacian_coefficients();
    let t_lap = best(reps, || ctx.laplacian_vec_with(&lap, &parts.vel));
    let t_gb = best(reps, || ctx.gradient_b(&parts.p));
    let t_mk = best(reps, || Markers::build(&parts, &nb.grid, &nb.fluid, &k));
    println!("ms: nb {t_nb:.1} density {t_den:.1} div {t_div:.1} lap_vec {t_lap:.1} grad_b {t_gb:.1} markers {t_mk:.1} lapcoef {t_lc:.1}");
}
