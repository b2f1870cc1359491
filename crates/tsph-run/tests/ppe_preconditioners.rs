//! The two PPE preconditioners solve the same equations: 15 steps of the 3D dam break with a box
//! (cases/spheric_test2.toml at dx = 0.06 m, walls, free surface, obstacle) with Jacobi and
//! with multigrid, both to a 1e-9 relative residual, give the same pressures (measured: at most
//! 1.4e-6 Pa apart), and the multigrid needs several times fewer BiCGSTAB iterations (measured:
//! 114 against 566).
mod common;

use tsph_core::params::PpePreconditioner;
use tsph_core::step::Solver;
use tsph_run::build;

/// (pressures by particle id, BiCGSTAB iterations summed) after `steps` steps.
fn run(pre: PpePreconditioner, steps: usize) -> (Vec<(u64, f64)>, usize) {
    let case = common::case("spheric_test2.toml", Some(0.06), None);
    let model = build::build(&case);
    let mut parts = model.particles;
    let mut params = model.params.clone();
    params.ppe_preconditioner = pre;
    params.ppe_tolerance = 1e-9;
    let mut solver = Solver::new(params);
    let mut iterations = 0;
    for _ in 0..steps {
        let st = solver.step(&mut parts).expect("a stable step");
        assert!(st.ppe.converged, "{pre:?}: {:?}", st.ppe);
        iterations += st.ppe.iterations;
    }
    let mut p: Vec<(u64, f64)> = (0..parts.len())
        .map(|i| (parts.id[i], parts.p[i]))
        .collect();
    p.sort_by_key(|e| e.0);
    (p, iterations)
}

#[test]
fn jacobi_and_multigrid_give_the_same_pressure() {
    let steps = 15;
    let (pj, itj) = run(PpePreconditioner::Jacobi, steps);
    let (pm, itm) = run(PpePreconditioner::Multigrid, steps);
    eprintln!("BiCGSTAB iterations over {steps} steps: Jacobi {itj}, multigrid {itm}");
    assert!(3 * itm < itj, "multigrid {itm} vs Jacobi {itj} iterations");
    let rho_g_h = 1000.0 * 9.81 * 0.55;
    let max_diff = pj
        .iter()
        .zip(&pm)
        .map(|(a, b)| {
            assert_eq!(a.0, b.0);
            (a.1 - b.1).abs()
        })
        .fold(0.0, f64::max);
    eprintln!("largest pressure difference {max_diff:.3e} Pa");
    assert!(max_diff < 1e-4 * rho_g_h, "{max_diff} Pa");
}

#[test]
fn an_unconverged_multigrid_solve_is_continued_with_jacobi() {
    let case = common::case("spheric_test2.toml", Some(0.06), None);
    let model = build::build(&case);
    let mut parts = model.particles;
    let mut params = model.params.clone();
    params.ppe_tolerance = 1e-14;
    params.ppe_max_iterations = 4;
    let mut solver = Solver::new(params);
    let st = solver
        .step(&mut parts)
        .expect("a small residual is not a blow-up");
    assert!(!st.ppe.converged);
    // Four multigrid iterations, then four Jacobi ones.
    assert_eq!(st.ppe.iterations, 8, "{:?}", st.ppe);
    assert!(st.ppe.residual < 1e-2, "{:?}", st.ppe);
}

/// BiCGSTAB iterations summed over steps 5..steps of the dam break with a box, with the
/// extrapolated start (`extrapolate`) or with p^n itself (the rate zeroed before every step);
/// also checks that the rate the solver keeps is the pressure change of the step over dt,
/// particle by particle through the re-sorting.
fn extrapolation_run(extrapolate: bool, steps: usize) -> usize {
    let case = common::case("spheric_test2.toml", Some(0.06), None);
    let model = build::build(&case);
    let mut parts = model.particles;
    let mut solver = Solver::new(model.params.clone());
    let mut iterations = 0;
    for s in 0..steps {
        if !extrapolate {
            parts.p_rate.iter_mut().for_each(|r| *r = 0.0);
        }
        let before: std::collections::HashMap<u64, f64> = parts
            .id
            .iter()
            .copied()
            .zip(parts.p.iter().copied())
            .collect();
        let st = solver.step(&mut parts).expect("a stable step");
        if s >= 5 {
            iterations += st.ppe.iterations;
        }
        let mut checked = 0;
        for i in 0..parts.len() {
            let (old, new) = (before[&parts.id[i]], parts.p[i]);
            let want = if s == 0 || old == 0.0 || new == 0.0 {
                0.0
            } else {
                (new - old) / st.dt
            };
            assert_eq!(parts.p_rate[i], want, "step {s}, particle {}", parts.id[i]);
            checked += usize::from(want != 0.0);
        }
        assert!(s == 0 || checked > 1000, "step {s}: only {checked} rates");
    }
    iterations
}

#[test]
fn the_extrapolated_start_saves_iterations() {
    let steps = 30;
    let with = extrapolation_run(true, steps);
    let without = extrapolation_run(false, steps);
    eprintln!(
        "BiCGSTAB iterations, steps 5-{steps}: extrapolated start {with}, p^n start {without}"
    );
    assert!(with < without, "{with} vs {without}");
}
