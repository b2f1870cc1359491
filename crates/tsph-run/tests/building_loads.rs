//! Building loads and inundation depth in a run: a dam-break block of water hits a box building
//! of a hand-made model (with a land grid). The filtered loads lie below the raw maxima, the
//! inundation depth below the raw depth, and a run stopped and resumed writes the same hazard
//! files bit for bit.
mod common;

use common::ModelArrays;
use std::path::Path;
use tsph_run::runner::{run, Progress, ProgressInfo};
use tsph_run::validate;

const DX: f64 = 0.025;
const LX: f64 = 1.0;
const LY: f64 = 0.3;
const LAT: f64 = 0.15;
/// Building: x in [0.6, 0.7], y in [0.1, 0.2], from 3 layers below the ground to 0.25 m.
const B_MIN: [f64; 3] = [0.6, 0.1, 0.0];
const B_MAX: [f64; 3] = [0.7, 0.2, 0.25];
/// Water block x < 0.3 m, 0.15 m deep, at rest.
const WX: f64 = 0.3;
const H: f64 = 0.15;

fn c(i: i64) -> f64 {
    (i as f64 + 0.5) * DX
}

fn write_model(dir: &Path) {
    let n = |v: f64| (v / DX).round() as i64;
    let inside = |x: f64, y: f64| x > B_MIN[0] && x < B_MAX[0] && y > B_MIN[1] && y < B_MAX[1];
    let mut m = ModelArrays::default();
    for k in -3..0 {
        for j in n(-LAT)..n(LY + LAT) {
            for i in n(-LAT)..n(LX + LAT) {
                let x = [c(i), c(j), c(k)];
                if !inside(x[0], x[1]) {
                    m.push_wall(x, [x[0], x[1], 0.0], [0.0, 0.0, 1.0], 0);
                }
            }
        }
    }
    // Building, body 1 (common::ModelArrays::push_box_building).
    m.push_box_building(B_MIN, B_MAX, DX, 1);
    for k in 0..n(H) {
        for j in 0..n(LY) {
            for i in 0..n(WX) {
                m.fluid.push([c(i), c(j), c(k)]);
            }
        }
    }
    let json = serde_json::json!({
        "crs": "EPSG:6677", "origin": [0.0, 0.0, 0.0], "spacing": DX, "layers": 3,
        "bounds": [[-LAT, -LAT, -3.0 * DX], [LX + LAT, LY + LAT, B_MAX[2]]],
        "bodies": [
            {"id": 0, "name": "terrain", "kind": "terrain"},
            {"id": 1, "name": "bldg-000001", "kind": "building", "height": 0.25,
             "ground": 0.0, "base": -0.075, "top": 0.25}
        ]
    });
    common::write_model_folder(dir, &m, json);
    // The land grid: cells of dx over the tank, flat ground at z = 0.
    let (nx, ny) = (n(LX) as usize, n(LY) as usize);
    let grid = serde_json::json!({"origin": [0.0, 0.0], "cell_size": DX, "nx": nx, "ny": ny});
    std::fs::write(dir.join("model/land_grid.json"), grid.to_string()).unwrap();
    let ground = vec![0.0; nx * ny];
    write_f64_2d(&dir.join("model/ground.npy"), &ground, ny, nx);
}

fn write_f64_2d(path: &Path, v: &[f64], rows: usize, cols: usize) {
    let bytes = tsph_run::hazard::npy_f64(v, &[rows, cols]);
    std::fs::write(path, bytes).unwrap();
}

fn case_text() -> String {
    format!(
        r#"
name = "building-loads"
dimension = 3
spacing = {DX}
end_time = 0.5
output_interval = 0.1

[model]
path = "prep"

[tank]
min = [0.0, 0.0, 0.0]
max = [{LX}, {LY}, 0.5]
walls = ["x_min", "x_max", "y_min", "y_max"]

[loads]
patch_area = 0.0025
window = 0.02

[run]
checkpoint_every_steps = 7
"#
    )
}

struct StopAt(u64);
impl Progress for StopAt {
    fn update(&mut self, info: &ProgressInfo) -> bool {
        info.step < self.0
    }
}

fn read_npy(path: &Path) -> Vec<f64> {
    let f = std::fs::File::open(path).unwrap();
    npyz::NpyFile::new(std::io::BufReader::new(f))
        .unwrap()
        .into_vec()
        .unwrap()
}

const GRIDS: [&str; 6] = [
    "max_depth",
    "max_depth_raw",
    "max_speed",
    "max_momentum_flux",
    "max_momentum_flux_raw",
    "arrival_time",
];

