//! Walls from a prepared model where the terrain is step-shaped (voxelised) and a building
//! stands on it: still water over a stair-step slope and around a box building must not leak
//! (through a step top, behind a riser, into the building, at its corners or where it meets the
//! ground) and must press hydrostatically on the building faces and on a step top.
//!
//! The test writes the model folder itself on the particle lattice (cell centres
//! `(i + 1/2) dx`): every wall particle is a lattice site inside the solid (terrain union
//! building) within 3 spacings of its surface, and carries the nearest point of that surface and
//! the outward normal there, normal = (x_surface - x_particle) / |.|. The surface is the boundary
//! of the air region, a union of axis-aligned boxes, so the nearest point is the closest of the
//! box projections: a face point (normal = the face normal) or, in a concave corner (the foot of
//! a riser, the foot of the building), the edge itself (normal on the diagonal). On the
//! bisector of a convex corner both faces are equally near; the top face (larger n_z) is taken.
mod common;

use common::ModelArrays;
use std::path::Path;
use tsph_run::validate;

const DX: f64 = 0.05;
/// Tank interior x in [0, LX], y in [0, LY]; the model reaches LAT beyond it (under the walls).
const LX: f64 = 1.2;
const LY: f64 = 0.5;
const LAT: f64 = 0.15;
/// Tank wall top (m).
const TANK_TOP: f64 = 0.5;
/// The staircase: ground z = 0 for x < STEPS[0].0; step k occupies x >= STEPS[k].0 up to
/// z = STEPS[k].1 (risers of 2, 2, 1, 2 spacings; the last tread runs on under the x_max wall).
const STEPS: [(f64, f64); 4] = [(0.5, 0.1), (0.7, 0.2), (0.9, 0.25), (1.05, 0.35)];
/// Building, body 1: x, y in [0.15, 0.35], from the ground (its base 3 layers below) to 0.4 m.
const B_MIN: [f64; 3] = [0.15, 0.15, 0.0];
const B_MAX: [f64; 3] = [0.35, 0.35, 0.4];
/// Still-water level (m): covers steps 1-3 (depths 0.2, 0.1, 0.05 m), the step-4 riser pierces
/// the surface, 3/4 of the building height is under water.
const H: f64 = 0.3;
const RHO0: f64 = 1000.0;
const G: f64 = 9.81;

fn c(i: i64) -> f64 {
    (i as f64 + 0.5) * DX
}

fn n(v: f64) -> i64 {
    (v / DX).round() as i64
}

/// Terrain surface height at x.
fn ground(x: f64) -> f64 {
    STEPS
        .iter()
        .filter(|s| x >= s.0)
        .map(|s| s.1)
        .fold(0.0, f64::max)
}

fn in_building(x: [f64; 3]) -> bool {
    (0..3).all(|a| x[a] > B_MIN[a] && x[a] < B_MAX[a])
}

fn in_solid(x: [f64; 3]) -> bool {
    x[2] < ground(x[0]) || in_building(x)
}

type Aabb = ([f64; 3], [f64; 3]);

/// The air inside the tank as a union of (closed, possibly unbounded) boxes: one strip above
/// each tread, the ground strip split around the building.
fn air_boxes() -> Vec<Aabb> {
    let inf = f64::INFINITY;
    let x1 = STEPS[0].0;
    let mut v = vec![
        ([0.0, 0.0, 0.0], [B_MIN[0], LY, inf]),
        ([B_MAX[0], 0.0, 0.0], [x1, LY, inf]),
        ([0.0, 0.0, 0.0], [x1, B_MIN[1], inf]),
        ([0.0, B_MAX[1], 0.0], [x1, LY, inf]),
        ([0.0, 0.0, B_MAX[2]], [x1, LY, inf]),
    ];
    for (k, s) in STEPS.iter().enumerate() {
        let end = STEPS.get(k + 1).map_or(LX, |t| t.0);
        v.push(([s.0, 0.0, s.1], [end, LY, inf]));
    }
    v
}

