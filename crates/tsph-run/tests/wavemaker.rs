//! The piston wavemaker (docs/boundaries.md, "Piston wavemaker"): a paddle at rest changes
//! nothing, a paddle at constant speed makes the long wave of linear theory, the solitary-wave
//! signal makes a solitary wave of its height, and bad input is refused before the run.
mod common;

use tsph_core::particles::Kind;
use tsph_run::runner;
use tsph_run::validate::{self, CaseError};

/// Still-water depth d (m) and spacing (d / 10) of the test tanks.
const D: f64 = 0.1;
const DX: f64 = 0.01;
/// Where the figures go with TSUNAMISPH_RESULTS set (common::save_results).
const RESULTS: &str = "wavemaker";

/// A 2D tank of length `length` with still water of depth D, a floor, walls at both ends, the
/// wavemaker section `wavemaker` (none if empty), gauges at `gauges` (x, m), run to `end` s.
fn tank(length: f64, wavemaker: &str, gauges: &[f64], end: f64) -> String {
    let mut t = format!(
        "name = \"paddle\"\ndimension = 2\nspacing = {DX}\nend_time = {end}\n\
         output_interval = {end}\n\n[tank]\nmin = [0.0, 0.0]\nmax = [{length}, 0.3]\n\
         walls = [\"x_min\", \"x_max\", \"z_min\"]\n\n[still_water]\nlevel = {D}\n\n{wavemaker}\n"
    );
    for (k, x) in gauges.iter().enumerate() {
        t += &format!(
            "[[probe]]\ntype = \"surface_elevation\"\nname = \"eta_{k}\"\nposition = [{x}]\n\n"
        );
    }
    t
}

/// A displacement file `name` in `dir` with the rows (t, X).
fn series(dir: &std::path::Path, name: &str, rows: &[(f64, f64)]) -> String {
    let mut s = "time,displacement\n".to_string();
    for (t, x) in rows {
        s += &format!("{t},{x}\n");
    }
    let p = dir.join(name);
    std::fs::write(&p, s).unwrap();
    p.display().to_string()
}

