//! The decomposition of a town model on N ranks without running it: a case's model tiled
//! `TX x TY` times in plan (a larger city of the same density), its occupied cells partitioned
//! as a decomposed run starts (`Partition::balanced`; the work of a cell: its particles if it
//! holds water, as the run's weights count fluid and wet-marker walls), and for each rank the halo
//! it asks of the others (`HaloRequest::build`: the 3^3 blocks around its particles' cells and
//! its wall particles' markers' cells), counted in particles. Prints per N the owned particles
//! and work per rank (mean, max), and the halo copies per rank (mean, max; fluid among them);
//! the JSON record also has the work (particles of wet cells) and the dry particles (the rest)
//! per rank, mean and max.
//! The input of the scaling model in docs/scaling.md.
//!
//! `partition_model CASE SNAPSHOT TX TY N... [--json FILE]` (a case with a prepared model,
//! e.g. the demo's; SNAPSHOT a .vtu of its run whose water replaces the initial water, or `-`:
//! the state at t = 0; the walls are the model's). `--json FILE` appends one JSON line with
//! the model and a row per N.
use tsph_core::dim::Dim;
use tsph_core::halo::{CellGeometry, HaloRequest};
use tsph_core::neighbours::CellGrid;
use tsph_core::particles::{Kind, Particles};
use tsph_core::partition::Partition;
use tsph_core::Vec3;
use tsph_run::{build, validate};

fn main() {
    let mut args: Vec<String> = std::env::args().collect();
    let json = args.iter().position(|a| a == "--json").map(|k| {
        let f = args.get(k + 1).cloned().expect("--json FILE");
        args.drain(k..k + 2);
        f
    });
    if args.len() < 6 {
        eprintln!("usage: partition_model CASE SNAPSHOT TX TY N...");
        std::process::exit(2);
    }
    let case = validate::load_case(std::path::Path::new(&args[1])).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let (tx, ty): (usize, usize) = (args[3].parse().unwrap(), args[4].parse().unwrap());
    let ranks: Vec<usize> = args[5..].iter().map(|s| s.parse().unwrap()).collect();
    let m = build::build(&case);
    let support = m.params.kernel().support();
    let mut base = m.particles;
    let mut t = 0.0;
    if args[2] != "-" {
        let snap = tsph_io::vtu::read_snapshot_arrays(std::path::Path::new(&args[2]))
            .unwrap_or_else(|e| panic!("{e}"));
        t = snap.time;
        let keep: Vec<bool> = base.kind.iter().map(|&k| k == Kind::Wall).collect();
        base.retain(&keep);
        let (rho, mass) = (case.physics.rho0, m.params.rho0 * case.spacing.powi(3));
        for (k, x) in snap.points.iter().enumerate() {
            if Kind::from_code(snap.kind[k]) == Some(Kind::Fluid) {
                base.push_fluid(Vec3::from_array(*x), Vec3::ZERO, rho, mass);
            }
        }
    }
    let parts = tiled(&base, tx, ty, case.spacing);
    // The order a decomposed run starts from: by cell of the global grid.
    let mut parts = parts;
    let perm = CellGrid::sort_order(&parts.pos, support, Dim::Three);
    parts.permute(&perm);
    let grid = CellGrid::build(&parts.pos, support, Dim::Three);
    let geom = CellGeometry::of_grid(&grid);
    // The occupied cells (runs of one key in the sorted order): keys, first particles, fluid.
    let pkey: Vec<u64> = parts.pos.iter().map(|&x| geom.key(x)).collect();
    assert!(pkey.windows(2).all(|w| w[0] <= w[1]), "sorted by cell");
    let (mut keys, mut starts) = (Vec::new(), Vec::new());
    for (i, &k) in pkey.iter().enumerate() {
        if keys.last() != Some(&k) {
            keys.push(k);
            starts.push(i);
        }
    }
    starts.push(parts.len());
    let range = |c: usize| starts[c]..starts[c + 1];
    let fluid_in = |c: usize| range(c).filter(|&i| parts.kind[i] == Kind::Fluid).count();
    // Work per cell: fluid particles, and wall particles where the cell holds water (the run's
    // weights count the walls with a wet marker).
    let weights: Vec<f64> = (0..keys.len())
        .map(|c| {
            let f = fluid_in(c);
            (if f > 0 { range(c).len() } else { 0 }) as f64
        })
        .collect();
    let n_fluid = parts.count(Kind::Fluid);
    println!(
        "model: {} at t = {t} s tiled {tx} x {ty}: {} particles ({n_fluid} fluid), {} occupied cells of {support:.3} m",
        case.name,
        parts.len(),
        keys.len()
    );
    println!("| ranks | particles per rank (mean / max) | work per rank max / mean | halo copies per rank (mean / max) | halo fluid (mean / max) | halo / owned (mean / max) |");
    println!("|---|---|---|---|---|---|");
    let mut rows = Vec::new();
    for &n in &ranks {
        let part = Partition::balanced(&keys, &weights, n).expect("a partition");
        let ranges = part.cell_ranges(&keys);
        let (mut owned, mut work, mut halo, mut halo_fluid) = (vec![], vec![], vec![], vec![]);
        let mut dry = vec![];
        for (r, cells) in ranges.iter().enumerate() {
            let (a, b) = (starts[cells.start], starts[cells.end]);
            let sub = slice(&parts, a..b);
            let req = HaloRequest::build(&sub, &geom, &part, r);
            let (mut h, mut hf) = (0usize, 0usize);
            for k in req.per_rank.iter().flatten() {
                if let Ok(c) = keys.binary_search(k) {
                    h += range(c).len();
                    hf += fluid_in(c);
                }
            }
            owned.push((b - a) as f64);
            work.push(weights[cells.clone()].iter().sum::<f64>());
            dry.push((b - a) as f64 - work.last().unwrap());
            halo.push(h as f64);
            halo_fluid.push(hf as f64);
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let max = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
        let ratio: Vec<f64> = halo
            .iter()
            .zip(&owned)
            .map(|(h, o)| h / o.max(1.0))
            .collect();
        println!(
            "| {n} | {:.0} / {:.0} | {:.3} | {:.0} / {:.0} | {:.0} / {:.0} | {:.3} / {:.3} |",
            mean(&owned),
            max(&owned),
            max(&work) / mean(&work),
            mean(&halo),
            max(&halo),
            mean(&halo_fluid),
            max(&halo_fluid),
            mean(&ratio),
            max(&ratio),
        );
        rows.push(serde_json::json!({
            "ranks": n,
            "particles_mean": mean(&owned), "particles_max": max(&owned),
            "work_max_over_mean": max(&work) / mean(&work),
            "work_mean": mean(&work), "work_max": max(&work),
            "dry_mean": mean(&dry), "dry_max": max(&dry),
            "halo_mean": mean(&halo), "halo_max": max(&halo),
            "halo_fluid_mean": mean(&halo_fluid), "halo_fluid_max": max(&halo_fluid),
            "halo_over_owned_mean": mean(&ratio), "halo_over_owned_max": max(&ratio),
        }));
    }
    if let Some(f) = json {
        use std::io::Write;
        let rec = serde_json::json!({
            "case": args[1], "snapshot": args[2], "time": t, "tiles": [tx, ty],
            "particles": parts.len(), "fluid": n_fluid, "cells": keys.len(),
            "cell_size": support, "rows": rows,
        });
        let mut out = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&f)
            .unwrap();
        writeln!(out, "{rec}").unwrap();
    }
}