/// Nearest point of the solid's surface (the closure of the air) to a point in the solid, and
/// its distance.
fn nearest_surface(air: &[Aabb], x: [f64; 3]) -> ([f64; 3], f64) {
    let mut best = ([0.0; 3], f64::INFINITY);
    for (lo, hi) in air {
        let q = [0, 1, 2].map(|a| x[a].clamp(lo[a], hi[a]));
        let d = (0..3).map(|a| (q[a] - x[a]).powi(2)).sum::<f64>().sqrt();
        // Ties (convex corner bisector): prefer the higher point, i.e. the top face.
        if d < best.1 - 1e-12 || (d < best.1 + 1e-12 && q[2] > best.0[2]) {
            best = (q, d);
        }
    }
    best
}

/// Distance from a point in the air to the solid (terrain boxes and the building box).
fn clearance(x: [f64; 3]) -> f64 {
    let inf = f64::INFINITY;
    let mut solid: Vec<Aabb> = vec![([-inf, -inf, -inf], [inf, inf, 0.0]), (B_MIN, B_MAX)];
    for s in STEPS {
        solid.push(([s.0, -inf, -inf], [inf, inf, s.1]));
    }
    solid
        .iter()
        .map(|(lo, hi)| {
            (0..3)
                .map(|a| (x[a].clamp(lo[a], hi[a]) - x[a]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(inf, f64::min)
}

/// Sites where the case's [tank] builds its own side walls (outside the tank in x or y, between
/// its bottom z = 0 and TANK_TOP): no model particle there.
fn tank_wall_site(x: [f64; 3]) -> bool {
    let outside = x[0] < 0.0 || x[0] > LX || x[1] < 0.0 || x[1] > LY;
    outside && x[2] > 0.0 && x[2] < TANK_TOP
}

/// Write the model folder; returns (n_boundary, n_fluid).
fn write_model(dir: &Path) -> (usize, usize) {
    let air = air_boxes();
    let mut m = ModelArrays::default();
    let (mut n_corner, mut zmin) = (0, f64::INFINITY);
    for k in n(-4.0 * DX)..n(B_MAX[2]) {
        for j in n(-LAT)..n(LY + LAT) {
            for i in n(-LAT)..n(LX + LAT) {
                let x = [c(i), c(j), c(k)];
                if !in_solid(x) || tank_wall_site(x) {
                    continue;
                }
                let (q, d) = nearest_surface(&air, x);
                if d > 3.0 * DX + 1e-9 {
                    continue;
                }
                let nv = [0, 1, 2].map(|a| (q[a] - x[a]) / d);
                // The building's sites (down to 3 layers under the ground) are body 1.
                let footprint = (0..2).all(|a| x[a] > B_MIN[a] && x[a] < B_MAX[a]);
                let body = if footprint && x[2] < B_MAX[2] { 1 } else { 0 };
                n_corner += (nv.iter().filter(|v| v.abs() > 1e-9).count() > 1) as usize;
                zmin = zmin.min(x[2]);
                m.push_wall(x, q, nv, body);
            }
        }
    }
    for k in 0..n(H) {
        for j in 0..n(LY) {
            for i in 0..n(LX) {
                let x = [c(i), c(j), c(k)];
                if !in_solid(x) {
                    m.fluid.push(x);
                }
            }
        }
    }
    let nb1 = m.body.iter().filter(|b| **b == 1).count();
    eprintln!(
        "model: {} wall particles ({} building, {n_corner} with an edge/corner normal), {} water",
        m.pos.len(),
        nb1,
        m.fluid.len()
    );
    let json = serde_json::json!({
        "crs": "EPSG:6677", "origin": [0.0, 0.0, 0.0], "spacing": DX, "layers": 3,
        "bounds": [[-LAT, -LAT, zmin - 0.5 * DX], [LX + LAT, LY + LAT, B_MAX[2]]],
        "bodies": [
            {"id": 0, "name": "terrain", "kind": "terrain"},
            {"id": 1, "name": "bldg-000001", "kind": "building", "height": B_MAX[2],
             "ground": 0.0, "base": -3.0 * DX, "top": B_MAX[2]}
        ]
    });
    common::write_model_folder(dir, &m, json);
    (m.pos.len(), m.fluid.len())
}

/// Pressure probes: name, position. On the building's x_min face (mid-face) and its y_min face
/// half a spacing from the vertical edge at x = 0.15 (the corner region), each 1 and 3 spacings
/// above the ground (depths 0.25 and 0.15 m); on the top of step 1 (mid-tread, depth 0.2 m).
const PROBES: [(&str, [f64; 3]); 5] = [
    ("p_face_x_deep", [0.15, 0.25, 0.05]),
    ("p_face_x_mid", [0.15, 0.25, 0.15]),
    ("p_corner_deep", [0.175, 0.15, 0.05]),
    ("p_corner_mid", [0.175, 0.15, 0.15]),
    ("p_step1_top", [0.6, 0.25, 0.1]),
];

fn case_text(end_time: f64) -> String {
    let mut s = format!(
        r#"
name = "stair-step-still-water"
dimension = 3
spacing = {DX}
end_time = {end_time}
output_interval = 0.1

[model]
path = "prep"
fluid = true
hydrostatic = true

[tank]
min = [0.0, 0.0, 0.0]
max = [{LX}, {LY}, {TANK_TOP}]
walls = ["x_min", "x_max", "y_min", "y_max"]
"#
    );
    for (name, x) in PROBES {
        s += &format!(
            "\n[[probe]]\ntype = \"pressure\"\nname = \"{name}\"\nposition = [{}, {}, {}]\n",
            x[0], x[1], x[2]
        );
    }
    s
}

/// Still water for 1 s (the issue's check): no leak in any snapshot, hydrostatic pressure on
/// the building faces and a step top, small volume drift, nothing removed.
#[test]
fn stair_step_terrain_and_building_hold_still_water() {
    still_water(1.0, "stairstep");
}

/// The same for 2 s. Found while writing the test above: after about 1.2 s single particles
/// got behind the risers just under their convex top edges (x = 0.70, top 0.20 and x = 0.90,
/// top 0.25), up to 0.16 dx behind the riser and 0.3 dx under the tread, in mirror-symmetric
/// pairs (12 particle-snapshots; 6 after the velocity safeguard also used nearby wall planes).
/// Fixed by the position safeguard `tsph_core::penetration::eject_from_walls` (a particle inside
/// a wall particle's lattice cell and behind its plane is put back).
#[test]
fn stair_step_still_water_2s_no_leak_at_convex_edges() {
    still_water(2.0, "stairstep2s");
}

fn still_water(end_time: f64, tag: &str) {
    let root = common::tmpdir(tag);
    let (nb, nf) = write_model(&root.join("prep"));
    let case_path = root.join("case.toml");
    std::fs::write(&case_path, case_text(end_time)).unwrap();
    let case = validate::load_case(&case_path).unwrap_or_else(|e| panic!("{e}"));
    let model = tsph_run::build::build(&case);
    assert_eq!(model.body_names[1], "terrain");
    assert_eq!(model.body_names[2], "bldg-000001");
    eprintln!("tank walls: {} particles", model.particles.len() - nb - nf);

    let out = root.join("run");
    let t0 = std::time::Instant::now();
    let s = tsph_run::runner::run(&case, &out, false, &mut ()).unwrap();
    eprintln!(
        "run: {} steps in {:.1} s, status {}, n_removed {}, volume drift {:.2e}",
        s.steps,
        t0.elapsed().as_secs_f64(),
        s.status,
        s.n_removed,
        s.volume_drift
    );
    assert_eq!(s.status, "completed", "{}", s.message);
    assert_eq!(
        s.n_removed, 0,
        "water left the domain through the model or tank walls"
    );
    assert_eq!(s.n_fluid, nf);

    // No leak, in every snapshot: no fluid particle under the terrain surface (below a tread or
    // behind a riser) or inside the building; report the smallest clearance to the solid.
    let snaps = common::snapshots(&out);
    assert!(snaps.len() >= 10, "{} snapshots", snaps.len());
    let mut leaks = vec![];
    let mut worst = (f64::INFINITY, [0.0; 3], 0.0);
    for path in &snaps {
        let sd = tsph_io::vtu::read_snapshot_arrays(path).unwrap();
        let (mut under, mut inside, mut outside) = (0, 0, 0);
        let (mut snap_min, mut snap_at, mut umax) = (f64::INFINITY, [0.0; 3], 0.0f64);
        let (mut u_at, mut n_fast) = ([0.0; 3], 0);
        for (((p, k), id), u) in sd.points.iter().zip(&sd.kind).zip(&sd.id).zip(&sd.velocity) {
            if *k != 0 {
                continue;
            }
            let speed = u.iter().map(|v| v * v).sum::<f64>().sqrt();
            if speed > umax {
                (umax, u_at) = (speed, *p);
            }
            n_fast += (speed > 0.1) as usize;
            if p[2] < ground(p[0]) {
                under += 1;
                leaks.push(format!(
                    "t={:.2} id {id} at {p:?} under the terrain (ground {})",
                    sd.time,
                    ground(p[0])
                ));
            } else if in_building(*p) {
                inside += 1;
                leaks.push(format!(
                    "t={:.2} id {id} at {p:?} inside the building",
                    sd.time
                ));
            } else {
                let cl = clearance(*p);
                if cl < snap_min {
                    (snap_min, snap_at) = (cl, *p);
                }
                if cl < worst.0 {
                    worst = (cl, *p, sd.time);
                }
            }
            outside += (p[0] < 0.0 || p[0] > LX || p[1] < 0.0 || p[1] > LY) as usize;
        }
        eprintln!(
            "t = {:.2}: {under} under the terrain, {inside} inside the building, {outside} outside the tank; \
             closest to the solid {:.2} dx at {snap_at:.3?}; max |u| {umax:.3} m/s at {u_at:.3?}, {n_fast} faster than 0.1 m/s",
            sd.time,
            snap_min / DX
        );
    }
    eprintln!(
        "smallest fluid clearance to terrain/building: {:.4} m = {:.2} dx at {:?} (t = {:.2})",
        worst.0,
        worst.0 / DX,
        worst.1,
        worst.2
    );
    // Hydrostatic pressure, mean over the last 0.4 s, against rho0 g (H - z). Tolerance from the
    // method's known bias: the free-surface Dirichlet condition p = 0 sits on the surface
    // particles, half a spacing below the true surface, so the pressure reads up to
    // rho0 g dx/2 low, a relative 0.5 dx / depth; plus 3 % for the wall (virtual-marker)
    // interpolation and the Shepard probe sum over wall and fluid particles. Fixed before the
    // first run.
    let mut probes = serde_json::Map::new();
    let mut bad = vec![];
    for (name, x) in PROBES {
        let depth = H - x[2];
        let expect = RHO0 * G * depth;
        let tol = 0.5 * DX / depth + 0.03;
        let p: Vec<f64> = common::probe(&out, name)
            .into_iter()
            .filter(|(t, _)| *t > end_time - 0.4)
            .map(|(_, v)| v)
            .collect();
        let mean = p.iter().sum::<f64>() / p.len() as f64;
        let rel = (mean - expect) / expect;
        eprintln!(
            "{name:14} at {x:?}: {mean:8.1} Pa vs rho0 g (H - z) = {expect:7.1} Pa ({:+.2} %, tolerance {:.1} %)",
            100.0 * rel,
            100.0 * tol
        );
        probes.insert(
            name.to_string(),
            serde_json::json!({"error": rel, "tolerance": tol}),
        );
        if rel.abs() >= tol {
            bad.push(format!(
                "{name} at {x:?}: {mean:.1} Pa vs {expect:.1} Pa ({:+.2} % > {:.1} %)",
                100.0 * rel,
                100.0 * tol
            ));
        }
    }
    let drift_tol = 0.01;
    common::save_results(
        "still_water_tests",
        &format!("stair_step_{end_time:.0}s"),
        serde_json::json!({
            "file": "stair_step.rs", "end_time": s.simulated_seconds, "dx": DX,
            "leaks": leaks.len(), "smallest_clearance_dx": worst.0 / DX,
            "probes": probes, "volume_drift": s.volume_drift,
            "tolerance": {"volume_drift": drift_tol},
        }),
    );
    assert!(
        leaks.is_empty(),
        "LEAK through the model walls ({} particle-snapshots; solver problem, not the test's \
         wall data: see stair_step_still_water_2s_no_leak_at_convex_edges):\n{}",
        leaks.len(),
        leaks.join("\n")
    );

    assert!(
        bad.is_empty(),
        "pressure not hydrostatic:\n{}",
        bad.join("\n")
    );
    assert!(
        s.volume_drift.abs() < drift_tol,
        "volume drift {}",
        s.volume_drift
    );
    let _ = std::fs::remove_dir_all(&root);
}
