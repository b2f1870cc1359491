//! A case referencing a prepared model: the test writes a tiny model folder itself (a floor of
//! 3 particle layers, one box building, a water block resting on the floor, as `tsunamisph
//! prepare` would write them), runs still water in it, and checks that no water leaks through
//! the floor or into the building and that the floor pressure is hydrostatic. It also checks
//! that a broken model is refused with one clear message.
mod common;

use common::{read_rows, write_f64, ModelArrays};
use std::path::Path;
use tsph_run::validate;

/// 14 layers of water (H / DX): at 7 layers the floor pressure is resolution-bound, outside the
/// 2 % of the still-water target (issue 2) that the test asserts (docs/validation/still-water.md,
/// "Decisions"; the measured figures are its still_water_tests table).
const DX: f64 = 0.025;
/// Floor surface z = 0; the floor spans x, y in [-LAT, L + LAT] (under the tank walls too).
const LX: f64 = 0.8;
const LY: f64 = 0.5;
const LAT: f64 = 0.15;
/// Building: x in [0.5, 0.7], y in [0.15, 0.35], z from the floor to 0.5 m.
const B_MIN: [f64; 3] = [0.5, 0.15, 0.0];
const B_MAX: [f64; 3] = [0.7, 0.35, 0.5];
/// Water depth (m).
const H: f64 = 0.35;

fn c(i: i64) -> f64 {
    (i as f64 + 0.5) * DX
}

fn in_building(x: [f64; 3]) -> bool {
    (0..3).all(|a| x[a] > B_MIN[a] && x[a] < B_MAX[a])
}

/// Write the model folder; returns (n_boundary, n_fluid).
fn write_model(dir: &Path, spacing: f64) -> (usize, usize) {
    let n = |v: f64| (v / DX).round() as i64;
    let mut m = ModelArrays::default();
    // Floor: 3 layers below z = 0, body 0 "terrain".
    for k in -3..0 {
        for j in n(-LAT)..n(LY + LAT) {
            for i in n(-LAT)..n(LX + LAT) {
                let x = [c(i), c(j), c(k)];
                if in_building([x[0], x[1], 0.5 * DX]) {
                    continue; // the building's sites (it reaches below the floor)
                }
                m.push_wall(x, [x[0], x[1], 0.0], [0.0, 0.0, 1.0], 0);
            }
        }
    }
    // Building, body 1 (common::ModelArrays::push_box_building).
    m.push_box_building(B_MIN, B_MAX, DX, 1);
    // Water: the tank interior up to H, outside the building, at rest.
    for k in 0..n(H) {
        for j in 0..n(LY) {
            for i in 0..n(LX) {
                let x = [c(i), c(j), c(k)];
                if !in_building(x) {
                    m.fluid.push(x);
                }
            }
        }
    }
    let json = serde_json::json!({
        "crs": "EPSG:6677", "origin": [0.0, 0.0, 0.0], "spacing": spacing, "layers": 3,
        "bounds": [[-LAT, -LAT, -3.0 * DX], [LX + LAT, LY + LAT, B_MAX[2]]],
        "bodies": [
            {"id": 0, "name": "terrain", "kind": "terrain"},
            {"id": 1, "name": "bldg-000001", "kind": "building", "height": 0.5,
             "ground": 0.0, "base": -0.15, "top": 0.5}
        ]
    });
    common::write_model_folder(dir, &m, json);
    (m.pos.len(), m.fluid.len())
}

/// The case, next to the model folder `prep/` (relative path).
fn case_text(end_time: f64) -> String {
    format!(
        r#"
name = "model-still-water"
dimension = 3
spacing = {DX}
end_time = {end_time}
output_interval = 0.25

[model]
path = "prep"
fluid = true

[tank]
min = [0.0, 0.0, 0.0]
max = [{LX}, {LY}, 0.6]
walls = ["x_min", "x_max", "y_min", "y_max"]

[loads]
patch_area = 0.01
window = 0.1

[[probe]]
type = "pressure"
name = "p_floor"
position = [0.2, 0.25, {z}]

[[probe]]
type = "force"
name = "f_bldg"
body = "bldg-000001"
"#,
        z = DX
    )
}

