//! Water alone on a wall is not held up by it: a single particle on a frictionless slope slides
//! down at g sin(beta), a blob of 2 x 2 particles beside a vertical wall falls at g, a film one
//! particle thick squeezed along a vertical wall is at p = 0 and gains g dt. (A blob on
//! a slope spreads as it slides, a small dam break of its own, so its mean velocity is not the
//! frictionless block's.) The walls' ghost pressure
//! carries gravity hydrostatically only where a marker reaches the bulk of the water
//! (boundary.rs `pressure_offset`); otherwise its gradient along the wall would cancel the
//! weight of the water along the wall too.
mod common;

use tsph_run::validate;

const G: f64 = 9.81;

/// Run `text` (a 2D case) to its end; the mean fluid velocity (x, z) at the end.
fn mean_velocity_at_end(text: &str, tag: &str) -> (f64, f64, usize) {
    let case = validate::parse_case(text, "lone_water.toml").unwrap_or_else(|e| panic!("{e}"));
    let dir = common::tmpdir(tag);
    let s = tsph_run::runner::run(&case, &dir, false, &mut ()).unwrap();
    assert_eq!(s.status, "completed", "{}", s.message);
    let snaps = common::snapshots(&dir);
    let last = tsph_io::vtu::read_snapshot_arrays(snaps.last().unwrap()).unwrap();
    let (mut u, mut w, mut n) = (0.0, 0.0, 0);
    for (v, k) in last.velocity.iter().zip(&last.kind) {
        if *k == 0 {
            u += v[0];
            w += v[2];
            n += 1;
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    (u / n as f64, w / n as f64, n)
}

const HEAD: &str = r#"
name = "lone_water"
dimension = 2
spacing = 0.02
end_time = 0.2
output_interval = 0.1

[numerics]
wall_velocity = "slip"
"#;

/// The case `head` (top-level keys and [numerics]), then `physics` (a [physics] table or ""),
/// then a 1:5 slope falling towards +x with one particle resting on it at x = 0.29.
fn on_the_slope(head: &str, physics: &str) -> String {
    format!(
        "{head}{physics}
[tank]
min = [0.0, -0.1]
max = [1.0, 0.4]
walls = [\"x_min\", \"x_max\"]

[bed]
points = [[0.0, 0.2], [1.0, 0.0]]

[[fluid]]
name = \"blob\"
min = [0.28, 0.145]
max = [0.30, 0.165]
"
    )
}

/// Speed along the slope (down = (5, -1) / sqrt(26)) of the velocity (u, w).
fn along_the_slope(u: f64, w: f64) -> f64 {
    (5.0 * u - w) / 26f64.sqrt()
}

#[test]
fn a_lone_particle_slides_down_a_frictionless_slope() {
    let (u, w, n) = mean_velocity_at_end(&on_the_slope(HEAD, ""), "lone-slope");
    assert_eq!(n, 1, "{n} fluid particles");
    // g sin(beta) t, sin(beta) = 1 / sqrt(26).
    let along = along_the_slope(u, w);
    let expected = G / 26f64.sqrt() * 0.2;
    eprintln!("{n} particles: speed along the slope {along:.4} m/s, frictionless {expected:.4}");
    assert!(
        (along - expected).abs() < 0.05 * expected,
        "speed along the slope {along} m/s, frictionless {expected} m/s"
    );
}

#[test]
fn a_lone_particle_on_a_rough_slope_slides_at_the_speed_of_the_wall_law() {
    // The slope of the test above with a rough wall (k_s = 0.019 m, just below dx): the particle
    // is the wall layer, du/dt = g sin(beta) - u*(u)^2 / dx (wall_friction.rs), integrated here
    // with small steps; to 0.5 s the friction takes about a fifth of the frictionless speed.
    let (k_s, dx, t_end) = (0.019, 0.02, 0.5);
    let head = HEAD.replace("end_time = 0.2", &format!("end_time = {t_end}"));
    let physics = format!("\n[physics]\nwall_roughness = {k_s}\n");
    let (u, w, n) = mean_velocity_at_end(&on_the_slope(&head, &physics), "lone-rough-slope");
    assert_eq!(n, 1, "{n} fluid particles");
    let along = along_the_slope(u, w);
    let g_along = G / 26f64.sqrt();
    let (mut v, steps) = (0.0f64, 100_000);
    let h = t_end / steps as f64;
    for _ in 0..steps {
        let us = tsph_core::wall_friction::friction_velocity(v, dx, k_s, 1e-6);
        v += h * (g_along - us * us / dx);
    }
    let frictionless = g_along * t_end;
    eprintln!(
        "speed along the slope {along:.4} m/s, wall law {v:.4}, frictionless {frictionless:.4}"
    );
    assert!(
        v < 0.85 * frictionless,
        "the test needs friction to matter: {v} {frictionless}"
    );
    assert!(
        (along - v).abs() < 0.05 * v,
        "speed along the slope {along} m/s, wall law {v} m/s"
    );
}

/// A case of the tank 0.5 x 0.8 m with walls at x_min, x_max and z_min and one block of water
/// `name` from `min` to `max` (x, z, m), against the x_min wall when min[0] = 0.
fn beside_the_x_min_wall(name: &str, min: [f64; 2], max: [f64; 2]) -> String {
    format!(
        "{HEAD}
[tank]
min = [0.0, 0.0]
max = [0.5, 0.8]
walls = [\"x_min\", \"x_max\", \"z_min\"]

[[fluid]]
name = \"{name}\"
min = [{:?}, {:?}]
max = [{:?}, {:?}]
",
        min[0], min[1], max[0], max[1]
    )
}

#[test]
fn a_small_blob_beside_a_vertical_wall_falls_freely() {
    // A 2 x 2 blob touching the x_min wall, 0.4 m above the floor: free fall for 0.2 s
    // (0.2 m), the floor is not reached.
    let text = beside_the_x_min_wall("blob", [0.0, 0.4], [0.04, 0.44]);
    let (u, w, n) = mean_velocity_at_end(&text, "lone-wall");
    assert_eq!(n, 4, "{n} fluid particles");
    eprintln!(
        "{n} particles: u {u:.4} m/s, w {w:.4} m/s, free fall {:.4}",
        -G * 0.2
    );
    assert!(
        (w + G * 0.2).abs() < 0.05 * G * 0.2,
        "vertical speed {w} m/s, free fall {} m/s",
        -G * 0.2
    );
}

/// One step of a film one particle thick beside the x_min wall, 20 particles tall, falling at
/// 2 m/s at its foot and faster above (w = -2 - 10 (z - z_foot) m/s: compressed along the wall
/// at 10 1/s). Across a film on a vertical wall nothing holds the water but the air: every film
/// row is free surface at p = 0 (tsph_core::sheets) and gains exactly g dt, however the film
/// is squeezed. As a PPE row (the density test counts the wall as water) the compression became
/// a pressure along the film that pushed it (the closed tank A at H/dx = 150).
#[test]
fn a_squeezed_film_on_a_vertical_wall_is_at_the_air_pressure() {
    let text = beside_the_x_min_wall("film", [0.0, 0.3], [0.02, 0.7]);
    let case = validate::parse_case(&text, "lone_water.toml").unwrap_or_else(|e| panic!("{e}"));
    let model = tsph_run::build::build(&case);
    let mut parts = model.particles;
    let z_foot = 0.31;
    let mut before = std::collections::HashMap::new();
    for i in 0..parts.len() {
        if parts.is_fluid(i) {
            parts.vel[i].z = -2.0 - 10.0 * (parts.pos[i].z - z_foot);
            before.insert(parts.id[i], parts.vel[i]);
        }
    }
    assert_eq!(before.len(), 20);
    let mut solver = tsph_core::step::Solver::new(model.params.clone());
    let st = solver.step(&mut parts).expect("a stable step");
    let mut worst: f64 = 0.0;
    for i in 0..parts.len() {
        if let Some(u0) = before.get(&parts.id[i]) {
            assert_eq!(
                parts.p[i], 0.0,
                "pressure {} Pa at z = {}",
                parts.p[i], parts.pos[i].z
            );
            let du = parts.vel[i] - *u0;
            let err = (du.z + G * st.dt).abs().max(du.x.abs());
            worst = worst.max(err / (G * st.dt));
        }
    }
    eprintln!(
        "dt {:.3e} s: largest departure from g dt {worst:.2e} of g dt",
        st.dt
    );
    assert!(worst < 1e-3, "{worst}");
}
