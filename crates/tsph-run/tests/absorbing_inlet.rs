//! An absorbing long-wave inlet (docs/boundaries.md, "Absorbing inlet"): a solitary wave that
//! reaches it leaves the tank, where a wall sends it back (slow: `make validate` runs it); an
//! incident wave enters as through a long-wave inlet; still water stays still when its level
//! is not on the lattice; `absorbing` without a long-wave velocity is refused.
mod common;

use common::{probe, tmpdir};
use tsph_core::particles::Kind;
use tsph_run::{build, runner, validate};

const DX: f64 = 0.01;
/// Still-water depth (m): 10 spacings.
const H0: f64 = 0.1;
/// Solitary wave height (m): H / h = 0.2.
const HW: f64 = 0.02;
/// Initial crest (m), travelling in -x towards x = 0: it passes the gauge after 0.74 s, once
/// the start from the first-order initial condition has settled.
const X0: f64 = 1.4;
/// Tank length (m): the wave's 1 % point behind the crest (0.773 m) is inside.
const LEN: f64 = 2.2;
/// The gauge (m).
const XG: f64 = 0.6;
const G: f64 = 9.81;
/// End (s): the reflected crest passes the gauge at about (X0 + XG) / c = 1.84 s.
const END: f64 = 2.2;

/// A 2D tank 2.2 m long, still water 0.1 m deep, a solitary wave of 0.02 m at x = 1.4 m
/// travelling in -x, a gauge at x = 0.6 m; x_min is a wall (`absorbing` false) or an absorbing
/// long-wave inlet with no incident wave (eta = level).
fn tank(absorbing: bool, wave: bool) -> String {
    let (walls, inlet) = if absorbing {
        (
            r#"["z_min", "x_max"]"#,
            format!(
                "[[inlet]]\nname = \"absorber\"\nface = \"x_min\"\neta = {H0}\n\
                 velocity = \"long_wave\"\nabsorbing = true\n"
            ),
        )
    } else {
        (r#"["z_min", "x_min", "x_max"]"#, String::new())
    };
    let wave = if wave {
        format!("[solitary_wave]\nheight = {HW}\nx0 = {X0}\ndirection = \"-x\"\n")
    } else {
        String::new()
    };
    format!(
        r#"
name = "absorbing_tank"
dimension = 2
spacing = {DX}
end_time = {END}
output_interval = {END}

[tank]
min = [0.0, 0.0]
max = [{LEN}, 0.25]
walls = {walls}

[still_water]
level = {H0}

{wave}
{inlet}
[[probe]]
type = "surface_elevation"
name = "eta_g"
position = [{XG}]
"#
    )
}

/// Where the figures go with TSUNAMISPH_RESULTS set (common::save_results).
const RESULTS: &str = "absorbing_inlet";

/// The gauge's readings of one run: the incident crest (time, height), the highest eta before
/// the wave can have come back, and the reflected wave (time, eta) at the largest |eta| from
/// 0.6 x the round trip 2 (x_g) / c after that crest to the end (by then the incident wave's
/// tail at the gauge is below 2 % of H: its crest is 0.72 m past the gauge).
struct Heights {
    t_inc: f64,
    h_inc: f64,
    t_ref: f64,
    eta_ref: f64,
}

fn heights(eta: &[(f64, f64)]) -> Heights {
    let c = (G * (H0 + HW)).sqrt();
    let trip = 2.0 * XG / c;
    let (t_inc, h_inc) = eta
        .iter()
        .filter(|(t, _)| *t < (X0 - XG) / c + 0.5 * trip)
        .fold(
            (0.0, f64::NEG_INFINITY),
            |a, &(t, v)| if v > a.1 { (t, v) } else { a },
        );
    let (t_ref, eta_ref) = eta.iter().filter(|(t, _)| *t >= t_inc + 0.6 * trip).fold(
        (f64::NAN, 0.0),
        |a: (f64, f64), &(t, v)| {
            if v.abs() > a.1.abs() {
                (t, v)
            } else {
                a
            }
        },
    );
    Heights {
        t_inc,
        h_inc,
        t_ref,
        eta_ref,
    }
}

/// The solitary-wave test's tolerances (their reasons: the test's comment).
const REFLECT_ABSORBING_MAX: f64 = 0.2;
const REFLECT_WALL_MIN: f64 = 0.8;
const WAVE_VOLUME_TOL: f64 = 0.2;
const INCIDENT_TOL: f64 = 0.25;

/// The tolerances, fixed from the theory before the first run. The shallow-water absorber
/// reflects R = (c - c_k) / (c + c_k) of a linear wave (2.0 % weighted by the solitary wave's
/// amplitude spectrum at H / h = 0.2, down to 14 % of its peak at kh = 1); the buffer's
/// discharge (h + eta) sqrt(g / h) eta exceeds the wave's sqrt(g (h + H)) eta at the crest by
/// sqrt(1 + H / h) - 1 = 9.5 %, which reflects about half of that, 5 %; the buffer's rows round
/// the depth to a spacing (h / dx = 10: a few %); the gauge reads a particle surface to a
/// fraction of a spacing (H = 2 dx). So the absorbing inlet reflects at most 20 % of the
/// incident height, a wall (R = 1 in theory, less the viscous and numerical decay over 2 m and
/// the slightly lower reflected solitary wave) at least 80 %. The wave's volume leaves through
/// the inlet: the particles withdrawn net of those injected are the wave's particles to within
/// the same 20 % (an over-absorbing inlet sends a trough back, whose volume has left too), and
/// the particle balance is exact.
#[test]
#[ignore = "slow (about a minute in release on 2 busy cores); scripts/validate.sh runs it"]
fn an_absorbing_inlet_lets_a_solitary_wave_out_and_a_wall_reflects_it() {
    let still = validate::parse_case(&tank(true, false), "absorbing_tank.toml").unwrap();
    let n_still = build::build(&still).particles.count(Kind::Fluid) as f64;
    let mut runs = serde_json::Map::new();
    let (mut ratio, mut incident, mut balance, mut volume) = (Vec::new(), Vec::new(), 0, 0.0);
    for absorbing in [true, false] {
        let c = validate::parse_case(&tank(absorbing, true), "absorbing_tank.toml").unwrap();
        let out = tmpdir(if absorbing { "absorbing" } else { "wall" });
        let t0 = std::time::Instant::now();
        let s = runner::run(&c, &out, false, &mut ()).unwrap();
        assert_eq!(s.status, "completed", "{}", s.message);
        let wall_clock = t0.elapsed().as_secs_f64();
        let eta = probe(&out, "eta_g");
        let h = heights(&eta);
        let every = eta.len() / 44 + 1;
        let series: Vec<String> = eta
            .iter()
            .step_by(every)
            .map(|(t, v)| format!("{t:.2}:{:.1}", v * 1e3))
            .collect();
        println!("eta_g (s:mm) {}", series.join(" "));
        let name = if absorbing { "absorbing" } else { "wall" };
        println!(
            "{name}: incident {:.4} m at t = {:.3} s, reflected {:.4} m at t = {:.3} s \
             (ratio {:.3}); {} steps, {wall_clock:.1} s",
            h.h_inc,
            h.t_inc,
            h.eta_ref,
            h.t_ref,
            h.eta_ref.abs() / h.h_inc,
            s.steps,
        );
        let mut run = serde_json::json!({
            "incident": h.h_inc, "t_incident": h.t_inc, "reflected_eta": h.eta_ref,
            "t_reflected": h.t_ref, "ratio": h.eta_ref.abs() / h.h_inc, "steps": s.steps,
            "wall_clock_s": wall_clock,
        });
        if absorbing {
            let mb = &s.mass_balance;
            let n_wave = mb.initial as f64 - n_still;
            let net = mb.withdrawn as f64 - mb.injected as f64;
            println!(
                "wave {n_wave} particles; withdrawn {} - injected {} = {net} ({:.3})",
                mb.withdrawn,
                mb.injected,
                net / n_wave
            );
            run["withdrawn"] = mb.withdrawn.into();
            run["injected"] = mb.injected.into();
            run["wave_particles"] = n_wave.into();
            run["balance_error"] = mb.balance_error.into();
            balance = mb.balance_error;
            volume = net / n_wave;
        }
        ratio.push(h.eta_ref.abs() / h.h_inc);
        incident.push(h.h_inc);
        runs.insert(name.into(), run);
    }
    runs.insert(
        "setup".into(),
        serde_json::json!({"height": HW, "depth": H0, "dx": DX, "x0": X0, "gauge": XG,
                           "length": LEN, "end_time": END}),
    );
    runs.insert(
        "tolerance".into(),
        serde_json::json!({"reflect_absorbing_max": REFLECT_ABSORBING_MAX,
                           "reflect_wall_min": REFLECT_WALL_MIN, "wave_volume": WAVE_VOLUME_TOL,
                           "incident": INCIDENT_TOL}),
    );
    common::save_results(RESULTS, "solitary_wave", runs.into());
    for h_inc in incident {
        assert!(
            (h_inc / HW - 1.0).abs() < INCIDENT_TOL,
            "incident {h_inc} m for H = {HW}"
        );
    }
    assert_eq!(balance, 0, "balance error");
    assert!(
        (volume - 1.0).abs() <= WAVE_VOLUME_TOL,
        "out / wave {volume:.3}"
    );
    assert!(
        ratio[0] <= REFLECT_ABSORBING_MAX,
        "absorbing inlet reflects {:.3}",
        ratio[0]
    );
    assert!(
        ratio[1] >= REFLECT_WALL_MIN,
        "wall reflects {:.3}",
        ratio[1]
    );
}

/// `absorbing` needs the long-wave velocity: one line naming the file, the key and the fix.
#[test]
fn absorbing_without_a_long_wave_velocity_is_refused() {
    let text = tank(true, false).replace("velocity = \"long_wave\"\n", "u = 0.0\n");
    let e = validate::parse_case(&text, "absorbing_tank.toml").unwrap_err();
    println!("{e}");
    assert_eq!(e.file, "absorbing_tank.toml");
    assert_eq!(e.field, "inlet[0] (absorber).absorbing", "{e}");
    assert!(e.message.contains("not derived from eta"), "{e}");
    assert!(e
        .fix
        .as_deref()
        .unwrap()
        .contains("velocity = \"long_wave\""));
    assert_eq!(e.to_string().lines().count(), 1, "{e}");
    // Without it, or with absorbing = false, the same inlet loads.
    validate::parse_case(&text.replace("absorbing = true\n", ""), "a.toml").unwrap();
    validate::parse_case(&text.replace("= true", "= false"), "a.toml").unwrap();
}

/// A 2D tank 0.4 m long, still water `level` deep, an absorbing long-wave inlet on x_min with
/// the constant incident elevation `eta` (z), a wall on x_max.
fn short_tank(level: f64, eta: f64, end_time: f64) -> String {
    common::long_wave_tank(DX, level, eta, end_time, true)
}

/// Run a case text to its end in a fresh folder named `dir`; it must complete. Returns the
/// summary and the particles net in through the inlet face (injected - withdrawn).
fn run_net(text: &str, dir: &str) -> (runner::Summary, f64) {
    let c = validate::parse_case(text, &format!("{dir}.toml")).unwrap();
    let s = runner::run(&c, &tmpdir(dir), false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    let net = s.mass_balance.injected as f64 - s.mass_balance.withdrawn as f64;
    (s, net)
}

/// An incident elevation eta_I = +0.02 m, and +0.03 m, over 0.1 m with nothing coming back (the
/// front reaches the x_max wall after about 0.35 s): the level at the face rises to eta_I,
/// u = sqrt(g / h) (2 eta_I - eta_m) falls to the long-wave velocity eta_I sqrt(g / h), and the
/// buffer holds the rows below the measured level, so over 0.2 s the particles injected are
/// those of a long-wave inlet, 12 rows x u t / dx = 47.5 and 13 x u t / dx = 77.3, within one
/// particle per row (without the factor 2 the level would stall at eta_I / 2 and about half
/// would enter). Measured: 46 and 77 (a face level read as the top particle + dx/2 gave 47 and
/// 63-67: at eta_I / h = 0.3 it stood above eta_I at the steepening front).
#[test]
fn an_absorbing_inlet_sends_the_incident_wave_in() {
    for (eta_i, rows, key) in [
        (0.02, 12.0, "incident_wave"),
        (0.03, 13.0, "incident_wave_large"),
    ] {
        let tol = rows; // one particle per row
        let u = eta_i * (G / H0).sqrt();
        let (s, net) = run_net(&short_tank(H0, H0 + eta_i, 0.2), "absorbing-in");
        let mb = &s.mass_balance;
        let expected = rows * u * s.simulated_seconds / DX;
        println!(
            "eta_I {eta_i}: injected {} - withdrawn {} = {net} vs {expected:.1} ({} steps)",
            mb.injected, mb.withdrawn, s.steps
        );
        common::save_results(
            RESULTS,
            key,
            serde_json::json!({"eta_incident": eta_i, "depth": H0, "rows": rows, "u": u,
                               "time": s.simulated_seconds, "injected": mb.injected,
                               "withdrawn": mb.withdrawn, "expected": expected,
                               "balance_error": mb.balance_error, "tolerance": {"net": tol}}),
        );
        assert_eq!(mb.balance_error, 0, "{mb:?}");
        assert!(
            (net - expected).abs() <= tol,
            "{eta_i}: {mb:?} vs {expected}"
        );
    }
}

/// Still water to the level 0.105 m holds 11 lattice rows (the top site, z = 0.105 m, is at the
/// level), which the face reads as 0.11 m: the datum (the reading at t = 0) keeps u at 0, where
/// a datum of `level` would take eta_m = +0.005 m and withdraw at 0.005 sqrt(g / 0.105) =
/// 0.048 m/s, 11 rows x 0.048 x 0.3 / dx = 16 particles over 0.3 s. Tolerance: 5 particles net
/// through the face (a third of that); the balance is exact.
#[test]
fn still_water_off_the_lattice_stays_still_at_an_absorbing_inlet() {
    let (level, tol) = (0.105, 5.0);
    let (s, net) = run_net(&short_tank(level, level, 0.3), "absorbing-still");
    let mb = &s.mass_balance;
    println!(
        "injected {} withdrawn {} ({} steps)",
        mb.injected, mb.withdrawn, s.steps
    );
    common::save_results(
        RESULTS,
        "still_water_off_the_lattice",
        serde_json::json!({"level": level, "rows": 11, "time": s.simulated_seconds,
                           "injected": mb.injected, "withdrawn": mb.withdrawn,
                           "balance_error": mb.balance_error, "tolerance": {"net": tol}}),
    );
    assert_eq!(mb.balance_error, 0, "{mb:?}");
    assert!(net.abs() <= tol, "{mb:?}");
}

/// Still water of three lattice rows (level 0.135 m, 2.7 spacings) in a 3D tank, 2 x 1 m at
/// dx = 0.05 m (the Monai valley's inlet at that spacing), an absorbing inlet on x_min, 2 s: the
/// water at the face stays, within the water of a tenth of a spacing over the tank
/// (0.1 dx x 2 m^2 / dx^3 = 80 particles net through the face: the settling of the start moves
/// the surface by about that), and none leaves elsewhere. Measured: net -18 at the default step
/// (a top-particle reading of the face level with buffers that carried no weight: -114, and 15
/// particles lost behind the face). The balance is exact.
#[test]
fn still_water_in_a_shallow_3d_tank_stays_at_an_absorbing_inlet() {
    let tol = 80.0;
    let text = r#"
name = "absorbing_3d"
dimension = 3
spacing = 0.05
end_time = 2.0
output_interval = 2.0

[tank]
min = [0.0, 0.0, 0.0]
max = [2.0, 1.0, 0.4]
walls = ["z_min", "x_max", "y_min", "y_max"]

[still_water]
level = 0.135

[[inlet]]
name = "absorber"
face = "x_min"
eta = 0.135
velocity = "long_wave"
absorbing = true
"#;
    let (s, net) = run_net(text, "absorbing-3d");
    let mb = &s.mass_balance;
    println!(
        "injected {} withdrawn {} lost {} of {} ({} steps)",
        mb.injected, mb.withdrawn, mb.removed_lost, mb.initial, s.steps
    );
    common::save_results(
        RESULTS,
        "still_water_3d",
        serde_json::json!({"level": 0.135, "rows": 3, "dx": 0.05, "time": s.simulated_seconds,
                           "initial": mb.initial, "injected": mb.injected,
                           "withdrawn": mb.withdrawn, "lost": mb.removed_lost,
                           "balance_error": mb.balance_error, "steps": s.steps,
                           "tolerance": {"net": tol, "lost": 0}}),
    );
    assert_eq!(mb.balance_error, 0, "{mb:?}");
    assert_eq!(mb.removed_lost, 0, "{mb:?}");
    assert!(net.abs() <= tol, "{mb:?}");
}
