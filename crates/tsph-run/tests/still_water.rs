//! Still water in a 2D tank: hydrostatic bottom pressure, particles at rest, volume conserved.
mod common;

#[test]
fn still_water_2d_is_hydrostatic() {
    let case = common::case("still_water_2d.toml", None, Some(2.0));
    let dir = common::tmpdir("still2d");
    let s = tsph_run::runner::run(&case, &dir, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    let rho_g_h = 1000.0 * 9.81 * 0.5;
    // Mean floor pressure over the last second.
    let p: Vec<f64> = common::probe(&dir, "p_bottom")
        .into_iter()
        .filter(|(t, _)| *t > 1.0)
        .map(|(_, v)| v)
        .collect();
    let mean = p.iter().sum::<f64>() / p.len() as f64;
    eprintln!(
        "floor pressure {mean:.1} Pa vs rho0 g H = {rho_g_h:.1} Pa; volume drift {:.2e}",
        s.volume_drift
    );
    let p_error = (mean - rho_g_h) / rho_g_h;
    // The level stays at 0.5 m within half a spacing.
    let lv: Vec<f64> = common::probe(&dir, "level_mid")
        .into_iter()
        .map(|(_, v)| v)
        .collect();
    let level = *lv.last().unwrap();
    eprintln!("level {level:.4} m");
    // Particles stay put: over the 2 s, mean displacement of the fluid below 0.05 dx and every
    // particle within 0.25 dx (the measured figures: the still_water_tests table of
    // docs/validation/still-water.md; why the tank stays at rest: its "Decisions").
    let snaps = common::snapshots(&dir);
    let first = tsph_io::vtu::read_snapshot_arrays(&snaps[0]).unwrap();
    let last = tsph_io::vtu::read_snapshot_arrays(snaps.last().unwrap()).unwrap();
    assert!(last.time >= 2.0 - 1e-9, "last snapshot at {} s", last.time);
    let start: std::collections::HashMap<u64, [f64; 3]> = first
        .id
        .iter()
        .zip(&first.points)
        .map(|(i, p)| (*i, *p))
        .collect();
    let (mut sum, mut worst, mut n) = (0.0, 0.0f64, 0);
    for ((id, p), k) in last.id.iter().zip(&last.points).zip(&last.kind) {
        if *k == 0 {
            let q = start[id];
            let d = ((p[0] - q[0]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            sum += d;
            worst = worst.max(d);
            n += 1;
        }
    }
    let mean = sum / n as f64;
    eprintln!("fluid displacement mean {mean:.5} m, largest {worst:.5} m");
    let dx = case.spacing;
    let (p_tol, level_tol, drift_tol, mean_tol, worst_tol) = (0.02, 0.5, 0.01, 0.05, 0.25);
    common::save_results(
        "still_water_tests",
        "still_water_2d_is_hydrostatic",
        serde_json::json!({
            "file": "still_water.rs", "end_time": last.time, "dx": dx,
            "floor_p_error": p_error, "level_error_dx": (level - 0.5) / dx,
            "volume_drift": s.volume_drift, "n_removed": s.n_removed,
            "mean_displacement_dx": mean / dx, "largest_displacement_dx": worst / dx,
            "tolerance": {"floor_p": p_tol, "level_dx": level_tol, "volume_drift": drift_tol,
                          "mean_displacement_dx": mean_tol,
                          "largest_displacement_dx": worst_tol},
        }),
    );
    assert!(p_error.abs() < p_tol, "floor pressure {mean} vs {rho_g_h}");
    assert!((level - 0.5).abs() < level_tol * dx, "level {level}");
    assert!(
        s.volume_drift.abs() < drift_tol,
        "volume drift {}",
        s.volume_drift
    );
    assert_eq!(s.n_removed, 0);
    assert!(mean < mean_tol * dx, "mean displacement {mean}");
    assert!(worst < worst_tol * dx, "largest displacement {worst}");
    let _ = std::fs::remove_dir_all(&dir);
}
