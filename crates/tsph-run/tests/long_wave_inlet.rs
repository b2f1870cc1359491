//! An incident wave from eta(t) alone (docs/boundaries.md, "Incident wave from eta alone"): a
//! long-wave inlet derives u = (eta - level) sqrt(g / h) and injects, or withdraws, water at
//! about (eta - floor) u; the inconsistent inputs are refused; surface-elevation gauges on a
//! prepared model stand on its ground, with `[still_water]` as the datum.
mod common;

use common::{tmpdir, write_model_folder, ModelArrays};
use tsph_core::particles::Kind;
use tsph_run::{build, runner, validate};

const DX: f64 = 0.01;
const LEVEL: f64 = 0.1;
const G: f64 = 9.81;
/// Where the figures go with TSUNAMISPH_RESULTS set (common::save_results).
const RESULTS: &str = "long_wave_inlet";

/// A 2D tank 0.4 m long with still water 0.1 m deep, open on x_min, with a long-wave inlet of
/// constant elevation `eta` there.
fn tank(eta: f64, end_time: f64) -> String {
    common::long_wave_tank(DX, LEVEL, eta, end_time, false)
}

/// Buffer rows below eta (row centres (j + 1/2) dx over the floor z = 0).
fn wet_rows(eta: f64) -> f64 {
    (0..100).filter(|&j| (j as f64 + 0.5) * DX < eta).count() as f64
}

