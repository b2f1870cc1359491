//! The tangential wall condition (`numerics.wall_velocity`) acts through the viscous term only:
//! the PPE's divergence always takes the slip mirror (tsph-core step.rs, step 5). Without
//! viscosity, no-slip and slip walls must therefore give the same run, bit for bit.
mod common;

use tsph_core::params::WallVelocity;

fn run(mode: WallVelocity, nu: f64, t_end: f64, tag: &str) -> tsph_io::Table {
    let mut c = common::case("dam_break_2d.toml", Some(0.0073), Some(t_end));
    c.physics.nu = nu;
    c.numerics.wall_velocity = mode;
    let dir = common::tmpdir(tag);
    let s = tsph_run::runner::run(&c, &dir, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    tsph_io::Table::read_csv(&dir.join("steps.csv")).unwrap()
}

#[test]
fn without_viscosity_the_tangential_wall_condition_changes_nothing() {
    let no_slip = run(WallVelocity::NoSlip, 0.0, 0.3, "wall-no-slip");
    let slip = run(WallVelocity::Slip, 0.0, 0.3, "wall-slip");
    // The front has run along the floor by then (the case's 0.3 s: about 2 column widths).
    assert!(no_slip.rows.len() > 50, "{} steps", no_slip.rows.len());
    let u = no_slip.columns.iter().position(|c| c == "u_max").unwrap();
    assert!(
        no_slip.rows.last().unwrap()[u] > 1.0,
        "the water did not move"
    );
    assert_eq!(no_slip.columns, slip.columns);
    assert_eq!(no_slip.rows.len(), slip.rows.len());
    for (a, b) in no_slip.rows.iter().zip(&slip.rows) {
        // Wall-clock columns aside, every figure of every step is the same.
        for (k, name) in no_slip.columns.iter().enumerate() {
            if !name.contains("seconds") && !name.starts_with("t_") {
                assert_eq!(a[k].to_bits(), b[k].to_bits(), "{name} at step {}", a[0]);
            }
        }
    }
}

#[test]
fn with_viscosity_the_tangential_wall_condition_acts() {
    // The viscous term still sees the no-slip ghost: a viscous surge along the floor differs.
    let nu = 1e-3;
    let no_slip = run(WallVelocity::NoSlip, nu, 0.1, "wall-no-slip-nu");
    let slip = run(WallVelocity::Slip, nu, 0.1, "wall-slip-nu");
    let ke = no_slip
        .columns
        .iter()
        .position(|c| c == "kinetic_energy")
        .unwrap();
    let (a, b) = (
        no_slip.rows.last().unwrap()[ke],
        slip.rows.last().unwrap()[ke],
    );
    assert!(a < b, "kinetic energy no-slip {a} J/m against slip {b} J/m");
}
