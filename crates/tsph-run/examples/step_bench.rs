//! Step throughput of one case without Python (for profiling with perf and for comparing
//! solver changes): `cargo run --release -p tsph-run --example step_bench -- CASE.toml [STEPS]
//! [WARMUP]`. Prints one line per timed step and a summary with the phase split, the PPE
//! iterations, the peak RSS per particle and a digest of the final state. The cases of `tsunamisph bench` are written by
//! `python -c "from tsunamisph.bench import write_case; ..."` (docs/performance.md).
//! `TSPH_POOL=1` runs the steps inside `install` of a 2-thread pool instead of from the main
//! thread (the slower way, see `tsph_run::runner::run_with_threads`). `--json FILE` appends the
//! summary as one JSON line (`record`; docs/performance/step.md, ppe.md).
mod record;

use std::path::Path;
use std::time::Instant;
use tsph_core::boundary::Markers;
use tsph_core::particles::{Kind, Particles};
use tsph_core::step::{PhaseTiming, Solver, StepDetail};
use tsph_run::{build, validate};

fn main() {
    if std::env::var("TSPH_POOL").is_ok() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(bench);
    } else {
        bench();
    }
}

fn bench() {
    let mut args: Vec<String> = std::env::args().collect();
    let out = record::JsonRecord::from_args(&mut args);
    let case = validate::load_case(Path::new(&args[1])).unwrap_or_else(|e| panic!("{e}"));
    let steps: usize = args.get(2).map_or(5, |s| s.parse().expect("STEPS"));
    let warmup: usize = args.get(3).map_or(2, |s| s.parse().expect("WARMUP"));
    let model = build::build(&case);
    let mut parts = model.particles;
    let n = parts.len();
    println!(
        "particles {n} (fluid {}, wall {})",
        parts.count(Kind::Fluid),
        parts.count(Kind::Wall)
    );
    let mut solver = Solver::new(model.params.clone());
    let mut total = PhaseTiming::default();
    let mut detail = StepDetail::default();
    let (mut wall, mut iters, mut builds) = (0.0, 0usize, 0usize);
    for k in 0..warmup + steps {
        let t0 = Instant::now();
        let st = solver.step(&mut parts).unwrap_or_else(|e| panic!("{e:?}"));
        let sec = t0.elapsed().as_secs_f64();
        println!(
            "step {k}: {sec:.3} s, dt {:.3e}, PPE {} it (res {:.1e}{}), nb {:.3} ops {:.3} asm {:.3} ppe {:.3}",
            st.dt,
            st.ppe.iterations,
            st.ppe.residual,
            if st.ppe_hierarchy_built { ", built" } else { "" },
            st.timing.neighbours,
            st.timing.operators,
            st.timing.assembly,
            st.timing.ppe
        );
        if k >= warmup {
            total += st.timing;
            detail += st.detail;
            wall += sec;
            iters += st.ppe.iterations;
            builds += st.ppe_hierarchy_built as usize;
        }
    }
    let s = steps as f64;
    let peak = tsph_io::memory::peak_memory_bytes().unwrap_or(0) as f64 / n as f64;
    println!(
        "summary: {:.3} s/step, {:.4} M particle-steps/s, PPE {:.1} it, split nb {:.3} ops {:.3} asm {:.3} ppe {:.3} s/step, peak RSS {:.0} B/particle",
        wall / s,
        n as f64 * s / wall / 1e6,
        iters as f64 / s,
        total.neighbours / s,
        total.operators / s,
        total.assembly / s,
        total.ppe / s,
        peak
    );
    let d = detail;
    println!(
        "detail s/step: refresh {:.3} markers {:.3} L_ij {:.3} predictor {:.3} mirror+div {:.3} assembly {:.3} PPE {:.3} corrector {:.3} wall-limit {:.3} move+eject {:.3} | non-PPE {:.3}",
        d.refresh / s,
        d.markers / s,
        d.laplacian_coefficients / s,
        d.predictor / s,
        d.mirror_divergence / s,
        d.assembly / s,
        d.ppe / s,
        d.corrector / s,
        d.wall_limit / s,
        d.move_eject / s,
        (d.refresh + d.markers + d.laplacian_coefficients + d.predictor + d.mirror_divergence + d.corrector + d.wall_limit + d.move_eject) / s,
    );
    // The largest per-particle arrays of a step (docs/performance.md, byte budget), after the
    // peak was read: the markers are rebuilt here for their size.
    let kernel = solver.params.kernel();
    let markers = Markers::build(
        &parts,
        &solver.nb.grid,
        &solver.nb.fluid,
        &kernel,
        solver.params.rho0,
    );
    let per = |b: usize| b as f64 / n as f64;
    // Wall particles at the end: all, those whose marker has fluid neighbours (the wall is in
    // some fluid neighbour list and its marker scan found fluid) and those whose marker is wet
    // (a PPE row of their own; the others are Dirichlet rows).
    let walls = parts.count(Kind::Wall);
    let scanned = (0..n)
        .filter(|&d| markers.nl.off[d + 1] > markers.nl.off[d])
        .count();
    let wet = (0..n)
        .filter(|&d| parts.kind[d] == Kind::Wall && markers.is_wet(d))
        .count();
    println!("walls at the end: {walls}, marker with fluid neighbours {scanned}, wet {wet}");
    println!(
        "memory: particles {} B, fluid neighbour lists {:.0} B ({:.1} pairs), markers {:.0} B ({:.1} pairs) per particle",
        Particles::bytes_per_particle(),
        per(solver.nb.fluid.bytes()),
        per(solver.nb.fluid.idx.len()),
        per(markers.bytes()),
        per(markers.nl.idx.len()),
    );
    // A digest of the final state (the bits of positions, velocities and pressures, in particle
    // order): equal digests = identical results, for A/B runs of a change meant to be exact.
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for i in 0..n {
        let (x, u) = (parts.pos[i], parts.vel[i]);
        for v in [x.x, x.y, x.z, u.x, u.y, u.z, parts.p[i]] {
            v.to_bits().hash(&mut h);
        }
    }
    println!("state digest: {:016x}", h.finish());
    out.write(
        "step_bench",
        &args[1],
        serde_json::json!({
            "particles": n,
            "n_fluid": parts.count(Kind::Fluid),
            "steps": steps,
            "warmup": warmup,
            "seconds_per_step": wall / s,
            "particle_steps_per_second": n as f64 * s / wall,
            "ppe_iterations_mean": iters as f64 / s,
            "hierarchy_builds": builds,
            "simulated_seconds": solver.time,
            "phase_seconds_per_step": {
                "neighbours": total.neighbours / s, "operators": total.operators / s,
                "assembly": total.assembly / s, "ppe": total.ppe / s,
            },
            "detail_seconds_per_step": {
                "refresh": d.refresh / s, "markers": d.markers / s,
                "laplacian_coefficients": d.laplacian_coefficients / s,
                "predictor": d.predictor / s, "mirror_divergence": d.mirror_divergence / s,
                "assembly": d.assembly / s, "ppe": d.ppe / s, "corrector": d.corrector / s,
                "wall_limit": d.wall_limit / s, "move_eject": d.move_eject / s,
            },
            "bytes_per_particle": peak,
            "fluid_pairs_per_particle": per(solver.nb.fluid.idx.len()),
            "marker_pairs_per_particle": per(markers.nl.idx.len()),
            "walls_end": walls, "walls_marker_with_fluid_end": scanned, "walls_wet_end": wet,
            "state_digest": format!("{:016x}", h.finish()),
        }),
    );
}
