//! Open boundaries (crate::inflow, docs/boundaries.md): a steady supercritical channel fed by a
//! hydrograph inlet and drained by an outlet, the exact particle mass balance, resume, and the
//! bad-input messages.

mod common;

use common::{case, probe, tmpdir};
use tsph_run::runner;

#[test]
#[ignore]
fn explore() {
    let t_end: f64 = std::env::var("T_END")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.0);
    let c = match std::env::var("CASE_FILE") {
        Ok(path) => {
            let mut c = tsph_run::validate::load_case(std::path::Path::new(&path)).unwrap();
            tsph_run::validate::apply_overrides(&mut c, &path, None, Some(t_end)).unwrap();
            c
        }
        Err(_) => case("channel_2d.toml", None, Some(t_end)),
    };
    let dir = tmpdir("explore");
    let t0 = std::time::Instant::now();
    let s = runner::run(&c, &dir, false, &mut ()).unwrap();
    println!(
        "{} {} steps {:.1}s",
        s.status,
        s.steps,
        t0.elapsed().as_secs_f64()
    );
    println!("{}", serde_json::to_string(&s.mass_balance).unwrap());
    let table = tsph_io::Table::read_csv(&dir.join("probes.csv")).unwrap();
    for name in table.columns.iter().skip(1) {
        let p = probe(&dir, name);
        let v: Vec<String> = p
            .iter()
            .step_by(p.len() / 20 + 1)
            .map(|(t, v)| format!("{t:.2}:{v:.4}"))
            .collect();
        println!("{name}: {}", v.join(" "));
    }
    println!("{}", dir.display());
}