#[test]
fn model_walls_hold_still_water() {
    let root = common::tmpdir("modelwalls");
    let (nb, nf) = write_model(&root.join("prep"), DX);
    let case_path = root.join("case.toml");
    std::fs::write(&case_path, case_text(1.0)).unwrap();
    let case = validate::load_case(&case_path).unwrap_or_else(|e| panic!("{e}"));
    // The relative model path is stored absolute (the run folder's case.toml finds it).
    let stored = case.model.as_ref().unwrap().path.clone().unwrap();
    assert!(Path::new(&stored).is_absolute(), "{stored}");

    let model = tsph_run::build::build(&case);
    assert_eq!(model.body_names[1], "terrain");
    assert_eq!(model.body_names[2], "bldg-000001");
    let n_tank = model.particles.len() - nb - nf;
    eprintln!("model: {nb} boundary, {nf} fluid, {n_tank} tank-wall particles");

    let out = root.join("run");
    let t0 = std::time::Instant::now();
    let s = tsph_run::runner::run(&case, &out, false, &mut ()).unwrap();
    eprintln!(
        "run: {} steps in {:.1} s, status {}",
        s.steps,
        t0.elapsed().as_secs_f64(),
        s.status
    );
    assert_eq!(s.status, "completed", "{}", s.message);
    assert_eq!(s.n_removed, 0);
    assert_eq!(s.n_fluid, nf);

    // No leak: every fluid particle above the floor surface and outside the building.
    let snaps = common::snapshots(&out);
    let last = tsph_io::vtu::read_snapshot_arrays(snaps.last().unwrap()).unwrap();
    let (mut below, mut inside, mut zmin) = (0, 0, f64::INFINITY);
    for (p, k) in last.points.iter().zip(&last.kind) {
        if *k == 0 {
            zmin = zmin.min(p[2]);
            below += (p[2] < 0.0) as usize;
            inside += in_building(*p) as usize;
        }
    }
    eprintln!("leak check: {below} below the floor, {inside} inside the building, lowest fluid z = {zmin:.4} m");

    // Hydrostatic floor pressure: mean over the last 0.4 s vs rho0 g (H - z_probe).
    let expect = 1000.0 * 9.81 * (H - DX);
    let p: Vec<f64> = common::probe(&out, "p_floor")
        .into_iter()
        .filter(|(t, _)| *t > 0.6)
        .map(|(_, v)| v)
        .collect();
    let mean = p.iter().sum::<f64>() / p.len() as f64;
    eprintln!(
        "floor pressure {mean:.1} Pa vs rho0 g (H - z) = {expect:.1} Pa ({:+.2} %); volume drift {:.2e}",
        100.0 * (mean - expect) / expect,
        s.volume_drift
    );
    // The force probe on the model building reads something (water pushes on its walls).
    let fx = common::probe(&out, "f_bldg_fx");
    assert!(fx.iter().all(|(_, v)| v.is_finite()));
    // Building loads: patches of 0.1 m x 0.1 m from the ground (model.json "ground" = 0, no
    // land grid); the most loaded one is a lowest-row patch, whose window mean is the mean
    // hydrostatic pressure of its piece of wall, rho0 g (H - 0.05 m).
    let text = std::fs::read_to_string(out.join("hazard/buildings.csv")).unwrap();
    let mut lines = text.lines().map(|l| l.split(',').collect::<Vec<_>>());
    let (head, row) = (lines.next().unwrap(), lines.next().unwrap());
    let col = |name: &str| -> f64 {
        row[head.iter().position(|h| *h == name).unwrap()]
            .parse()
            .unwrap()
    };
    let want = 1000.0 * 9.81 * (H - 0.05);
    let p = col("max_pressure_pa");
    eprintln!(
        "filtered patch pressure {p:.1} Pa at z = {:.3} m vs {want:.1} Pa; raw {:.1} Pa",
        col("z_max_pressure_m"),
        col("max_pressure_raw_pa")
    );
    let (p_tol, patch_tol) = (0.02, 0.01);
    common::save_results(
        "still_water_tests",
        "model_walls_hold_still_water",
        serde_json::json!({
            "file": "model_walls.rs", "end_time": s.simulated_seconds, "dx": DX,
            "water_layers": (H / DX).round(), "below_floor": below, "inside_building": inside,
            "floor_p_error": (mean - expect) / expect, "patch_p_error": (p - want) / want,
            "volume_drift": s.volume_drift,
            "tolerance": {"floor_p": p_tol, "patch_p": patch_tol},
        }),
    );
    assert_eq!(below, 0, "fluid below the floor (lowest z {zmin})");
    assert_eq!(inside, 0, "fluid inside the building");
    assert!(
        (mean - expect).abs() < p_tol * expect,
        "floor pressure {mean} vs {expect}"
    );
    assert!((p - want).abs() < patch_tol * want, "{p} vs {want}");
    assert!((col("z_max_pressure_m") - 0.05).abs() < 1e-9);
    assert!(col("max_pressure_raw_pa") >= p);
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn broken_models_are_refused_with_one_message() {
    let root = common::tmpdir("modelbad");
    let case_path = root.join("case.toml");
    std::fs::write(&case_path, case_text(0.1)).unwrap();
    // Missing folder.
    let e = validate::load_case(&case_path).unwrap_err();
    assert_eq!(e.field, "model.path", "{e}");
    assert!(e.message.contains("does not exist"), "{e}");

    // Spacing mismatch: both spacings named.
    write_model(&root.join("prep"), 0.1);
    let e = validate::load_case(&case_path).unwrap_err();
    assert!(
        e.file.ends_with("model.json") && e.field == "spacing",
        "{e}"
    );
    assert!(
        e.message.contains("0.1 m") && e.message.contains(&format!("{DX} m")),
        "{e}"
    );

    // Wrong shape.
    write_model(&root.join("prep"), DX);
    let b = root.join("prep/model/boundary");
    write_f64(&b.join("normal.npy"), &[[0.0, 0.0, 1.0]; 3]);
    let e = validate::load_case(&case_path).unwrap_err();
    assert!(e.file.ends_with("normal.npy") && e.field == "shape", "{e}");

    // NaN.
    write_model(&root.join("prep"), DX);
    let mut sp = read_rows(&b.join("position.npy"));
    sp[7][1] = f64::NAN;
    write_f64(&b.join("surface_point.npy"), &sp);
    let e = validate::load_case(&case_path).unwrap_err();
    assert!(
        e.file.ends_with("surface_point.npy") && e.field == "row 7",
        "{e}"
    );
    eprintln!("{e}");

    // Missing file.
    write_model(&root.join("prep"), DX);
    std::fs::remove_file(b.join("body.npy")).unwrap();
    let e = validate::load_case(&case_path).unwrap_err();
    assert!(e.file.ends_with("body.npy"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}
