//! A closed tank (`tank.walls` with `z_max`, the roof) and the energy and momentum columns of
//! steps.csv on still water.
mod common;

use tsph_core::particles::Kind;
use tsph_run::validate;

/// cases/still_water_2d.toml (1.0 m x 0.8 m tank, water 0.5 m deep) with the given walls.
fn still_water(walls: &str, end_time: f64) -> tsph_run::case::Case {
    let path = common::repo().join("cases/still_water_2d.toml");
    let text = std::fs::read_to_string(&path).unwrap().replace(
        r#"walls = ["x_min", "x_max", "z_min"]"#,
        &format!("walls = {walls}"),
    );
    assert!(text.contains(walls), "the case's walls line changed");
    let mut c =
        validate::parse_case(&text, "still_water_2d.toml").unwrap_or_else(|e| panic!("{e}"));
    validate::apply_overrides(&mut c, "still_water_2d.toml", None, Some(end_time)).unwrap();
    c
}

#[test]
fn z_max_is_a_roof_of_wall_particles() {
    let top = 0.8;
    let roof = |walls: &str| {
        let m = tsph_run::build::build(&still_water(walls, 0.1));
        let p = &m.particles;
        (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Wall && p.pos[i].z > top)
            .map(|i| (p.pos[i], p.wall_point[i], p.normal[i]))
            .collect::<Vec<_>>()
    };
    assert!(roof(r#"["x_min", "x_max", "z_min"]"#).is_empty());
    let closed = roof(r#"["x_min", "x_max", "z_min", "z_max"]"#);
    // 3 layers (2h = 2.6 dx) over the 50 columns of the tank and the corner blocks.
    assert!(closed.len() >= 3 * 50, "{} roof particles", closed.len());
    for (x, wp, n) in closed {
        assert!((wp.z - top).abs() < 1e-12, "wall point {wp:?} of {x:?}");
        if x.x > 0.0 && x.x < 1.0 {
            assert!((n.z + 1.0).abs() < 1e-12, "normal {n:?} of {x:?}");
        }
    }
}

#[test]
fn still_water_in_a_closed_tank_holds_its_weight_and_energy() {
    let case = still_water(r#"["x_min", "x_max", "z_min", "z_max"]"#, 0.3);
    let dir = common::tmpdir("closed-still");
    let s = tsph_run::runner::run(&case, &dir, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    let t = tsph_io::Table::read_csv(&dir.join("steps.csv")).unwrap();
    let col = |name: &str| {
        let k = t.columns.iter().position(|c| c == name).unwrap();
        t.rows.iter().map(|r| r[k]).collect::<Vec<f64>>()
    };
    let (mass, fz, fx) = (col("fluid_mass"), col("wall_force_z"), col("wall_force_x"));
    let (ke, pe, pz, time, dt) = (
        col("kinetic_energy"),
        col("potential_energy"),
        col("momentum_z"),
        col("time"),
        col("dt"),
    );
    let weight = mass[0] * 9.81;
    // 1.0 m x 0.5 m of water: M = 500 kg per metre (the lattice mass is rho0 / sum W).
    assert!((mass[0] - 500.0).abs() < 5.0, "fluid mass {}", mass[0]);
    // Potential energy M g H / 2 from the floor (the datum z = 0).
    assert!(
        (pe[0] - weight * 0.25).abs() < 0.01 * weight * 0.25,
        "PE {} vs {}",
        pe[0],
        weight * 0.25
    );
    for k in 0..t.rows.len() {
        // The floor holds the water (measured: 0.99-1.012 M g), the side walls cancel up to
        // the rounding-level asymmetry of the mirror-image particles, which the flow amplifies
        // (measured, max |F_x| / M g: 7e-12 to 0.3 s and 7e-8 to 2 s without the position
        // correction, 4e-9 and 7e-8 with it; one side wall alone carries 0.25 M g).
        assert!(
            (fz[k] / weight + 1.0).abs() < 0.03,
            "step {k}: wall force z {} of M g",
            fz[k] / weight
        );
        assert!(
            fx[k].abs() < 1e-7 * weight,
            "step {k}: wall force x {}",
            fx[k]
        );
        // At rest once the lattice has settled (the first 0.05 s): the momentum of a 1 mm/s
        // mean speed at most; the energy within 2e-4 of M g H / 2 throughout. The start is a
        // lattice, not the discrete equilibrium: the density-error term settles the rows under
        // the surface (their kernel support is cut, rho = 0.99 rho0) within its relaxation
        // time dt / alpha (measured at the default step: P_z = -0.59 kg m/s at step 0, -0.04 by
        // step 7), a settling the centre-of-mass check after the loop bounds.
        if time[k] > 0.05 {
            assert!(
                pz[k].abs() < mass[0] * 1e-3,
                "step {k}: momentum z {}",
                pz[k]
            );
        }
        let de = ke[k] + pe[k] - pe[0];
        assert!(
            de.abs() < 2e-4 * weight * 0.25,
            "step {k}: energy change {de} J"
        );
    }
    // The centre of mass moves by int P_z dt / M: the still water settles by a fraction of a
    // millimetre (at most 0.01 dx; measured 0.001 dx at the default step).
    let settled: f64 = pz.iter().zip(&dt).map(|(p, d)| p * d).sum::<f64>() / mass[0];
    assert!(
        settled.abs() < 0.01 * case.spacing,
        "the centre of mass moved {settled} m"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