fn run(text: &str, tag: &str) -> (runner::Summary, std::path::PathBuf) {
    let case = validate::parse_case(text, &format!("{tag}.toml")).unwrap_or_else(|e| panic!("{e}"));
    let dir = common::tmpdir(tag);
    let s = runner::run(&case, &dir, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    (s, dir)
}

fn last_snapshot(dir: &std::path::Path) -> tsph_io::vtu::SnapshotData {
    let snaps = common::snapshots(dir);
    tsph_io::vtu::read_snapshot_arrays(snaps.last().unwrap()).unwrap()
}

/// The steps of a run (steps.csv) whose corrector took less than the whole corrected gradient
/// (`corrected_share` < 1, docs/boundaries.md "Piston wavemaker": the energy criterion counts
/// the paddle's work as a gain): their count, the run's steps and their first and last times
/// (all of them when there are at most four).
fn partial_corrector_steps(dir: &std::path::Path) -> serde_json::Value {
    let t = tsph_io::Table::read_csv(&dir.join("steps.csv")).unwrap();
    let col = |name: &str| t.columns.iter().position(|c| c == name).unwrap();
    let (time, share) = (col("time"), col("corrected_share"));
    let times: Vec<f64> = t
        .rows
        .iter()
        .filter(|r| r[share] < 1.0)
        .map(|r| r[time])
        .collect();
    let mut v = serde_json::json!({"count": times.len(), "steps": t.rows.len(),
                                   "first": times.first(), "last": times.last()});
    if times.len() <= 4 {
        v["times"] = times.into();
    }
    v
}

/// The paddle in a snapshot whose paddle face is at x = `face`: (its sites, those of them not
/// at -(j + 1/2) `dx` from the face, the fluid particles at or behind the face).
fn paddle_check(
    snap: &tsph_io::vtu::SnapshotData,
    paddle: i32,
    face: f64,
    dx: f64,
) -> (usize, usize, usize) {
    let (mut sites, mut misplaced, mut behind) = (0, 0, 0);
    for k in 0..snap.kind.len() {
        let x = snap.points[k][0];
        if snap.body[k] == paddle {
            sites += 1;
            let j = (face - x) / dx - 0.5;
            if (j - j.round()).abs() >= 1e-4 || j <= -0.5 {
                misplaced += 1;
            }
        } else if snap.kind[k] == Kind::Fluid as u8 && x <= face {
            behind += 1;
        }
    }
    (sites, misplaced, behind)
}

#[test]
fn a_paddle_at_rest_changes_nothing() {
    // Still water 0.2 s with a paddle whose displacement is 0 throughout and without one: the
    // moving-wall path with a zero motion is the fixed-wall arithmetic, so every output is the
    // same to the bit.
    let files = common::tmpdir("paddle-rest-files");
    let csv = series(&files, "rest.csv", &[(0.0, 0.0), (1.0, 0.0)]);
    let wm = format!("[wavemaker]\nface = \"x_min\"\ndisplacement = \"{csv}\"\n");
    let (a, with) = run(&tank(0.6, &wm, &[0.3], 0.2), "paddle-rest");
    let (b, without) = run(&tank(0.6, "", &[0.3], 0.2), "paddle-none");
    let read = |d: &std::path::Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    let (p, q) = (last_snapshot(&with), last_snapshot(&without));
    let identical = serde_json::json!({
        "steps": a.steps == b.steps,
        "probes.csv": read(&with, "probes.csv") == read(&without, "probes.csv"),
        "steps.csv": read(&with, "steps.csv") == read(&without, "steps.csv"),
        "last snapshot": p.points == q.points && p.velocity == q.velocity,
    });
    // And the water stays still.
    let u_max = p
        .velocity
        .iter()
        .zip(&p.kind)
        .filter(|(_, &k)| k == Kind::Fluid as u8)
        .map(|(u, _)| (u[0] * u[0] + u[2] * u[2]).sqrt())
        .fold(0.0, f64::max);
    println!("still water with the paddle at rest: u_max {u_max:.4} m/s");
    common::save_results(
        RESULTS,
        "at_rest",
        serde_json::json!({"end_time": 0.2, "steps": a.steps, "identical": identical,
                           "u_max": u_max, "tolerance": {"u_max": 0.02}}),
    );
    for (what, same) in identical.as_object().unwrap() {
        assert_eq!(same, true, "{what} differs");
    }
    assert!(u_max < 0.02, "{u_max}");
}

/// A piston at constant speed in the decomposed loop (Jacobi, so that the ranks step the
/// one-rank particles bit for bit): on one rank of a serial communicator and on 2 ranks
/// (threads with an in-process communicator) the one-rank steps.csv byte for byte (every
/// particle-step the same) while the paddle moves 3 spacings into the water; the
/// gauges' colour sums, added over the ranks in another order, agree to rounding.
#[test]
fn a_piston_on_two_ranks_makes_the_one_rank_run() {
    use tsph_core::comm::SerialComm;
    use tsph_core::params::PpePreconditioner;
    let files = common::tmpdir("piston-ranks-files");
    let csv = series(&files, "piston.csv", &[(0.0, 0.0), (2.0, 0.2)]);
    let wm = format!("[wavemaker]\nface = \"x_min\"\ndisplacement = \"{csv}\"\n");
    let mut case = validate::parse_case(&tank(0.6, &wm, &[0.2, 0.4], 0.3), "piston-ranks.toml")
        .unwrap_or_else(|e| panic!("{e}"));
    case.numerics.ppe_preconditioner = PpePreconditioner::Jacobi;
    let (one, serial, two) = (
        common::tmpdir("piston-ranks-one"),
        common::tmpdir("piston-ranks-serial"),
        common::tmpdir("piston-ranks-two"),
    );
    let a = runner::run(&case, &one, false, &mut ()).unwrap();
    assert_eq!(a.status, "completed", "{}", a.message);
    assert!(a.steps > 50, "{} steps", a.steps);
    runner::run_ranks(&case, &serial, false, &mut (), &SerialComm).unwrap();
    tsph_core::testing::run_ranks(2, |c| {
        runner::run_ranks(&case, &two, false, &mut (), c).unwrap()
    });
    let read = |d: &std::path::Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    for d in [&serial, &two] {
        assert!(
            read(&one, "steps.csv") == read(d, "steps.csv"),
            "{}",
            d.display()
        );
    }
    assert!(read(&one, "probes.csv") == read(&serial, "probes.csv"));
    let gauge = |d: &std::path::Path| common::probe(d, "eta_0");
    let (x, y) = (gauge(&one), gauge(&two));
    assert_eq!(x.len(), y.len());
    assert!(x
        .iter()
        .zip(&y)
        .all(|(a, b)| a.0 == b.0 && (a.1 - b.1).abs() < 1e-12));
    assert!(
        x.iter().map(|r| r.1).fold(0.0, f64::max) > 0.005,
        "the wave reaches the gauge"
    );
}

#[test]
fn a_piston_at_constant_speed_makes_the_long_wave_of_linear_theory() {
    // U = 0.1 m/s from t = 0 into still water of depth d = 0.1 m (U / sqrt(g d) = 0.10).
    // Linear long-wave theory: eta = U sqrt(d / g) = 0.01010 m behind the front, which moves at
    // sqrt(g d) = 0.990 m/s (the shallow-water simple wave: eta = U sqrt(d / g) + U^2 / (4 g)
    // = 0.01035 m). Tolerances fixed before the first run: the mean of the gauge at x = 0.4 m
    // over 0.8-1.2 s (0.4-0.8 m behind the front, before the reflection from x = 1.5 m returns
    // at about 2.1 s) within 10 % of the linear height; the front (eta = half of it) at
    // x = 0.4 and 0.8 m within 15 % of x / sqrt(g d); no particle lost, none behind the paddle,
    // the paddle where X(t) = U t puts it.
    let (u, end) = (0.1, 1.2);
    let files = common::tmpdir("piston-files");
    let csv = series(&files, "piston.csv", &[(0.0, 0.0), (2.0, 2.0 * u)]);
    let wm = format!("[wavemaker]\nface = \"x_min\"\ndisplacement = \"{csv}\"\n");
    let (s, dir) = run(&tank(1.5, &wm, &[0.4, 0.8], end), "piston");
    let g = 9.81;
    let linear = u * (D / g).sqrt();
    let c = (g * D).sqrt();
    let near = common::probe(&dir, "eta_0");
    let window: Vec<f64> = near
        .iter()
        .filter(|r| r.0 >= 0.8 && r.0 <= 1.2)
        .map(|r| r.1)
        .collect();
    let plateau = window.iter().sum::<f64>() / window.len() as f64;
    let arrival = |rows: &[(f64, f64)]| {
        rows.iter()
            .find(|r| r.1 > 0.5 * linear)
            .map_or(f64::NAN, |r| r.0)
    };
    let (t1, t2) = (arrival(&near), arrival(&common::probe(&dir, "eta_1")));
    println!(
        "piston: plateau {plateau:.5} m (linear {linear:.5}, {:+.1} %), front at 0.4 m {t1:.3} s \
         ({:.3}), at 0.8 m {t2:.3} s ({:.3}); {} steps, volume drift {:.4}",
        100.0 * (plateau / linear - 1.0),
        0.4 / c,
        0.8 / c,
        s.steps,
        s.volume_drift
    );
    let (plateau_tol, front_tol) = (0.10, 0.15);
    // The paddle is at X = U t (its face at x = 0.12 m), its particles a rigid block, and no
    // water is behind its face.
    let snap = last_snapshot(&dir);
    let paddle = tsph_run::wave_tank::wavemaker::body_id(
        &validate::parse_case(&tank(1.5, &wm, &[], end), "piston.toml").unwrap(),
    );
    let (n_paddle, misplaced, behind) = paddle_check(&snap, paddle, u * end, DX);
    let m = &s.mass_balance;
    common::save_results(
        RESULTS,
        "piston",
        serde_json::json!({
            "speed": u, "depth": D, "dx": DX, "end_time": end, "steps": s.steps,
            "plateau": plateau, "linear": linear, "simple_wave": linear + u * u / (4.0 * g),
            "plateau_window": [0.8, 1.2], "fronts": {"0.4": t1, "0.8": t2}, "celerity": c,
            "removed_lost": m.removed_lost, "balance_error": m.balance_error,
            "initial": m.initial, "present": m.present, "volume_drift": s.volume_drift,
            "paddle_sites": n_paddle, "paddle_misplaced": misplaced, "water_behind": behind,
            "partial_corrector": partial_corrector_steps(&dir),
            "tolerance": {"plateau": plateau_tol, "front": front_tol},
        }),
    );
    assert!(
        (plateau / linear - 1.0).abs() < plateau_tol,
        "plateau {plateau}"
    );
    assert!(
        (t1 / (0.4 / c) - 1.0).abs() < front_tol,
        "front at 0.4 m at {t1}"
    );
    assert!(
        (t2 / (0.8 / c) - 1.0).abs() < front_tol,
        "front at 0.8 m at {t2}"
    );
    // Mass: every particle stays.
    assert_eq!((m.removed_lost, m.balance_error), (0, 0), "{m:?}");
    assert_eq!(m.present, m.initial);
    assert_eq!(
        (misplaced, behind),
        (0, 0),
        "paddle sites off the lattice, water behind"
    );
    assert!(n_paddle >= 3 * 30, "{n_paddle} paddle sites");
}

#[test]
fn the_solitary_signal_makes_a_solitary_wave_of_its_height() {
    // H = 0.03 m on d = 0.1 m (H / d = 0.3) from the paddle at x_min: stroke 0.126 m over
    // T = 1.53 s, the crest leaves the paddle at 0.77 s and travels at c = sqrt(g (d + H))
    // = 1.13 m/s. Tolerances fixed before the first run: the highest reading of the gauges at
    // x = 0.6 and 1.2 m (6 and 12 depths from the paddle) within 10 % of H, the crest at
    // 1.2 m within 10 % of 0.77 s + (1.2 - S / 2) / c; no particle lost. The far wall at
    // 1.9 m is 0.63 m (eta < 1 % of H) beyond the gauge when the crest passes it.
    let (h, end) = (0.03, 1.95);
    let wm = format!("[wavemaker]\nface = \"x_min\"\n\n[wavemaker.solitary]\nheight = {h}\n");
    let (s, dir) = run(&tank(1.9, &wm, &[0.6, 1.2], end), "goring");
    let g = tsph_run::wave_tank::goring::Goring { h, d: D, g: 9.81 };
    let crest = |name: &str| {
        common::probe(&dir, name)
            .into_iter()
            .fold((0.0, 0.0), |b, r| if r.1 > b.1 { r } else { b })
    };
    let (near, far) = (crest("eta_0"), crest("eta_1"));
    let expected = 0.5 * g.duration() + (1.2 - 0.5 * g.stroke()) / g.celerity();
    println!(
        "solitary: crest {:.4} m at 0.6 m ({:+.1} % of H, t = {:.3} s), {:.4} m at 1.2 m \
         ({:+.1} %, t = {:.3} s, expected {expected:.3}); {} steps",
        near.1,
        100.0 * (near.1 / h - 1.0),
        near.0,
        far.1,
        100.0 * (far.1 / h - 1.0),
        far.0,
        s.steps
    );
    let tol = 0.10;
    let m = &s.mass_balance;
    common::save_results(
        RESULTS,
        "solitary_signal",
        serde_json::json!({
            "height": h, "depth": D, "dx": DX, "end_time": end, "steps": s.steps,
            "stroke": g.stroke(), "duration": g.duration(), "celerity": g.celerity(),
            "crests": {"0.6": {"eta": near.1, "t": near.0}, "1.2": {"eta": far.1, "t": far.0}},
            "crest_time_expected": expected, "removed_lost": m.removed_lost,
            "balance_error": m.balance_error, "volume_drift": s.volume_drift,
            "partial_corrector": partial_corrector_steps(&dir),
            "tolerance": {"height": tol, "crest_time": tol},
        }),
    );
    assert!((near.1 / h - 1.0).abs() < tol, "{near:?}");
    assert!((far.1 / h - 1.0).abs() < tol, "{far:?}");
    assert!((far.0 / expected - 1.0).abs() < tol, "{far:?}");
    assert_eq!((m.removed_lost, m.balance_error), (0, 0), "{m:?}");
}

fn refused(text: &str) -> CaseError {
    validate::parse_case(text, "bad.toml").expect_err("must be refused")
}

#[test]
fn bad_wavemaker_input_is_refused_with_the_key_and_a_fix() {
    let files = common::tmpdir("paddle-bad");
    let ok = series(&files, "ok.csv", &[(0.0, 0.0), (2.0, 0.1)]);
    let wm = |face: &str, extra: &str| format!("[wavemaker]\nface = \"{face}\"\n{extra}\n");
    let with = |extra: &str| wm("x_min", &format!("displacement = \"{ok}\"\n{extra}"));
    // A tank whose paddle on `face` follows the displacement file `name` with the rows `rows`.
    let from_file = |face: &str, name: &str, rows: &[(f64, f64)]| {
        let path = series(&files, name, rows);
        tank(
            1.5,
            &wm(face, &format!("displacement = \"{path}\"")),
            &[],
            1.0,
        )
    };
    // The valid one passes.
    validate::parse_case(&tank(1.5, &with(""), &[], 1.0), "ok.toml").unwrap();
    let cases: Vec<(String, &str, &str)> = vec![
        (
            tank(
                1.5,
                &wm("z_min", &format!("displacement = \"{ok}\"")),
                &[],
                1.0,
            ),
            "wavemaker.face",
            "x_min or x_max",
        ),
        (
            tank(1.5, &with(""), &[], 1.0).replace(
                "walls = [\"x_min\", \"x_max\", \"z_min\"]",
                "walls = [\"x_max\", \"z_min\"]",
            ),
            "wavemaker.face",
            "is not a wall of the tank",
        ),
        (
            tank(1.5, &wm("x_min", ""), &[], 1.0),
            "wavemaker",
            "either `displacement`",
        ),
        (
            tank(
                1.5,
                &with("\n[wavemaker.solitary]\nheight = 0.03"),
                &[],
                1.0,
            ),
            "wavemaker",
            "not both",
        ),
        (
            tank(1.5, &with(""), &[], 3.0),
            "wavemaker.displacement",
            "covers t = 0 .. 2 s, the run needs 0 .. 3 s",
        ),
        (
            from_file("x_min", "out.csv", &[(0.0, 0.0), (1.0, -0.05), (2.0, 0.0)]),
            "wavemaker.displacement",
            "the stroke leaves the tank",
        ),
        (
            from_file("x_max", "far.csv", &[(0.0, 0.0), (2.0, 1.6)]),
            "wavemaker.displacement",
            "the stroke leaves the tank",
        ),
        (
            from_file("x_min", "start.csv", &[(0.0, 0.02), (2.0, 0.1)]),
            "wavemaker.displacement",
            "the paddle starts at the tank face",
        ),
        (
            tank(
                1.5,
                &wm("x_min", "displacement = \"/no/such/paddle.csv\""),
                &[],
                1.0,
            ),
            "wavemaker.displacement",
            "cannot read /no/such/paddle.csv",
        ),
        (
            tank(
                1.5,
                &wm(
                    "x_min",
                    &format!("displacement = \"{}\"", {
                        let p = files.join("header.csv");
                        std::fs::write(&p, "t,x\n0,0\n2,0.1\n").unwrap();
                        p.display().to_string()
                    }),
                ),
                &[],
                1.0,
            ),
            "wavemaker.displacement",
            "needs the columns time, displacement",
        ),
        (
            tank(
                1.5,
                &wm("x_min", "[wavemaker.solitary]\nheight = 0.09"),
                &[],
                1.0,
            ),
            "wavemaker.solitary.height",
            "no solitary wave is higher",
        ),
        (
            tank(1.5, &with("stroke = 0.1"), &[], 1.0),
            "wavemaker.stroke",
            "unknown field",
        ),
        (
            from_file(
                "x_min",
                "order.csv",
                &[(0.0, 0.0), (1.0, 0.05), (1.0, 0.06)],
            ),
            "wavemaker.displacement",
            "row 3 has t = 1 after 1",
        ),
        (
            tank(1.5, &with(""), &[], 1.0).replace(
                "[still_water]",
                "[bed]\npoints = [[0.0, 0.0], [0.05, 0.0], [1.5, 0.05]]\n\n[still_water]",
            ),
            "bed.points",
            "not flat under the paddle's travel",
        ),
        (
            tank(1.5, &with(""), &[], 1.0).replace(
                "[still_water]",
                "[[obstacle]]\nname = \"block\"\nmin = [0.04, 0.0]\nmax = [0.2, 0.05]\n\n\
                 [still_water]",
            ),
            "obstacle[0] (block)",
            "stands in the paddle's travel",
        ),
    ];
    for (text, field, says) in cases {
        let e = refused(&text);
        println!("{e}");
        assert_eq!(e.field, field, "{e}");
        assert!(e.to_string().contains(says), "{e}");
        assert!(e.fix.is_some(), "{e}");
    }
}

#[test]
fn the_example_case_moves_its_offshore_wall_along_the_solitary_signal() {
    let mut case = common::case("solitary_wavemaker_2d.toml", None, Some(0.3));
    let m = tsph_run::build::build(&case);
    let body = tsph_run::wave_tank::wavemaker::body_id(&case);
    let dx = case.spacing;
    let paddle: Vec<usize> = (0..m.particles.len())
        .filter(|&i| m.particles.body[i] == body)
        .collect();
    // Three layers beyond x = 5.0 from the bed (z = -0.15) to the tank top (0.35): 33 rows.
    assert_eq!(paddle.len(), 3 * 33);
    let front0 = paddle
        .iter()
        .map(|&i| m.particles.pos[i].x)
        .fold(f64::INFINITY, f64::min);
    for &i in &paddle {
        let (x, n) = (m.particles.pos[i], m.particles.normal[i]);
        assert!(x.x > 5.0 && x.z > -0.15 && x.z < 0.35, "{x:?}");
        assert_eq!(n, -tsph_core::Vec3::X);
    }
    case.output_interval = 0.3;
    let dir = common::tmpdir("wavemaker-example");
    let s = runner::run(&case, &dir, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    let g = tsph_run::wave_tank::goring::Goring {
        h: 0.045,
        d: 0.15,
        g: 9.81,
    };
    let x = g.path(case.end_time).displacement(case.end_time);
    let snap = last_snapshot(&dir);
    let front = (0..snap.kind.len())
        .filter(|&k| snap.body[k] == body)
        .map(|k| snap.points[k][0])
        .fold(f64::INFINITY, f64::min);
    // The first layer moved by X(t) towards -x (the tank's x range is no multiple of dx: its
    // sites are not half a spacing beyond the face).
    println!(
        "first paddle layer from x = {front0:.6} to {front:.6} m after {} steps, X = {x:.6} m",
        s.steps
    );
    assert!((front - (front0 - x)).abs() < 1e-9, "{front}");
    assert!(x > 0.0 && front0 > 5.0 && front0 < 5.0 + dx);
}

#[test]
fn a_3d_paddle_spans_the_tank_between_its_side_walls() {
    // A 3D tank 0.4 x 0.1 x 0.2 m with side walls, still water 0.1 m deep, the x_min paddle at
    // 0.1 m/s for 0.2 s: the paddle is the x_min wall between the side walls and above the
    // floor, it moves as a block, no water gets behind it, none is lost.
    let files = common::tmpdir("paddle-3d-files");
    let csv = series(&files, "p.csv", &[(0.0, 0.0), (1.0, 0.1)]);
    let text = format!(
        "name = \"p3\"\ndimension = 3\nspacing = 0.02\nend_time = 0.2\noutput_interval = 0.2\n\n\
         [tank]\nmin = [0.0, 0.0, 0.0]\nmax = [0.4, 0.1, 0.2]\n\
         walls = [\"x_min\", \"x_max\", \"y_min\", \"y_max\", \"z_min\"]\n\n\
         [still_water]\nlevel = 0.1\n\n[wavemaker]\nface = \"x_min\"\ndisplacement = \"{csv}\"\n"
    );
    let case = validate::parse_case(&text, "p3.toml").unwrap_or_else(|e| panic!("{e}"));
    let body = tsph_run::wave_tank::wavemaker::body_id(&case);
    let m = tsph_run::build::build(&case);
    let p = &m.particles;
    let paddle: Vec<usize> = (0..p.len()).filter(|&i| p.body[i] == body).collect();
    // 3 layers x 5 sites across (0 < y < 0.1) x 10 rows (0 < z < 0.2).
    assert_eq!(paddle.len(), 3 * 5 * 10);
    assert!(paddle
        .iter()
        .all(|&i| p.pos[i].y > 0.0 && p.pos[i].y < 0.1 && p.pos[i].z > 0.0));
    let dir = common::tmpdir("paddle-3d");
    let s = runner::run(&case, &dir, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    let snap = last_snapshot(&dir);
    let (sites, misplaced, behind) = paddle_check(&snap, body, 0.1 * case.end_time, 0.02);
    let m = &s.mass_balance;
    println!(
        "3D paddle: {} steps, volume drift {:.4}",
        s.steps, s.volume_drift
    );
    common::save_results(
        RESULTS,
        "paddle_3d",
        serde_json::json!({
            "dx": case.spacing, "end_time": case.end_time, "steps": s.steps,
            "paddle_sites": paddle.len(), "paddle_sites_expected": 3 * 5 * 10,
            "paddle_sites_last": sites, "paddle_misplaced": misplaced, "water_behind": behind,
            "removed_lost": m.removed_lost, "balance_error": m.balance_error,
            "initial": m.initial, "present": m.present, "volume_drift": s.volume_drift,
        }),
    );
    assert_eq!(
        (misplaced, behind),
        (0, 0),
        "paddle sites off the lattice, water behind"
    );
    assert_eq!(
        (m.removed_lost, m.balance_error, m.present),
        (0, 0, m.initial)
    );
}