#[test]
fn filtered_loads_and_depths_lie_below_the_raw_ones_and_resume_exactly() {
    let root = common::tmpdir("bldgloads");
    write_model(&root.join("prep"));
    let case_path = root.join("case.toml");
    std::fs::write(&case_path, case_text()).unwrap();
    let case = validate::load_case(&case_path).unwrap_or_else(|e| panic!("{e}"));
    let full = root.join("full");
    let a = run(&case, &full, false, &mut ()).unwrap();
    assert_eq!(a.status, "completed", "{}", a.message);

    let text = std::fs::read_to_string(full.join("hazard/buildings.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert!(lines.next().is_none(), "one building");
    let col = |name: &str| -> f64 {
        let k = header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{name}"));
        row[k].parse().unwrap()
    };
    eprintln!("{text}");
    assert_eq!(col("wet"), 1.0, "the water reaches the building");
    let (p, p_patch, p_raw) = (
        col("max_pressure_pa"),
        col("max_pressure_patch_pa"),
        col("max_pressure_raw_pa"),
    );
    let (f, f_raw) = (
        col("max_horizontal_force_n"),
        col("max_horizontal_force_raw_n"),
    );
    assert!(
        p > 0.0 && p <= p_patch && p_patch <= p_raw,
        "{p} {p_patch} {p_raw}"
    );
    assert!(f > 0.0 && f <= f_raw, "{f} {f_raw}");
    // The most loaded patch faces the water (the west wall, x = 0.6) below the roof.
    assert!((col("x_max_pressure_m") - B_MIN[0]).abs() < 1e-9);
    assert!(col("z_max_pressure_m") < B_MAX[2]);
    for t in ["t_max_pressure_s", "t_max_force_s", "t_max_pressure_raw_s"] {
        assert!((0.0..=0.5).contains(&col(t)), "{t}");
    }
    assert_eq!(col("patch_side_m"), 2.0 * DX);

    let g: Vec<Vec<f64>> = GRIDS
        .iter()
        .map(|n| read_npy(&full.join(format!("hazard/{n}.npy"))))
        .collect();
    let wet = g[0].iter().filter(|&&d| d > 0.05).count();
    assert!(wet > 50, "{wet} cells with 5 cm of water");
    for (c, (d, d_raw)) in g[0].iter().zip(&g[1]).enumerate() {
        assert!(*d <= d_raw + 1e-12, "cell {c}: {d} > {d_raw}");
    }
    assert!(g[3].iter().zip(&g[4]).all(|(m, m_raw)| *m <= m_raw + 1e-12));

    // Stopped (not at a checkpoint interval), resumed with one thread: identical hazard files.
    let part = root.join("part");
    let stop = a.steps / 2 + 1;
    let b = run(&case, &part, false, &mut StopAt(stop)).unwrap();
    assert_eq!(b.status, "interrupted");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let c2 = pool.install(|| run(&case, &part, true, &mut ()).unwrap());
    assert_eq!(c2.status, "completed");
    assert_eq!(c2.steps, a.steps);
    let read = |d: &Path, f: &str| std::fs::read(d.join("hazard").join(f)).unwrap();
    assert_eq!(read(&full, "buildings.csv"), read(&part, "buildings.csv"));
    for n in GRIDS {
        let f = format!("{n}.npy");
        assert_eq!(read(&full, &f), read(&part, &f), "{f} differs after resume");
    }
    let _ = std::fs::remove_dir_all(&root);
}

/// The same run decomposed (`runner::run_ranks`, Jacobi so that the ranks step the one-rank
/// particles bit for bit): on one rank of a `SerialComm` the hazard files are the one-rank
/// files byte for byte; on 2 ranks (threads with an in-process communicator) the grids and the
/// pressures are too, and the forces, summed over the ranks in another order, agree to
/// rounding.
#[test]
fn a_decomposed_run_writes_the_hazard_files_of_one_rank() {
    use tsph_core::comm::SerialComm;
    use tsph_core::params::PpePreconditioner;
    use tsph_run::runner::run_ranks;
    let root = common::tmpdir("bldgloads-ranks");
    write_model(&root.join("prep"));
    let case_path = root.join("case.toml");
    std::fs::write(&case_path, case_text()).unwrap();
    let mut case = validate::load_case(&case_path).unwrap_or_else(|e| panic!("{e}"));
    case.end_time = 0.3;
    case.numerics.ppe_preconditioner = PpePreconditioner::Jacobi;
    let (one, serial, two) = (root.join("one"), root.join("serial"), root.join("two"));
    let a = run(&case, &one, false, &mut ()).unwrap();
    assert_eq!(a.status, "completed", "{}", a.message);
    let b = run_ranks(&case, &serial, false, &mut (), &SerialComm).unwrap();
    assert_eq!(b.steps, a.steps);
    let c = tsph_core::testing::run_ranks(2, |comm| {
        run_ranks(&case, &two, false, &mut (), comm).unwrap()
    });
    assert_eq!(c[0].steps, a.steps);
    let read = |d: &Path, f: &str| std::fs::read(d.join("hazard").join(f)).unwrap();
    assert_eq!(read(&one, "buildings.csv"), read(&serial, "buildings.csv"));
    for n in GRIDS {
        let f = format!("{n}.npy");
        assert_eq!(read(&one, &f), read(&serial, &f), "{f}: serial comm");
        assert_eq!(read(&one, &f), read(&two, &f), "{f}: 2 ranks");
    }
    let depth = read_npy(&two.join("hazard/max_depth.npy"));
    assert!(depth.iter().filter(|&&d| d > 0.05).count() > 50);
    let rows = |d: &Path| -> Vec<Vec<String>> {
        String::from_utf8(read(d, "buildings.csv"))
            .unwrap()
            .lines()
            .map(|l| l.split(',').map(String::from).collect())
            .collect()
    };
    let (x, y) = (rows(&one), rows(&two));
    assert_eq!(x[0], y[0], "header");
    assert_eq!(x.len(), y.len());
    for (rx, ry) in x[1..].iter().zip(&y[1..]) {
        for ((h, u), v) in x[0].iter().zip(rx).zip(ry) {
            if h.contains("force") && !h.starts_with("t_") {
                let (u, v): (f64, f64) = (u.parse().unwrap(), v.parse().unwrap());
                assert!((u - v).abs() <= 1e-9 * u.abs().max(1.0), "{h}: {u} vs {v}");
            } else if !h.starts_with("t_max_force") {
                assert_eq!(u, v, "{h}");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&root);
}
