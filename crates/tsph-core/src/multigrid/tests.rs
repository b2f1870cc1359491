//! Tests of the multigrid preconditioner (`mod.rs`).

use super::*;
use crate::boundary::Markers;
use crate::dim::Dim;
use crate::linalg::{bicgstab, bicgstab_with, LinearOperator};
use crate::operators::PairContext;
use crate::params::SolverParams;
use crate::particles::Particles;
use crate::ppe::PpeInputs;
use crate::step::{update_density_and_surface, Neighbourhood};

/// A 2D tank (floor and two side walls, 3 layers) with a jittered water block 24 x 16, and
/// what the PPE assembly needs.
struct Tank {
    parts: Particles,
    nb: Neighbourhood,
    markers: Markers,
    div: Vec<f64>,
    params: SolverParams,
}

fn tank() -> Tank {
    tank_moved(0.0, 0.0)
}

/// The tank with every fluid particle displaced by up to `shift` spacings (a smooth
/// pattern, as after a few steps of flow) and the water lifted by `lift` spacings.
fn tank_moved(shift: f64, lift: f64) -> Tank {
    let dx = 0.01;
    let mut params = SolverParams::defaults(Dim::Two, dx);
    // The alpha the fingerprints of `one_rank_bicgstab_results_are_unchanged_bit_for_bit` were
    // recorded at (the PPE's right-hand side depends on it).
    params.alpha = 0.05;
    let rho0 = params.rho0;
    let mass = rho0 * dx * dx;
    let (nx, nz) = (24, 16);
    let width = nx as f64 * dx;
    let mut parts = Particles::default();
    for k in 0..nz {
        for i in 0..nx {
            let jitter = 0.05 * dx * (((i * 7 + k * 13) % 11) as f64 / 11.0 - 0.5);
            let x = Vec3::new((i as f64 + 0.5) * dx + jitter, 0.0, (k as f64 + 0.5) * dx);
            let (a, b) = (0.4 * i as f64, 0.3 * k as f64);
            let x = x
                + Vec3::new(a.sin() * b.cos(), 0.0, 0.5 * a.cos() * b.sin()) * (shift * dx)
                + Vec3::new(0.0, 0.0, lift * dx);
            parts.push_fluid(x, Vec3::new(0.0, 0.0, -0.1 * x.x), rho0, mass);
        }
    }
    for layer in 0..3 {
        let depth = (layer as f64 + 0.5) * dx;
        for i in -3..nx + 3 {
            let x = Vec3::new((i as f64 + 0.5) * dx, 0.0, -depth);
            let wp = Vec3::new(x.x.clamp(0.0, width), 0.0, 0.0);
            parts.push_wall(x, wp, Vec3::Z, 0, rho0, mass);
        }
        for k in 0..nz + 4 {
            let z = (k as f64 + 0.5) * dx;
            let xl = Vec3::new(-depth, 0.0, z);
            parts.push_wall(xl, Vec3::new(0.0, 0.0, z), Vec3::X, 0, rho0, mass);
            let xr = Vec3::new(width + depth, 0.0, z);
            parts.push_wall(xr, Vec3::new(width, 0.0, z), -Vec3::X, 0, rho0, mass);
        }
    }
    let support = params.kernel().support();
    let nb = Neighbourhood::rebuild(&mut parts, support, &params);
    update_density_and_surface(&mut parts, &nb, &params);
    let kernel = params.kernel();
    let markers = Markers::build(&parts, &nb.grid, &nb.fluid, &kernel, params.rho0);
    let ctx = PairContext::of(&parts, &nb.fluid, &kernel);
    let div = ctx.divergence(&ctx.laplacian_coefficients(), &parts.vel);
    Tank {
        parts,
        nb,
        markers,
        div,
        params,
    }
}

