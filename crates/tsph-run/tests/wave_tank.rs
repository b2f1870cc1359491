//! The wave-tank tools: a bed from a profile, still water over it, a solitary wave in the
//! initial condition, surface-elevation gauges and the maximum run-up (docs/boundaries.md,
//! "Wave tanks"), on cases/solitary_runup_2d.toml and small variants of it.
mod common;

use tsph_core::particles::Kind;
use tsph_core::Vec3;
use tsph_run::validate::{self, CaseError};

const CASE: &str = "solitary_runup_2d.toml";

fn text() -> String {
    std::fs::read_to_string(common::repo().join("cases").join(CASE)).unwrap()
}

/// The example case with `from` replaced by `to` (which must occur).
fn variant(from: &str, to: &str) -> Result<tsph_run::case::Case, CaseError> {
    let t = text();
    assert!(t.contains(from), "the case no longer has {from:?}");
    validate::parse_case(&t.replacen(from, to, 1), CASE)
}

fn refused(from: &str, to: &str) -> CaseError {
    variant(from, to).expect_err("must be refused")
}

/// Beach of the example: z_b(x) = -x / 19.85 for x < X0, -d offshore.
const D: f64 = 0.15;
const X0: f64 = 2.9775;

fn bed(x: f64) -> f64 {
    if x < X0 {
        -x / 19.85
    } else {
        -D
    }
}

/// No two particles at one place (the bed, the tank walls, obstacles and the water share one
/// lattice).
fn assert_distinct(p: &tsph_core::particles::Particles) {
    let mut seen = std::collections::HashSet::new();
    for x in &p.pos {
        let key = (x * 1e6).round().to_array().map(|v| v as i64);
        assert!(seen.insert(key), "two particles at {x:?}");
    }
}

#[test]
fn an_obstacle_on_the_beach_keeps_its_sites_from_the_bed_and_the_water() {
    // A block standing in the still water on the slope, its base inside the bed; and the tank
    // floor (z_min) as a wall under the flat bottom.
    let t = text()
        .replace(
            "walls = [\"x_min\", \"x_max\"]",
            "walls = [\"x_min\", \"x_max\", \"z_min\"]",
        )
        .replace(
            "[still_water]",
            "[[obstacle]]\nname = \"block\"\nmin = [0.5, -0.1]\nmax = [0.8, 0.1]\n\n[still_water]",
        );
    let case = validate::parse_case(&t, CASE).unwrap_or_else(|e| panic!("{e}"));
    let m = tsph_run::build::build(&case);
    let p = &m.particles;
    assert_distinct(p);
    let inside = |x: Vec3| x.x > 0.5 && x.x < 0.8 && x.z > -0.1 && x.z < 0.1;
    for i in 0..p.len() {
        if inside(p.pos[i]) {
            assert_eq!((p.kind[i], p.body[i]), (Kind::Wall, 1), "{:?}", p.pos[i]);
        }
    }
    assert!((0..p.len()).any(|i| inside(p.pos[i]) && p.pos[i].z < bed(p.pos[i].x)));
}

#[test]
fn the_bed_is_walls_with_the_profile_normals_and_the_water_stands_clear_of_it() {
    let case = common::case(CASE, None, None);
    let dx = case.spacing;
    let m = tsph_run::build::build(&case);
    let p = &m.particles;
    assert_distinct(p);
    let slope = Vec3::new(1.0, 0.0, 19.85).normalize();
    let (mut on_slope, mut on_flat, mut at_toe) = (0, 0, 0);
    for i in (0..p.len()).filter(|&i| p.kind[i] == Kind::Wall) {
        let (x, w, n) = (p.pos[i], p.wall_point[i], p.normal[i]);
        assert!((n.length() - 1.0).abs() < 1e-12, "{n:?}");
        if x.x < -X0 || x.x > 5.0 {
            continue; // the x walls
        }
        assert!(x.z <= bed(x.x) + 1e-9, "wall site {x:?} above the bed");
        assert!(
            (w.z - bed(w.x)).abs() < 1e-12,
            "surface point {w:?} off the bed"
        );
        assert!(
            (w - x).length() < 3.0 * dx,
            "{x:?} deeper than the wall thickness"
        );
        if x.x < X0 - 0.1 {
            // Under the slope (away from the toe): the slope's outward normal.
            assert!((n - slope).length() < 1e-9, "{n:?} at {x:?}");
            on_slope += 1;
        } else if x.x > X0 + 0.1 {
            assert_eq!(n, Vec3::Z, "at {x:?}");
            on_flat += 1;
        } else {
            // Near the toe: one of the two normals or, under the toe, between them.
            assert!(
                n.x > -1e-12 && n.x < slope.x + 1e-12 && n.z > 0.0,
                "{n:?} at {x:?}"
            );
            at_toe += 1;
        }
    }
    // Three layers along the slope and the flat bottom.
    assert!(
        on_slope > 3 * 300 && on_flat > 3 * 100,
        "{on_slope} {on_flat}"
    );
    assert!(at_toe > 3 * 10, "{at_toe}");
    for i in (0..p.len()).filter(|&i| p.kind[i] == Kind::Fluid) {
        let x = p.pos[i];
        assert!(x.z > bed(x.x), "fluid {x:?} in the bed");
        assert!(x.x > -X0 && x.x < 5.0 && x.z < 0.045);
    }
}