/// Constant eta' = +0.03 m: every buffer particle moves at u = eta' sqrt(g / h) into the
/// domain, and the particles injected over 0.2 s are (eta - floor) u t / dx^2 to within one
/// particle per row (13 rows: 17 % of the 77 expected; u = 0 or 2 u would be far outside).
#[test]
fn a_long_wave_inlet_injects_at_eta_times_the_derived_velocity() {
    let eta = LEVEL + 0.03;
    let u = 0.03 * (G / LEVEL).sqrt();
    let c = validate::parse_case(&tank(eta, 0.2), "long_wave_tank.toml").unwrap();
    let m = build::build(&c);
    let buffer: Vec<usize> = (0..m.particles.len())
        .filter(|&i| m.particles.kind[i] == Kind::Inflow)
        .collect();
    assert!(!buffer.is_empty());
    for &i in &buffer {
        let v = m.particles.vel[i];
        assert!((v.x - u).abs() < 1e-12 && v.z == 0.0, "{v:?} vs u = {u}");
    }
    let s = runner::run(&c, &tmpdir("long-wave-in"), false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    let mb = &s.mass_balance;
    let rows = wet_rows(eta);
    let expected = rows * u * s.simulated_seconds / DX;
    println!(
        "injected {} vs {expected:.1} ({} steps)",
        mb.injected, s.steps
    );
    common::save_results(
        RESULTS,
        "inject",
        serde_json::json!({"eta_above_level": eta - LEVEL, "depth": LEVEL, "u": u, "rows": rows,
                           "buffer_particles": buffer.len(), "time": s.simulated_seconds,
                           "injected": mb.injected, "withdrawn": mb.withdrawn,
                           "expected": expected, "balance_error": mb.balance_error,
                           "tolerance": {"injected": rows}}),
    );
    assert_eq!(mb.balance_error, 0, "{mb:?}");
    assert_eq!(mb.withdrawn, 0, "{mb:?}");
    assert_eq!(rows, 13.0);
    assert!(
        (mb.injected as f64 - expected).abs() <= rows,
        "injected {} vs {expected}",
        mb.injected
    );
}

/// Constant eta' = -0.03 m: u < 0, the buffer moves out and the water next to the face follows
/// it out of the domain: the particles withdrawn over 0.2 s are within [0.7, 1.5] x
/// (eta - floor) |u| t / dx^2 (the water above eta at the face also spills out over the buffer,
/// hence the wider upper bound); the balance stays exact.
#[test]
fn below_the_still_level_a_long_wave_inlet_withdraws_water() {
    let eta = LEVEL - 0.03;
    let u = -0.03 * (G / LEVEL).sqrt();
    let c = validate::parse_case(&tank(eta, 0.2), "long_wave_tank.toml").unwrap();
    let s = runner::run(&c, &tmpdir("long-wave-out"), false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    let mb = &s.mass_balance;
    let expected = wet_rows(eta) * u.abs() * s.simulated_seconds / DX;
    let ratio = mb.withdrawn as f64 / expected;
    let band = [0.7, 1.5];
    println!(
        "withdrawn {} vs {expected:.1} (ratio {ratio:.2}, {} steps)",
        mb.withdrawn, s.steps
    );
    common::save_results(
        RESULTS,
        "withdraw",
        serde_json::json!({"eta_above_level": eta - LEVEL, "depth": LEVEL, "u": u,
                           "rows": wet_rows(eta), "time": s.simulated_seconds,
                           "injected": mb.injected, "withdrawn": mb.withdrawn,
                           "expected": expected, "balance_error": mb.balance_error,
                           "tolerance": {"ratio": band}}),
    );
    assert_eq!(mb.balance_error, 0, "{mb:?}");
    assert_eq!(mb.injected, 0, "{mb:?}");
    assert_eq!(mb.inlets[0].withdrawn, mb.withdrawn);
    assert!(
        (band[0]..=band[1]).contains(&ratio),
        "withdrawn {} vs {expected}",
        mb.withdrawn
    );
}

/// The ways of giving a long-wave inlet that do not fit together, each refused with one line
/// naming the inlet's key.
#[test]
fn inconsistent_long_wave_inlets_are_refused() {
    let dir = tmpdir("long-wave-bad");
    std::fs::write(
        dir.join("late.txt"),
        "time(s) water surface(m)\n0.5 0.1\n1.0 0.1\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("nthmp.txt"),
        "time(s) water surface(m)\n0 0.1\n1 0.1\n",
    )
    .unwrap();
    let base = tank(0.12, 0.5);
    let eta = "eta = 0.12\n";
    let cases: Vec<(String, &str, &str)> = vec![
        (
            base.replace("[still_water]\nlevel = 0.1\n", "")
                + "[[fluid]]\nname = \"w\"\nmin = [0.0, 0.0]\nmax = [0.4, 0.1]\n",
            "inlet[0] (offshore).velocity",
            "has no [still_water]",
        ),
        (
            base.replace(eta, "eta = 0.12\nu = 0.2\n"),
            "inlet[0] (offshore).u",
            "derives u from eta",
        ),
        (
            base.replace(eta, "min = [0.0, 0.095]\n"),
            "inlet[0] (offshore).min",
            "at least one spacing",
        ),
        (
            base.replace(eta, "hydrograph = \"late.txt\"\nformat = \"time_eta\"\n"),
            "inlet[0] (offshore).hydrograph",
            "starts at t = 0.5 s",
        ),
        (
            base.replace(eta, "hydrograph = \"nthmp.txt\"\nformat = \"time_eta\"\n")
                .replace("velocity = \"long_wave\"\n", ""),
            "inlet[0] (offshore).format",
            "hold no u",
        ),
        (
            base.replace(eta, "eta = 0.12\nformat = \"time_eta\"\n"),
            "inlet[0] (offshore).format",
            "no hydrograph",
        ),
        (
            base.replace("\"long_wave\"", "\"linear\""),
            "inlet.velocity",
            "unknown variant",
        ),
    ];
    for (k, (text, field, says)) in cases.into_iter().enumerate() {
        let path = dir.join(format!("case{k}.toml"));
        std::fs::write(&path, text).unwrap();
        let e = validate::load_case(&path).expect_err(&format!("case {k} loaded"));
        println!("{k}: {e}");
        assert_eq!(e.field, field, "case {k}: {e}");
        assert!(e.message.contains(says), "case {k}: {e}");
        assert!(e.fix.is_some() && e.to_string().lines().count() == 1, "{e}");
    }
    // The same inlet with a time_eta file from t = 0 loads; the series ends at 1 s, before the
    // run's end (0.5 s here), and would hold its last value after it.
    let good = base.replace(eta, "hydrograph = \"nthmp.txt\"\nformat = \"time_eta\"\n");
    let path = dir.join("good.toml");
    std::fs::write(&path, good.replace("end_time = 0.5", "end_time = 3.0")).unwrap();
    validate::load_case(&path).unwrap();
}

/// A tiny prepared model (a floor of 3 layers at z < 0 over 0.2 x 0.2 m, still water 0.06 m
/// deep, the land grid with ground 0 and one cell without data): a surface-elevation gauge
/// stands on the model's ground and reads about 0 in still water (within half a spacing); a
/// gauge over the cell without data, and gauges on a model without a land grid, are refused.
#[test]
fn surface_elevation_gauges_on_a_model_read_from_its_ground() {
    const D: f64 = 0.02;
    let n = 10; // cells of D across 0.2 m
    let c = |i: i64| (i as f64 + 0.5) * D;
    let mut m = ModelArrays::default();
    for k in -3..0 {
        for j in -3..n + 3 {
            for i in -3..n + 3 {
                let x = [c(i), c(j), c(k)];
                m.push_wall(x, [x[0], x[1], 0.0], [0.0, 0.0, 1.0], 0);
            }
        }
    }
    for k in 0..3 {
        for j in 0..n {
            for i in 0..n {
                m.fluid.push([c(i), c(j), c(k)]);
            }
        }
    }
    let dir = tmpdir("gauge-model");
    let json = serde_json::json!({
        "crs": "local", "origin": [0.0, 0.0, 0.0], "spacing": D, "layers": 3,
        "bounds": [[-0.06, -0.06, -0.06], [0.26, 0.26, 0.06]],
        "bodies": [{"id": 0, "name": "terrain", "kind": "terrain"}]
    });
    write_model_folder(&dir.join("prep"), &m, json);
    let case = |probe_x: f64| {
        format!(
            r#"
name = "gauge_model"
dimension = 3
spacing = {D}
end_time = 0.004
output_interval = 0.004

[model]
path = "prep"

[still_water]
level = 0.06

[[probe]]
type = "surface_elevation"
name = "eta_c"
position = [{probe_x}, 0.1]
"#
        )
    };
    let path = dir.join("case.toml");
    std::fs::write(&path, case(0.1)).unwrap();
    let e = validate::load_case(&path).unwrap_err();
    assert!(
        e.file.ends_with("land_grid.json") && e.message.contains("is missing"),
        "{e}"
    );
    // The land grid as prepare writes it: cells centred on the terrain nodes (origin -D/2).
    let model = dir.join("prep/model");
    let grid = serde_json::json!({"origin": [-D / 2.0, -D / 2.0], "cell_size": D,
                                  "nx": n + 1, "ny": n + 1});
    std::fs::write(model.join("land_grid.json"), grid.to_string()).unwrap();
    let mut ground = vec![0.0f64; ((n + 1) * (n + 1)) as usize];
    ground[5 * (n + 1) as usize] = f64::NAN; // cell (0, 5): x ~ 0, y ~ 0.1
    {
        use npyz::WriterBuilder;
        let f = std::io::BufWriter::new(std::fs::File::create(model.join("ground.npy")).unwrap());
        let mut w = npyz::WriteOptions::new()
            .default_dtype()
            .shape(&[(n + 1) as u64, (n + 1) as u64])
            .writer(f)
            .begin_nd()
            .unwrap();
        w.extend(ground.iter().copied()).unwrap();
        w.finish().unwrap();
    }
    std::fs::write(&path, case(0.005)).unwrap();
    let e = validate::load_case(&path).unwrap_err();
    assert_eq!(e.field, "probe[0] (eta_c).position", "{e}");
    assert!(e.message.contains("has no ground"), "{e}");
    std::fs::write(&path, case(0.1)).unwrap();
    let c = validate::load_case(&path).unwrap();
    let out = tmpdir("gauge-model-run");
    let s = runner::run(&c, &out, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    let eta = common::probe(&out, "eta_c");
    let worst = eta.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
    common::save_results(
        RESULTS,
        "gauge_on_a_model",
        serde_json::json!({"dx": D, "depth": 0.06, "time": s.simulated_seconds,
                           "samples": eta.len(), "eta_max_abs": worst,
                           "tolerance": {"eta_dx": 0.5}}),
    );
    assert!(eta.len() >= 2);
    for (t, v) in eta {
        assert!(v.abs() < 0.5 * D, "eta({t}) = {v}");
    }
}

/// cases/monai_valley.toml, checked without its model (what `tsunamisph run` checks before it
/// prepares prepare_monai.toml): the inlet reads the benchmark's incident wave where it lies
/// (451 rows over 0 .. 22.5 s, the crest of 0.0161886 m at 12.25 s) and derives u over
/// h = 0.135 m; it absorbs, and the run goes on to 25 s; the case's spacing is the prepare
/// configuration's. Skipped without ../shared/data.
#[test]
fn the_monai_case_reads_the_benchmark_wave() {
    let repo = common::repo();
    let wave = repo.join("../shared/data/sites/monai_valley/Benchmark_2_input.txt");
    if !wave.is_file() {
        println!("skipped: {} not found", wave.display());
        return;
    }
    let c = validate::load_settings(&repo.join("cases/monai_valley.toml"), None, None).unwrap();
    let inlet = &c.inlet[0];
    let floor = inlet.min.as_ref().unwrap()[2];
    assert_eq!(floor, -0.135);
    let lw = tsph_run::inflow::series::LongWave {
        level: c.still_water.as_ref().unwrap().level,
        depth: 0.135,
        g: c.physics.gravity,
    };
    let s = tsph_run::inflow::series::series_of(inlet, Some(lw)).unwrap();
    let tsph_run::inflow::Series::Table { t, eta, .. } = &s else {
        panic!("not a table: {s:?}");
    };
    assert_eq!(t.len(), 451);
    assert!(t[0] == 0.0 && (t[450] - 22.5).abs() < 1e-9 && c.end_time == 25.0);
    assert!(inlet.absorbing);
    let (crest, u) = s.at(12.25);
    assert_eq!(crest, 0.0161886);
    assert!(
        (u - 0.0161886 * (9.81f64 / 0.135).sqrt()).abs() < 1e-12,
        "{u}"
    );
    assert!(eta.iter().any(|&e| e < -0.011), "the trough");
    let prep: toml::Table = std::fs::read_to_string(repo.join("cases/prepare_monai.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(prep["spacing"].as_float(), Some(c.spacing));
}