/// The hierarchy of `sys` (the system of tank `t`) with the default options.
fn hierarchy(sys: &PpeSystem, t: &Tank) -> Hierarchy {
    Hierarchy::build(sys, &t.parts.pos, t.params.dx, Dim::Two, Default::default())
}

fn system<'a>(t: &'a Tank, kernel: &'a crate::kernel::Kernel) -> PpeSystem<'a> {
    let ctx = PairContext::of(&t.parts, &t.nb.fluid, kernel);
    PpeSystem::assemble(PpeInputs {
        parts: &t.parts,
        ctx,
        laplacian: ctx.laplacian_coefficients(),
        markers: &t.markers,
        div_u_star: &t.div,
        dt: 1e-3,
        rho0: t.params.rho0,
        alpha: t.params.alpha,
        compressibility: 0.0,
        gravity: t.params.gravity,
        surface_pressure: vec![0.0; t.parts.len()],
    })
}

#[test]
fn the_first_coarse_operator_is_p_transpose_a_p_with_walls_eliminated() {
    let t = tank();
    let kernel = t.params.kernel();
    let sys = system(&t, &kernel);
    let h = hierarchy(&sys, &t);
    let mg = Multigrid::new(&sys, &h, &t.parts.pos);
    let n = sys.rows.len();
    let nc = mg.fine.n_coarse();
    assert!(nc > 40 && nc < n / 3, "{nc} aggregates of {n} rows");
    let v: Vec<f64> = (0..nc)
        .map(|c| ((c * 37 % 101) as f64 / 50.0).sin())
        .collect();
    // P v: fluid rows the aggregate's value, wall rows W P_f v, Dirichlet rows 0.
    let pv: Vec<f64> = (0..n)
        .map(|i| match sys.rows[i] {
            Row::Fluid => v[mg.fine.agg[i] as usize],
            Row::Wall => mg.wall.at(i, &v),
            Row::Dirichlet => 0.0,
        })
        .collect();
    let mut apv = vec![0.0; n];
    sys.apply(&pv, &mut apv);
    let scale = sys.diag.iter().fold(0.0f64, |m, d| m.max(*d));
    let mut walls = 0;
    for (i, y) in apv.iter().enumerate() {
        if sys.rows[i] == Row::Wall {
            assert!(y.abs() < 1e-12, "wall row {i}: {y}");
            walls += 1;
        }
    }
    assert!(walls > 50);
    let mut ptapv = vec![0.0; nc];
    mg.fine.restrict(&apv, &mut ptapv);
    let a1 = &mg.hier.levels[0].a;
    for (c, y) in ptapv.iter().enumerate() {
        let direct = a1.row(c, &v);
        assert!(
            (direct - y).abs() < 1e-5 * scale,
            "row {c}: {direct} vs {y}"
        );
    }
}

#[test]
fn multigrid_solves_the_same_system_in_far_fewer_iterations() {
    let t = tank();
    let kernel = t.params.kernel();
    let sys = system(&t, &kernel);
    let n = sys.rows.len();
    let mut p_jacobi = vec![0.0; n];
    let sj = bicgstab(&sys, &sys.rhs, &mut p_jacobi, 1e-9, 2000);
    let h = hierarchy(&sys, &t);
    let mg = Multigrid::new(&sys, &h, &t.parts.pos);
    let mut p_mg = vec![0.0; n];
    let sm = bicgstab_with(&sys, &mg, &sys.rhs, &mut p_mg, 1e-9, 2000);
    assert!(sj.converged && sm.converged, "{sj:?} {sm:?}");
    assert!(
        3 * sm.iterations < sj.iterations,
        "multigrid {} vs Jacobi {} iterations",
        sm.iterations,
        sj.iterations
    );
    let pmax = p_jacobi.iter().fold(0.0f64, |m, p| m.max(p.abs()));
    assert!(pmax > 10.0);
    for i in 0..n {
        assert!((p_mg[i] - p_jacobi[i]).abs() < 1e-6 * pmax);
    }
}