#[test]
fn the_solitary_wave_adds_its_volume_and_moves_at_the_long_wave_speed() {
    let with = tsph_run::build::build(&common::case(CASE, None, None));
    let wave = "[solitary_wave]\nheight = 0.045\nx0 = 3.666330\ndirection = \"-x\"\n";
    let still = variant(wave, "")
        .map(|c| tsph_run::build::build(&c))
        .unwrap();
    let dx = 0.015;
    let (h, x0) = (0.045, 3.666330);
    let gamma = (3.0 * h / (4.0 * D)).sqrt();
    // The wave's volume per unit width, int H sech^2 = 2 H d / gamma, in particles.
    let expected = 2.0 * h * D / gamma / (dx * dx);
    let added =
        with.particles.count(Kind::Fluid) as f64 - still.particles.count(Kind::Fluid) as f64;
    assert!(
        (added / expected - 1.0).abs() < 0.1,
        "{added} against {expected:.1}"
    );
    let p = &with.particles;
    let c = (9.81 / D).sqrt();
    let mut crest = 0;
    for i in (0..p.len()).filter(|&i| p.kind[i] == Kind::Fluid) {
        let x = p.pos[i];
        let eta = h / ((gamma * (x.x - x0) / D).cosh().powi(2));
        assert!(x.z <= eta + 1e-9, "{x:?} above the wave surface {eta}");
        assert!(
            (p.vel[i].x + eta * c).abs() < 1e-12,
            "{:?} at {x:?}",
            p.vel[i]
        );
        // Hydrostatic below the local surface.
        assert!((p.p[i] - 1000.0 * 9.81 * (eta - x.z)).abs() < 1e-6);
        // Ahead of the crest (towards -x) the water rises, behind it falls.
        if (x.x - x0).abs() > dx {
            assert!(p.vel[i].z * (x.x - x0) < 0.0, "w {:?} at {x:?}", p.vel[i]);
            crest += 1;
        }
    }
    assert!(crest > 0);
    // Still water: every lattice site of the tank above the bed and at or below the level.
    let q = &still.particles;
    let sites = |lo: f64, hi: f64| ((hi - lo) / dx).round() as i64;
    let expected: usize = (0..sites(-X0, 5.0))
        .map(|i| -X0 + (i as f64 + 0.5) * dx)
        .map(|x| {
            (0..sites(-D, 0.0))
                .filter(|&k| -D + (k as f64 + 0.5) * dx > bed(x))
                .count()
        })
        .sum();
    assert_eq!(q.count(Kind::Fluid), expected);
    assert!((0..q.len()).all(|i| q.vel[i] == Vec3::ZERO));
    let top = (0..q.len())
        .filter(|&i| q.kind[i] == Kind::Fluid)
        .map(|i| q.pos[i].z)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!((top + 0.5 * dx).abs() < 1e-9, "{top}");
}