const H0: f64 = 0.1;
const U0: f64 = 1.5;
/// Steady window [T1, T2] (s): the dry-bed front has left the 0.6 m channel by about 0.5 s.
const T1: f64 = 1.0;
const T2: f64 = 1.5;
/// Tolerances (relative to h0 and h0 u0) of the steady channel, fixed before the first run.
const DEPTH_TOL: f64 = 0.05;
const Q_OUTLET_TOL: f64 = 0.03;
const Q_VELOCITY_TOL: f64 = 0.05;
/// Where the figures go with TSUNAMISPH_RESULTS set (common::save_results).
const RESULTS: &str = "inflow";

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The steady supercritical channel (cases/channel_2d.toml): run to T1, resume to T2.
///
/// Measured, with the tolerances fixed before the numbers were seen:
/// * depth at the level probes x = 0.2 and 0.4 m, mean over [T1, T2]: within 5 % of h0 (half a
///   particle spacing: the level probe resolves the surface to about a quarter spacing, and the
///   particle rows quantise the depth in steps of dx = 10 % of h0);
/// * discharge from the outlet count rate q = (removed(T2) - removed(T1)) dx^2 / (t2 - t1):
///   within 3 % of h0 u0 (storage changes in the window and the count's granularity);
/// * discharge from a velocity estimate, q = depth x mean u_x of the fluid particles within
///   0.05 m of the probe at T2: within 5 % of h0 u0;
/// * the mass balance initial + injected - removed - present is exactly 0 at T1 and at T2, and
///   `present` equals the fluid particles of the last snapshot.
#[test]
fn steady_channel_matches_the_inflow_and_the_mass_balance_is_exact() {
    let dir = tmpdir("channel");
    let c1 = case("channel_2d.toml", None, Some(T1));
    let s1 = runner::run(&c1, &dir, false, &mut ()).unwrap();
    assert_eq!(s1.status, "completed", "{}", s1.message);
    let c2 = case("channel_2d.toml", None, Some(T2));
    let s2 = runner::run(&c2, &dir, true, &mut ()).unwrap();
    assert_eq!(s2.status, "completed", "{}", s2.message);
    let dx = c2.spacing;
    for s in [&s1, &s2] {
        let m = &s.mass_balance;
        assert_eq!(m.balance_error, 0, "{m:?}");
        assert_eq!(
            m.initial + m.injected,
            m.removed_outlets + m.removed_lost + m.present,
            "{m:?}"
        );
        assert_eq!(m.present, s.n_fluid as u64);
        assert!(m.injected > 0 && m.removed_outlets > 0, "{m:?}");
    }
    // The last snapshot's fluid count is the balance's `present`.
    let pvd = std::fs::read_to_string(dir.join("particles.pvd")).unwrap();
    let last = pvd
        .rsplit("file=\"")
        .next()
        .and_then(|r| r.split('"').next())
        .unwrap();
    let snap = tsph_io::vtu::read_snapshot_arrays(&dir.join(last)).unwrap();
    // The runs end at the first step at or after T1 and T2 (within one dt).
    let (t1, t2) = (s1.simulated_seconds, s2.simulated_seconds);
    assert!(
        t1 >= T1 - 1e-9 && t2 >= T2 - 1e-9 && t2 - T2 < 0.01,
        "{t1} {t2}"
    );
    assert!(
        (snap.time - t2).abs() < 1e-12,
        "last snapshot at {}",
        snap.time
    );
    let fluid: Vec<usize> = (0..snap.kind.len())
        .filter(|&i| snap.kind[i] == 0)
        .collect();
    assert_eq!(fluid.len() as u64, s2.mass_balance.present);
    assert!(
        snap.kind.contains(&2),
        "no inflow buffer particles (kind 2) in the snapshot"
    );

    let q0 = H0 * U0;
    let q_out =
        (s2.mass_balance.removed_outlets - s1.mass_balance.removed_outlets) as f64 * dx * dx
            / (t2 - t1);
    let mut report = format!("q_outlet = {q_out:.5} m^2/s (h0 u0 = {q0})");
    let mut probes = serde_json::Map::new();
    for (name, xg) in [("h_020", 0.2), ("h_040", 0.4)] {
        let h: Vec<f64> = probe(&dir, name)
            .into_iter()
            .filter(|(t, _)| *t >= t1 - 1e-9 && *t <= t2 + 1e-9)
            .map(|(_, v)| v)
            .collect();
        assert!(h.len() > 100, "{name}: {} samples", h.len());
        let h_mean = mean(&h);
        let u: Vec<f64> = fluid
            .iter()
            .filter(|&&i| (snap.points[i][0] - xg).abs() < 0.05)
            .map(|&i| snap.velocity[i][0])
            .collect();
        let q_vel = h_mean * mean(&u);
        report += &format!(
            "; {name}: depth {h_mean:.5} m ({:+.2} %), q_vel {q_vel:.5} ({:+.2} %)",
            100.0 * (h_mean / H0 - 1.0),
            100.0 * (q_vel / q0 - 1.0)
        );
        probes.insert(
            name.into(),
            serde_json::json!({"x": xg, "depth": h_mean, "q_velocity": q_vel}),
        );
    }
    // The bed pressure over the window, reported beside the hydrostatic rho0 g h0 (not
    // asserted: the probe reads single particles under a moving surface).
    let p_bed: Vec<f64> = probe(&dir, "p_bed_030")
        .into_iter()
        .filter(|(t, _)| *t >= t1 - 1e-9 && *t <= t2 + 1e-9)
        .map(|(_, v)| v)
        .collect();
    let p_mean = mean(&p_bed);
    let p_std =
        (p_bed.iter().map(|p| (p - p_mean).powi(2)).sum::<f64>() / p_bed.len() as f64).sqrt();
    let (p_min, p_max) = p_bed
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &p| {
            (a.min(p), b.max(p))
        });
    println!("{report}; p_bed_030 mean {p_mean:.0} Pa, {p_min:.0} .. {p_max:.0} Pa");
    println!("{}", serde_json::to_string(&s2.mass_balance).unwrap());
    common::save_results(
        RESULTS,
        "steady_channel",
        serde_json::json!({
            "h0": H0, "u0": U0, "dx": dx, "t1": t1, "t2": t2, "q_outlet": q_out,
            "probes": probes, "mass_balance": s2.mass_balance,
            "p_bed": {"name": "p_bed_030", "x": 0.3, "mean": p_mean, "std": p_std, "min": p_min,
                      "max": p_max, "hydrostatic": c2.physics.rho0 * c2.physics.gravity * H0},
            "balance_error": [s1.mass_balance.balance_error, s2.mass_balance.balance_error],
            "tolerance": {"depth": DEPTH_TOL, "q_outlet": Q_OUTLET_TOL,
                          "q_velocity": Q_VELOCITY_TOL},
        }),
    );
    for p in probes.values() {
        assert!(
            (p["depth"].as_f64().unwrap() / H0 - 1.0).abs() < DEPTH_TOL,
            "{report}"
        );
        assert!(
            (p["q_velocity"].as_f64().unwrap() / q0 - 1.0).abs() < Q_VELOCITY_TOL,
            "{report}"
        );
    }
    assert!((q_out / q0 - 1.0).abs() < Q_OUTLET_TOL, "{report}");
}