#[test]
fn the_preconditioner_does_not_depend_on_the_thread_count() {
    let t = tank();
    let kernel = t.params.kernel();
    let sys = system(&t, &kernel);
    let r: Vec<f64> = (0..sys.rows.len())
        .map(|i| (i as f64 * 0.37).cos())
        .collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let h = hierarchy(&sys, &t);
            let mg = Multigrid::new(&sys, &h, &t.parts.pos);
            let mut z = vec![0.0; r.len()];
            mg.apply(&r, &mut z);
            z
        })
    };
    let (z1, z2) = (run(1), run(2));
    assert!(z1.iter().zip(&z2).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(z1.iter().any(|&v| v != 0.0));
}

#[test]
fn a_kept_hierarchy_still_preconditions_after_the_particles_moved() {
    // Moved by 0.05 dx (a few steps of a slow flow).
    let (t0, t1) = (tank(), tank_moved(0.05, 0.0));
    let kernel = t0.params.kernel();
    let (sys0, sys1) = (system(&t0, &kernel), system(&t1, &kernel));
    let (kept, fresh) = (hierarchy(&sys0, &t0), hierarchy(&sys1, &t1));
    // On the configuration of its own build the cell look-up gives the aggregates of the
    // build (the same transfer as Transfer::of).
    let coords = fluid_coords(&sys0, &t0.parts.pos, kept.origin, kept.cell, Dim::Two);
    let (of, _) = Transfer::of(&coords);
    let looked = Transfer::lookup(coords.len(), |i| coords[i], &kept.cells);
    assert_eq!(
        (of.agg, of.off, of.members),
        (looked.agg, looked.off, looked.members)
    );
    // So the map the build returns and a map made afterwards give the same preconditioner.
    let (h0, map0) = Hierarchy::build_mapped(
        &sys0,
        &t0.parts.pos,
        t0.params.dx,
        Dim::Two,
        Default::default(),
    );
    let r: Vec<f64> = (0..sys0.rows.len())
        .map(|i| (i as f64 * 0.37).cos())
        .collect();
    let (mut za, mut zb) = (vec![0.0; r.len()], vec![0.0; r.len()]);
    Multigrid::with_map(&sys0, &h0, map0).apply(&r, &mut za);
    Multigrid::new(&sys0, &h0, &t0.parts.pos).apply(&r, &mut zb);
    assert!(za.iter().zip(&zb).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(za.iter().any(|&v| v != 0.0));
    // After the particles moved: the kept hierarchy still converges to the same pressure,
    // with at most one iteration more than a fresh one and far fewer than Jacobi.
    let n = sys1.rows.len();
    let solve = |h: &Hierarchy| {
        let mg = Multigrid::new(&sys1, h, &t1.parts.pos);
        let mut p = vec![0.0; n];
        let s = bicgstab_with(&sys1, &mg, &sys1.rhs, &mut p, 1e-9, 2000);
        (s, p)
    };
    let ((sk, pk), (sf, pf)) = (solve(&kept), solve(&fresh));
    let mut pj = vec![0.0; n];
    let sj = bicgstab(&sys1, &sys1.rhs, &mut pj, 1e-9, 2000);
    assert!(
        sk.converged && sf.converged && sj.converged,
        "{sk:?} {sf:?} {sj:?}"
    );
    assert!(
        sk.iterations <= sf.iterations + 1 && 3 * sk.iterations < sj.iterations,
        "kept {} fresh {} Jacobi {}",
        sk.iterations,
        sf.iterations,
        sj.iterations
    );
    let pmax = pf.iter().fold(0.0f64, |m, p| m.max(p.abs()));
    assert!(pk.iter().zip(&pf).all(|(a, b)| (a - b).abs() < 1e-6 * pmax));
    // Far beyond a few steps' travel (the water lifted by 4 dx) some fluid rows sit in
    // cells the hierarchy does not have (no coarse correction for them): still a valid
    // preconditioner.
    let t2 = tank_moved(0.0, 4.0);
    let sys2 = system(&t2, &kernel);
    let mg2 = Multigrid::new(&sys2, &kept, &t2.parts.pos);
    let unmapped = (0..sys2.rows.len())
        .filter(|&i| sys2.rows[i] == Row::Fluid && mg2.fine.agg[i] == NONE)
        .count();
    assert!(unmapped > 0, "no fluid row left the kept cells");
    let mut p2 = vec![0.0; sys2.rows.len()];
    let s2 = bicgstab_with(&sys2, &mg2, &sys2.rhs, &mut p2, 1e-9, 2000);
    assert!(s2.converged, "{s2:?}");
    // The displacement was real: the system differs from the one of the build.
    assert!(sys0.rhs.len() == sys1.rhs.len() && sys0.rhs != sys1.rhs);
}

#[test]
fn the_dense_cell_table_finds_what_the_key_search_finds() {
    // Occupied cells: a slab with holes, in Morton order as the hierarchy keeps them.
    let mut coords: Vec<[u32; 3]> = Vec::new();
    for z in 3..9u32 {
        for y in 5..12u32 {
            for x in 2..20u32 {
                if (x * 7 + y * 3 + z) % 5 != 0 {
                    coords.push([x, y, z]);
                }
            }
        }
    }
    coords.sort_by_key(|&c| morton(c));
    let cells = CellIndex::of(&coords);
    assert!(cells.dense.is_some());
    let searched = |c: [u32; 3]| {
        cells
            .keys
            .binary_search(&morton(c))
            .map_or(NONE, |k| k as u32)
    };
    let mut found = 0;
    for z in 0..12u32 {
        for y in 0..15u32 {
            for x in 0..24u32 {
                let c = [x, y, z];
                assert_eq!(cells.find(c), searched(c), "{c:?}");
                found += usize::from(cells.find(c) != NONE);
            }
        }
    }
    assert_eq!(found, coords.len());
    // Two far-apart cells: the box would be mostly empty, so the keys are searched.
    let sparse = CellIndex::of(&[[0, 0, 0], [1000, 1000, 1000]]);
    assert!(sparse.dense.is_none());
    assert_eq!(sparse.find([1000, 1000, 1000]), 1);
    assert_eq!(sparse.find([5, 5, 5]), NONE);
}

/// FNV-1a of the bits of a vector.
fn fingerprint(x: &[f64]) -> u64 {
    x.iter().fold(0xcbf29ce484222325u64, |h, v| {
        (h ^ v.to_bits()).wrapping_mul(0x100000001b3)
    })
}

/// The one-rank BiCGSTAB (Jacobi and multigrid) on the tank's PPE gives the bits it gave before
/// its reductions went through `linalg::Reductions` (the fingerprints were recorded then).
#[test]
fn one_rank_bicgstab_results_are_unchanged_bit_for_bit() {
    let t = tank();
    let kernel = t.params.kernel();
    let sys = system(&t, &kernel);
    let mut xj = vec![0.0; sys.rows.len()];
    let sj = bicgstab(&sys, &sys.rhs, &mut xj, 1e-9, 500);
    let h = hierarchy(&sys, &t);
    let mg = Multigrid::new(&sys, &h, &t.parts.pos);
    let mut xm = vec![0.0; sys.rows.len()];
    let sm = bicgstab_with(&sys, &mg, &sys.rhs, &mut xm, 1e-9, 500);
    let got = (
        sj.iterations,
        sj.residual.to_bits(),
        fingerprint(&xj),
        sm.iterations,
        sm.residual.to_bits(),
        fingerprint(&xm),
    );
    assert!(sj.converged && sm.converged);
    assert_eq!(
        got,
        (
            47,
            4469336714300968052,
            4629440143241783821,
            9,
            4472100303838872597,
            15116771395735261521
        )
    );
}