#[test]
fn bad_wave_tank_input_is_refused_with_the_key_and_a_fix() {
    let pts = "points = [[-2.9775, 0.15], [2.9775, -0.15], [5.0, -0.15]]";
    let cases = [
        (
            pts,
            "points = [[-2.9775, 0.15], [2.9775, -0.15], [2.0, -0.15]]",
            "bed.points[2]",
            "increase strictly",
        ),
        (
            pts,
            "points = [[-2.9775, 0.15]]",
            "bed.points",
            "at least 2",
        ),
        (
            pts,
            "points = [[-2.9775, 0.15], [2.9775, nan], [5.0, -0.15]]",
            "bed.points[1]",
            "non-finite",
        ),
        (
            pts,
            "points = [[-2.9775, 0.15], [2.9775, -0.15], [4.0, -0.15]]",
            "bed.points",
            "does not span",
        ),
        (
            pts,
            "points = [[-2.9775, 0.15, 0.0], [5.0, -0.15]]",
            "bed.points[0]",
            "[x, z]",
        ),
        (
            pts,
            "points = [[-2.9775, 0.15], [5.0, -0.2]]",
            "bed.points",
            "outside its z range",
        ),
        (
            pts,
            &format!("{pts}\nroughness = 0.01"),
            "bed.roughness",
            "unknown field",
        ),
        (
            "level = 0.0",
            "level = 0.5",
            "still_water.level",
            "below the tank top",
        ),
        (
            "[[probe]]",
            "[[fluid]]\nname = \"w\"\nmin = [3.0, -0.1]\nmax = [3.5, 0.02]\n\n[[probe]]",
            "fluid[0] (w)",
            "would overlap the still water",
        ),
        (
            // Above the level but below the crest of the 0.045 m wave.
            "[[probe]]",
            "[[fluid]]\nname = \"w\"\nmin = [3.0, 0.02]\nmax = [3.5, 0.1]\n\n[[probe]]",
            "fluid[0] (w)",
            "solitary wave's height",
        ),
        (
            "height = 0.045",
            "height = 0.2",
            "solitary_wave.height",
            "H / d",
        ),
        (
            "x0 = 3.666330",
            "x0 = 4.5",
            "solitary_wave.x0",
            "cut by the tank end",
        ),
        ("x0 = 3.666330", "x0 = -1.0", "solitary_wave.x0", "deep"),
        (
            "direction = \"-x\"",
            "direction = \"left\"",
            "solitary_wave.direction",
            "unknown variant",
        ),
        (
            "position = [0.0]",
            "position = [0.0, 0.1]",
            "probe[2] (eta_shore).position",
            "[x]",
        ),
        (
            "position = [0.0]",
            "position = [6.0]",
            "probe[2] (eta_shore).position",
            "outside the tank",
        ),
    ];
    for (from, to, field, says) in cases {
        let e = refused(from, to);
        assert_eq!(e.field, field, "{to}: {e}");
        assert!(e.message.contains(says), "{to}: {e}");
        assert!(e.fix.is_some() && e.file == CASE, "{e}");
    }
    // An inlet on the land side: its floor (the tank bottom) is below the bed there.
    let t = text().replace("walls = [\"x_min\", \"x_max\"]", "walls = [\"x_max\"]")
        + "\n[[inlet]]\nname = \"up\"\nface = \"x_min\"\neta = 0.2\nu = 0.1\n";
    let e = validate::parse_case(&t, CASE).unwrap_err();
    assert_eq!(e.field, "inlet[0] (up).min", "{e}");
    assert!(
        e.message.contains("below the bed, which reaches z = 0.15"),
        "{e}"
    );
    // The wave and the gauges need still water.
    let t = text().replace("[still_water]\nlevel = 0.0\n", "");
    let e = validate::parse_case(&t, CASE).unwrap_err();
    assert_eq!(e.field, "solitary_wave", "{e}");
    let t = t.replace(
        "[solitary_wave]\nheight = 0.045\nx0 = 3.666330\ndirection = \"-x\"\n",
        "",
    );
    let t = t.replace(
        "[bed]",
        "[[fluid]]\nname = \"w\"\nmin = [3.0, -0.15]\nmax = [5.0, 0.0]\n\n[bed]",
    );
    let e = validate::parse_case(&t, CASE).unwrap_err();
    assert_eq!(e.field, "probe[0] (eta_x0)", "{e}");
    assert!(e.message.contains("still_water"), "{e}");
}

/// The run-up of the decomposed loop (Jacobi, so that the ranks step the one-rank particles
/// bit for bit): on one rank of a serial communicator and on 2 ranks (threads with an
/// in-process communicator) the one-rank `max_runup` and its point, to the bit.
#[test]
fn the_run_up_on_two_ranks_is_the_one_rank_run_up() {
    use tsph_core::comm::SerialComm;
    use tsph_core::params::PpePreconditioner;
    let mut case = common::case(CASE, None, Some(0.02));
    case.numerics.ppe_preconditioner = PpePreconditioner::Jacobi;
    let one = tsph_run::runner::run(&case, &common::tmpdir("runup-one"), false, &mut ()).unwrap();
    assert_eq!(one.status, "completed", "{}", one.message);
    let serial = tsph_run::runner::run_ranks(
        &case,
        &common::tmpdir("runup-serial"),
        false,
        &mut (),
        &SerialComm,
    )
    .unwrap();
    let dir = common::tmpdir("runup-two");
    let two = tsph_core::testing::run_ranks(2, |c| {
        tsph_run::runner::run_ranks(&case, &dir, false, &mut (), c).unwrap()
    });
    assert!(one.max_runup.is_some());
    for s in [&serial, &two[0], &two[1]] {
        assert_eq!(s.steps, one.steps);
        assert_eq!(s.max_runup, one.max_runup);
        assert_eq!(s.max_runup_at, one.max_runup_at);
    }
}