/// cases/channel_2d.toml with `edit` applied, written into a fresh folder with the hydrograph
/// rows `csv`; the load error's text.
fn load_error(tag: &str, edit: impl Fn(&str) -> String, csv: &str) -> String {
    let dir = tmpdir(tag);
    let base = std::fs::read_to_string(common::repo().join("cases/channel_2d.toml")).unwrap();
    let text = edit(&base);
    std::fs::write(dir.join("channel_2d_hydrograph.csv"), csv).unwrap();
    let path = dir.join("case.toml");
    std::fs::write(&path, text).unwrap();
    match tsph_run::validate::load_case(&path) {
        Ok(_) => panic!("{tag}: the case loaded"),
        Err(e) => e.to_string(),
    }
}

const GOOD_CSV: &str = "time,eta,u\n0,0.1,1.5\n1,0.1,1.5\n2,0.1,1.5\n";

/// A text edit of the case file.
type Edit = Box<dyn Fn(&str) -> String>;

fn same(s: &str) -> String {
    s.to_string()
}

#[test]
fn the_shipped_channel_and_tsunami_block_cases_load() {
    let c = case("channel_2d.toml", None, None);
    assert_eq!(c.inlet.len(), 1);
    let b = case("tsunami_block_2d.toml", None, None);
    // velocity = "long_wave": u = sqrt(g H) along +x.
    let fb = &b.fluid[0];
    let h = fb.max[1] - fb.min[1];
    let v = fb.velocity_vector(2, b.physics.gravity).unwrap();
    assert!(
        (v[0] - (9.81 * h).sqrt()).abs() < 1e-12 && v[1] == 0.0,
        "{v:?}"
    );
    let m = tsph_run::build::build(&b);
    let u_max = tsph_core::step::fluid_speed_max(&m.particles);
    assert!((u_max - (9.81 * h).sqrt()).abs() < 1e-12);
    // A good copy of the channel case loads from another folder (hydrograph relative to it).
    let dir = tmpdir("good");
    std::fs::write(dir.join("channel_2d_hydrograph.csv"), GOOD_CSV).unwrap();
    let base = std::fs::read_to_string(common::repo().join("cases/channel_2d.toml")).unwrap();
    std::fs::write(
        dir.join("case.toml"),
        base.replace("end_time = 1.5", "end_time = 2.0"),
    )
    .unwrap();
    tsph_run::validate::load_case(&dir.join("case.toml")).unwrap();
}

#[test]
fn bad_inflow_input_gives_one_clear_message_each() {
    let cases: Vec<(&str, Edit, &str, Vec<&str>)> = vec![
        (
            "unsorted",
            Box::new(same),
            "time,eta,u\n0,0.1,1.5\n1.0,0.1,1.5\n0.5,0.1,1.5\n2,0.1,1.5\n",
            vec![
                "inlet[0] (upstream).hydrograph",
                "increase strictly",
                "row 3",
                "sort",
            ],
        ),
        (
            "negative_depth",
            Box::new(same),
            "time,eta,u\n0,0.1,1.5\n1,-0.02,1.5\n2,0.1,1.5\n",
            vec![
                "inlet[0] (upstream).hydrograph",
                "negative depth at t = 1 s",
                "floor z = 0",
            ],
        ),
        (
            "gap",
            Box::new(same),
            "time,eta,u\n0,0.1,1.5\n0.1,0.1,1.5\n0.2,0.1,1.5\n0.3,0.1,1.5\n2.0,0.1,1.5\n",
            vec![
                "inlet[0] (upstream).hydrograph",
                "gap from t = 0.3 s to 2 s",
                "median",
            ],
        ),
        (
            "short",
            Box::new(same),
            "time,eta,u\n0,0.1,1.5\n1,0.1,1.5\n",
            vec!["covers t = 0 .. 1 s", "0 .. 1.5 s"],
        ),
        (
            "not_a_number",
            Box::new(same),
            "time,eta,u\n0,0.1,1.5\n1,abc,1.5\n2,0.1,1.5\n",
            vec!["line 3", "`abc` is not a finite number for eta"],
        ),
        (
            "inlet_on_a_wall",
            Box::new(|s: &str| s.replace("walls = [\"z_min\"]", "walls = [\"x_min\", \"z_min\"]")),
            GOOD_CSV,
            vec![
                "inlet[0] (upstream).face",
                "\"x_min\" is a wall of the tank",
                "open face",
            ],
        ),
        (
            "inlet_off_the_boundary",
            Box::new(|s: &str| {
                s.replace(
                    "face = \"x_min\"\n",
                    "face = \"x_min\"\nmin = [0.3, 0.0]\nmax = [0.3, 0.2]\n",
                )
            }),
            GOOD_CSV,
            vec![
                "inlet[0] (upstream).min",
                "is not on the inlet's face",
                "x = 0.3",
                "x = 0",
            ],
        ),
        (
            "missing_hydrograph_file",
            Box::new(|s: &str| s.replace("channel_2d_hydrograph.csv", "nowhere.csv")),
            GOOD_CSV,
            vec![
                "inlet[0] (upstream).hydrograph",
                "cannot read the hydrograph",
                "nowhere.csv",
            ],
        ),
        (
            "gauge_outside",
            Box::new(|s: &str| s.replace("position = [0.4, 0.0]", "position = [0.9, 0.0]")),
            GOOD_CSV,
            vec!["probe[1] (h_040)", "inside the tank"],
        ),
        (
            "outlet_on_the_inlet_face",
            Box::new(|s: &str| s.replace("face = \"x_max\"", "face = \"x_min\"")),
            GOOD_CSV,
            vec![
                "outlet[0] (downstream).face",
                "an inlet is on the same face",
            ],
        ),
    ];
    for (tag, edit, csv, want) in cases {
        let msg = load_error(tag, edit, csv);
        println!("{tag}: {msg}");
        for w in want {
            assert!(msg.contains(w), "{tag}: `{w}` not in: {msg}");
        }
        assert_eq!(msg.lines().count(), 1, "{tag}: {msg}");
    }
}