/// `base` repeated `tx x ty` times in plan, each copy shifted by the base's plan extent plus
/// one spacing (walls keep their wall points and normals).
fn tiled(base: &Particles, tx: usize, ty: usize, dx: f64) -> Particles {
    let (mut lo, mut hi) = (Vec3::splat(f64::INFINITY), Vec3::splat(f64::NEG_INFINITY));
    for &x in &base.pos {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    let step = hi - lo + Vec3::splat(dx);
    let mut out = Particles::default();
    for i in 0..tx {
        for j in 0..ty {
            let s = Vec3::new(i as f64 * step.x, j as f64 * step.y, 0.0);
            push_all(&mut out, base, 0..base.len(), s);
        }
    }
    out.n_owned = out.len();
    out
}

/// The particles `range` of `parts` (as owned particles of a new set).
fn slice(parts: &Particles, range: std::ops::Range<usize>) -> Particles {
    let mut out = Particles::default();
    push_all(&mut out, parts, range, Vec3::ZERO);
    out.n_owned = out.len();
    out
}

fn push_all(out: &mut Particles, from: &Particles, range: std::ops::Range<usize>, shift: Vec3) {
    for k in range {
        let x = from.pos[k] + shift;
        match from.kind[k] {
            Kind::Wall => out.push_wall(
                x,
                from.wall_point[k] + shift,
                from.normal[k],
                from.body[k],
                from.rho[k],
                from.mass[k],
            ),
            _ => out.push_fluid(x, from.vel[k], from.rho[k], from.mass[k]),
        }
    }
}