#[test]
fn a_few_steps_of_the_example_give_gauges_and_the_run_up() {
    let case = common::case(CASE, None, Some(0.01));
    let dir = common::tmpdir("solitary-runup");
    let s = tsph_run::runner::run(&case, &dir, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    assert!(s.steps >= 3, "{} steps", s.steps);
    let dx = case.spacing;
    // The wave has not reached the beach: the run-up is that of still water, half a spacing
    // below the still shoreline (the top row sits half a spacing below the level, its last site
    // just above the bed), on the bed.
    let r = s.max_runup.expect("a bed and still water");
    let at = s.max_runup_at.clone().unwrap();
    assert!((r + 0.5 * dx).abs() < 0.1 * dx, "run-up {r}");
    assert!(
        (at[1] - bed(at[0])).abs() < 1e-9 && (at[1] - r).abs() < 1e-12,
        "{at:?}"
    );
    let last = |name: &str| common::probe(&dir, name).last().unwrap().1;
    // Offshore at the crest: eta = H to within a spacing; at the toe H / 20; the dry beach
    // gauge reads its bed elevation above still water.
    assert!((last("eta_x0") - 0.045).abs() < dx, "{}", last("eta_x0"));
    assert!(last("eta_toe").abs() < 0.5 * dx, "{}", last("eta_toe"));
    assert!(
        (last("eta_beach") - 0.5 / 19.85).abs() < 1e-12,
        "{}",
        last("eta_beach")
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["max_runup"].as_f64(), Some(r));
    assert_eq!(json["max_runup_at"].as_array().map(|a| a.len()), Some(2));
}

#[test]
fn a_3d_tank_extrudes_the_bed_and_cases_without_a_bed_report_no_run_up() {
    // The example as a narrow 3D tank with y walls.
    let t = text()
        .replace("dimension = 2", "dimension = 3")
        .replace("min = [-2.9775, -0.15]", "min = [-2.9775, 0.0, -0.15]")
        .replace("max = [5.0, 0.35]", "max = [5.0, 0.06, 0.35]")
        .replace(
            "walls = [\"x_min\", \"x_max\"]",
            "walls = [\"x_min\", \"x_max\", \"y_min\", \"y_max\"]",
        )
        .replace("position = [3.666330]", "position = [3.666330, 0.03]")
        .replace("position = [2.9775]", "position = [2.9775, 0.03]")
        .replace("position = [0.0]", "position = [0.0, 0.03]")
        .replace("position = [-0.5]", "position = [-0.5, 0.03]");
    let case = validate::parse_case(&t, CASE).unwrap_or_else(|e| panic!("{e}"));
    let m = tsph_run::build::build(&case);
    let p = &m.particles;
    assert_distinct(p);
    let slope = Vec3::new(1.0, 0.0, 19.85).normalize();
    let bed_sites: Vec<usize> = (0..p.len())
        .filter(|&i| p.kind[i] == Kind::Wall && p.pos[i].y > 0.0 && p.pos[i].y < 0.06)
        .filter(|&i| p.pos[i].x > -X0 + 0.1 && p.pos[i].x < X0 - 0.1)
        .collect();
    // 4 columns across y, each with the 2D slope's particles.
    assert!(bed_sites.len() > 4 * 3 * 300, "{}", bed_sites.len());
    for &i in &bed_sites {
        assert!((p.normal[i] - slope).length() < 1e-9, "{:?}", p.normal[i]);
        assert_eq!(p.wall_point[i].y, p.pos[i].y);
    }
    // Without a bed: still water over the tank bottom, gauges work, no run-up.
    let t = text()
        .replace(
            "[bed]\npoints = [[-2.9775, 0.15], [2.9775, -0.15], [5.0, -0.15]]\n",
            "",
        )
        .replace(
            "walls = [\"x_min\", \"x_max\"]",
            "walls = [\"x_min\", \"x_max\", \"z_min\"]",
        );
    let mut case = validate::parse_case(&t, CASE).unwrap_or_else(|e| panic!("{e}"));
    case.end_time = 0.002;
    let dir = common::tmpdir("flat-still");
    let s = tsph_run::runner::run(&case, &dir, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    assert_eq!((s.max_runup, s.max_runup_at), (None, None));
    let eta = common::probe(&dir, "eta_beach").last().unwrap().1;
    assert!(eta.abs() < 0.5 * case.spacing, "{eta}");
}

/// A small tank with a 1:1 beach: still water 0.1 m deep and a block of water thrown onto it at
/// 0.5 m/s. The run-up peaks at about t = 0.35 s (step ~300 of ~390), below the beach top.
const SPLASH: &str = r#"name = "splash"
dimension = 2
spacing = 0.02
end_time = 0.5
output_interval = 0.05

[tank]
min = [0.0, 0.0]
max = [0.6, 0.5]
walls = ["x_min", "x_max"]

[bed]
points = [[0.0, 0.0], [0.3, 0.0], [0.6, 0.3]]

[still_water]
level = 0.1

[[fluid]]
name = "throw"
min = [0.1, 0.1]
max = [0.3, 0.2]
velocity = [0.5, 0.0]

[[probe]]
type = "surface_elevation"
name = "eta_slope"
position = [0.35]

[run]
checkpoint_every_steps = 20
"#;

struct StopAt(u64);
impl tsph_run::runner::Progress for StopAt {
    fn update(&mut self, info: &tsph_run::runner::ProgressInfo) -> bool {
        info.step < self.0
    }
}

#[test]
fn the_run_up_climbs_with_the_water_and_survives_a_resume() {
    let case = validate::parse_case(SPLASH, "splash.toml").unwrap_or_else(|e| panic!("{e}"));
    let dx = case.spacing;
    let (full, part) = (common::tmpdir("splash-full"), common::tmpdir("splash-part"));
    let a = tsph_run::runner::run(&case, &full, false, &mut ()).unwrap();
    assert_eq!(a.status, "completed", "{}", a.message);
    let r = a.max_runup.unwrap();
    let at = a.max_runup_at.clone().unwrap();
    println!("run-up {r:.4} m at {at:?} after {} steps", a.steps);
    // Still water reads about -0.5 dx (the top row); the thrown block must carry water well
    // above that.
    assert!(r > 2.0 * dx, "run-up {r}");
    assert!(
        (at[1] - (at[0] - 0.3)).abs() < 1e-9 && at[0] > 0.4,
        "{at:?} not on the slope"
    );
    assert!(
        at[1] < 0.3 - dx,
        "{at:?}: the water reached the top of the beach"
    );
    // Interrupted after the peak (the receding water no longer reaches it): the resumed run
    // must carry the maximum over from the checkpoint.
    let stop = a.steps * 4 / 5;
    let b = tsph_run::runner::run(&case, &part, false, &mut StopAt(stop)).unwrap();
    assert_eq!(b.status, "interrupted");
    assert_eq!(b.max_runup, a.max_runup, "the peak comes after step {stop}");
    let c = tsph_run::runner::run(&case, &part, true, &mut ()).unwrap();
    assert_eq!((c.max_runup, c.max_runup_at), (a.max_runup, a.max_runup_at));
    let probes = |d: &std::path::Path| std::fs::read_to_string(d.join("probes.csv")).unwrap();
    assert_eq!(probes(&full), probes(&part));
}

#[test]
fn still_water_on_the_beach_stays_still() {
    // The example without its wave for 0.25 s (~225 steps). With the water kept half a spacing
    // off the bed instead of the lattice cut, u_max peaked at 0.74 m/s within 0.04 s (bed.rs);
    // with the cut at 0.074 m/s in the first steps, then about 0.02 m/s.
    let wave = "[solitary_wave]\nheight = 0.045\nx0 = 3.666330\ndirection = \"-x\"\n";
    let mut case = variant(wave, "").unwrap();
    case.end_time = 0.25;
    let dir = common::tmpdir("still-beach");
    let s = tsph_run::runner::run(&case, &dir, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    let t = tsph_io::Table::read_csv(&dir.join("steps.csv")).unwrap();
    let k = t.columns.iter().position(|c| c == "u_max").unwrap();
    let u_max = t.rows.iter().map(|r| r[k]).fold(0.0, f64::max);
    println!("u_max {u_max:.4} m/s over {} steps", s.steps);
    assert!(u_max < 0.1, "still water moved at {u_max} m/s");
    for g in ["eta_x0", "eta_toe"] {
        let worst = common::probe(&dir, g)
            .iter()
            .map(|r| r.1.abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.25 * case.spacing, "{g}: {worst}");
    }
}