struct StopAt(u64);
impl runner::Progress for StopAt {
    fn update(&mut self, info: &runner::ProgressInfo) -> bool {
        info.step < self.0
    }
}

/// Interrupted after a checkpoint and resumed, the channel ends bit-identical to an uninterrupted
/// run, with the same counts (the buffer lives in the particles, the counters in RunState).
#[test]
fn resume_with_inflow_is_bit_identical() {
    let mut c = case("channel_2d.toml", None, Some(0.4));
    c.run.checkpoint_every_steps = 50;
    let full = tmpdir("inflow-full");
    let part = tmpdir("inflow-part");
    let a = runner::run(&c, &full, false, &mut ()).unwrap();
    assert_eq!(a.status, "completed");
    let stop = a.steps / 2 + 7; // not a multiple of the checkpoint interval
    let b = runner::run(&c, &part, false, &mut StopAt(stop)).unwrap();
    assert_eq!(b.status, "interrupted");
    let r = runner::run(&c, &part, true, &mut ()).unwrap();
    assert_eq!(r.status, "completed");
    assert_eq!(a.steps, r.steps);
    for s in [&a, &b, &r] {
        assert_eq!(s.mass_balance.balance_error, 0, "{:?}", s.mass_balance);
    }
    assert!(a.mass_balance.injected > 0);
    let same_file = |f: &str| {
        std::fs::read_to_string(full.join(f)).unwrap()
            == std::fs::read_to_string(part.join(f)).unwrap()
    };
    let last = |d: &std::path::Path| std::fs::read(common::snapshots(d).last().unwrap()).unwrap();
    let same = serde_json::json!({
        "probes.csv": same_file("probes.csv"),
        "steps.csv": same_file("steps.csv"),
        "last snapshot": last(&full) == last(&part),
        "counts": serde_json::to_string(&a.mass_balance).unwrap()
            == serde_json::to_string(&r.mass_balance).unwrap(),
    });
    common::save_results(
        RESULTS,
        "resume",
        serde_json::json!({"t_end": c.end_time, "interrupted_at_step": stop, "identical": same}),
    );
    for (what, equal) in same.as_object().unwrap() {
        assert_eq!(equal, true, "{what} differs after resume");
    }
}

/// 3D: a short channel with side walls, a constant inlet and an outlet runs, injects at the
/// prescribed rate (wet rows x u / dx particles per second, to within one particle per row) and
/// balances exactly.
#[test]
fn three_dimensional_inlet_injects_at_the_prescribed_rate() {
    let text = r#"
name = "channel_3d"
dimension = 3
spacing = 0.02
end_time = 0.2
output_interval = 0.1

[tank]
min = [0.0, 0.0, 0.0]
max = [0.3, 0.1, 0.2]
walls = ["z_min", "y_min", "y_max"]

[[inlet]]
name = "west"
face = "x_min"
eta = 0.06
u = 0.5

[[outlet]]
name = "east"
face = "x_max"
"#;
    let c = tsph_run::validate::parse_case(text, "channel_3d.toml").unwrap();
    let dir = tmpdir("channel3d");
    let s = runner::run(&c, &dir, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    let m = &s.mass_balance;
    assert_eq!(m.balance_error, 0, "{m:?}");
    // Rows below eta: z = 0.01, 0.03, 0.05 (3) x y = 0.01 .. 0.09 (5) = 15 rows.
    let rows = 15.0;
    let expected = rows * 0.5 * s.simulated_seconds / 0.02;
    assert!(
        (m.injected as f64 - expected).abs() <= rows,
        "injected {} vs {expected}",
        m.injected
    );
}

/// A rising then falling level: the buffer follows eta(t) (rows start when eta rises past their
/// centre and are dropped when it falls below), the injection follows the wet rows, and the
/// balance stays exact.
#[test]
fn a_varying_hydrograph_is_followed_and_balances() {
    let dir = tmpdir("varying");
    // eta: 0.03 m -> 0.08 m at 0.2 s -> 0.03 m at 0.4 s (dx = 0.01: 3 -> 8 -> 3 wet rows).
    let mut csv = String::from("time,eta,u\n");
    for k in 0..=40 {
        let t = k as f64 * 0.01;
        let eta = 0.03 + 0.05 * (1.0 - (t - 0.2).abs() / 0.2);
        csv += &format!("{t},{eta},1.0\n");
    }
    std::fs::write(dir.join("channel_2d_hydrograph.csv"), &csv).unwrap();
    let base = std::fs::read_to_string(common::repo().join("cases/channel_2d.toml")).unwrap();
    let path = dir.join("case.toml");
    std::fs::write(&path, base.replace("end_time = 1.5", "end_time = 0.4")).unwrap();
    let c = tsph_run::validate::load_case(&path).unwrap();
    let mut buffer_rows = Vec::new();
    let b = tsph_run::build::build(&c);
    let rows_of = |p: &tsph_core::particles::Particles| {
        let mut z: Vec<i64> = (0..p.len())
            .filter(|&i| p.kind[i] == tsph_core::particles::Kind::Inflow)
            .map(|i| (p.pos[i].z / 0.01).floor() as i64)
            .collect();
        z.sort();
        z.dedup();
        z.len()
    };
    buffer_rows.push(rows_of(&b.particles));
    let s = runner::run(&c, &dir.join("out"), false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    assert_eq!(s.mass_balance.balance_error, 0, "{:?}", s.mass_balance);
    // The state at the end: read the buffer rows from the last snapshot (eta(0.4) = 0.03 m, but
    // the snapshot is written after the last step, before the next update, so rows filled for
    // eta(t_last) = 0.03 + a little are present: 3 or 4).
    let pvd = std::fs::read_to_string(dir.join("out/particles.pvd")).unwrap();
    let mut peak = 0;
    for rel in pvd
        .split("file=\"")
        .skip(1)
        .filter_map(|r| r.split('"').next())
    {
        let snap = tsph_io::vtu::read_snapshot_arrays(&dir.join("out").join(rel)).unwrap();
        let mut z: Vec<i64> = (0..snap.kind.len())
            .filter(|&i| snap.kind[i] == 2)
            .map(|i| (snap.points[i][2] / 0.01).floor() as i64)
            .collect();
        z.sort();
        z.dedup();
        peak = peak.max(z.len());
        buffer_rows.push(z.len());
    }
    assert_eq!(buffer_rows[0], 3, "{buffer_rows:?}");
    assert!(peak >= 7, "{buffer_rows:?}");
    assert!(*buffer_rows.last().unwrap() <= 4, "{buffer_rows:?}");
    // Injected ~ integral of the wet rows x u / dx: rows(t) = ceil-ish(eta / dx); the mean of
    // eta over [0, 0.4] is 0.055 m, so about 5.5 rows x 1 m/s x 0.4 s / 0.01 m = 220 particles
    // (row rounding: +-1 row -> +-40).
    let inj = s.mass_balance.injected as f64;
    println!("buffer rows per snapshot {buffer_rows:?}, injected {inj}");
    assert!((inj - 220.0).abs() <= 40.0, "injected {inj}");
}
