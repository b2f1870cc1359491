use super::*;
use crate::comm::SerialComm;
use crate::neighbours::CellGrid;
use crate::particles::NO_BODY;
use crate::testing::{cases, partition, run_ranks};

/// Every field of particle i of `a` equals particle j of `b`, floats bit for bit; the fields
/// named by an exhaustive pattern, so that a new field fails to compile here too.
fn same_particle(a: &Particles, i: usize, b: &Particles, j: usize) -> Result<(), String> {
    let Particles {
        pos,
        vel,
        rho,
        p,
        p_rate,
        mass,
        kind,
        surface,
        id,
        wall_point,
        normal,
        body,
        n_owned: _,
        next_id: _,
    } = a;
    let v3 = |x: Vec3| x.to_array().map(f64::to_bits);
    let checks = [
        ("pos", v3(pos[i]) == v3(b.pos[j])),
        ("vel", v3(vel[i]) == v3(b.vel[j])),
        ("rho", rho[i].to_bits() == b.rho[j].to_bits()),
        ("p", p[i].to_bits() == b.p[j].to_bits()),
        ("p_rate", p_rate[i].to_bits() == b.p_rate[j].to_bits()),
        ("mass", mass[i].to_bits() == b.mass[j].to_bits()),
        ("kind", kind[i] == b.kind[j]),
        ("surface", surface[i] == b.surface[j]),
        ("id", id[i] == b.id[j]),
        ("wall_point", v3(wall_point[i]) == v3(b.wall_point[j])),
        ("normal", v3(normal[i]) == v3(b.normal[j])),
        ("body", body[i] == b.body[j]),
    ];
    match checks.iter().find(|c| !c.1) {
        None => Ok(()),
        Some((f, _)) => Err(format!("particle id {} differs in {f}", id[i])),
    }
}

/// Give every field a value of the particle's own (from its id), so that a field not carried,
/// or carried into another particle's slot, shows: velocities, pressures, a surface flag, some
/// fluid turned inflow, body ids of both signs, a NaN payload and a negative zero.
fn decorate(p: &mut Particles) {
    for i in 0..p.len() {
        let k = p.id[i];
        let f = k as f64;
        p.vel[i] = Vec3::new(1e-3 * f, -f, 0.5 + f * 1e-7);
        p.rho[i] = 1000.0 + 1e-6 * f;
        p.p[i] = if k.is_multiple_of(11) { -0.0 } else { 1.1 * f };
        p.p_rate[i] = if k.is_multiple_of(13) {
            f64::from_bits(0x7ff8_0000_0000_0000 | k)
        } else {
            -f
        };
        p.surface[i] = k.is_multiple_of(3);
        if p.kind[i] == Kind::Fluid && k.is_multiple_of(7) {
            p.kind[i] = Kind::Inflow;
        }
        if p.kind[i] == Kind::Wall {
            p.body[i] = (k % 5) as i32 - 2;
        } else {
            p.body[i] = NO_BODY;
        }
    }
}

/// The global particle index of each id.
fn index_of(global: &Particles) -> std::collections::HashMap<u64, usize> {
    global.id.iter().enumerate().map(|(i, &k)| (k, i)).collect()
}

/// The particles of `global` whose cell `partition` gives to `rank`, in order.
fn owned_part(
    global: &Particles,
    geom: &CellGeometry,
    partition: &Partition,
    rank: usize,
) -> Particles {
    let mut p = global.clone();
    let keep: Vec<bool> = p
        .pos
        .iter()
        .map(|&x| partition.rank_of(geom.key(x)) == rank)
        .collect();
    p.retain(&keep);
    p
}

/// Each id of `global` owned by exactly one rank, and every owned particle equal to the global
/// one in every field, and owned by the rank of its cell.
fn check_owned(
    name: &str,
    global: &Particles,
    ranks: &[Particles],
    geom: &CellGeometry,
    partition: &Partition,
) {
    let at = index_of(global);
    let mut seen = vec![0u32; global.len()];
    for (r, p) in ranks.iter().enumerate() {
        for i in 0..p.n_owned {
            let g = at[&p.id[i]];
            seen[g] += 1;
            same_particle(p, i, global, g).unwrap_or_else(|e| panic!("{name}, rank {r}: {e}"));
            assert_eq!(
                partition.rank_of(geom.key(p.pos[i])),
                r,
                "{name}: rank {r} owns id {} of another rank's cell",
                p.id[i]
            );
        }
    }
    let wrong: Vec<usize> = (0..seen.len()).filter(|&g| seen[g] != 1).collect();
    assert!(
        wrong.is_empty(),
        "{name}: {} particles not owned exactly once (first id {})",
        wrong.len(),
        global.id[wrong[0]]
    );
}

fn decorated_cases() -> Vec<(&'static str, Particles, CellGrid)> {
    cases()
        .into_iter()
        .map(|(name, mut p, grid, _)| {
            decorate(&mut p);
            (name, p, grid)
        })
        .collect()
}

/// Every `Wire` value comes back with its bits, edge values included; the codes of the
/// non-float fields are their values.
#[test]
fn wire_values_round_trip_bit_for_bit() {
    fn rt<T: Wire>(x: T) -> T {
        let mut w = Vec::new();
        x.put(&mut w);
        assert_eq!(w.len(), T::WORDS);
        T::get(&w)
    }
    for x in [
        0.0,
        -0.0,
        1.5,
        f64::MIN_POSITIVE / 4.0,
        f64::INFINITY,
        f64::from_bits(0x7ff0_0000_0000_0001),
    ] {
        assert_eq!(rt(x).to_bits(), x.to_bits());
    }
    let v = Vec3::new(-0.0, f64::from_bits(0xfff8_0000_dead_beef), 3.25);
    assert_eq!(
        rt(v).to_array().map(f64::to_bits),
        v.to_array().map(f64::to_bits)
    );
    for x in [0u64, 1, u64::MAX, 0x7ff8_0000_0000_0000] {
        assert_eq!(rt(x), x);
    }
    for x in [i32::MIN, -1, 0, 7, i32::MAX] {
        assert_eq!(rt(x), x);
    }
    for x in [false, true] {
        assert_eq!(rt(x), x);
    }
    for k in [Kind::Fluid, Kind::Wall, Kind::Inflow] {
        assert_eq!(rt(k), k);
        assert_eq!(Kind::from_code(k as u8), Some(k));
    }
    assert_eq!(Kind::from_code(3), None);
}

/// The message carries every array of `Particles`: the bytes of the visited arrays are the
/// bytes `bytes_per_particle` counts (its own list, written by hand), 12 arrays and 20 words;
/// a pack/unpack round trip of a decorated tank gives every particle back, field by field.
#[test]
fn the_message_is_the_whole_particle() {
    struct Count {
        bytes: usize,
        names: Vec<&'static str>,
    }
    impl ArrayVisitor for Count {
        fn visit<T: Wire>(&mut self, name: &'static str, _: &[T]) {
            self.bytes += std::mem::size_of::<T>();
            self.names.push(name);
        }
    }
    let mut c = Count {
        bytes: 0,
        names: Vec::new(),
    };
    Particles::default().visit_arrays(&mut c);
    assert_eq!(c.bytes, Particles::bytes_per_particle(), "{:?}", c.names);
    assert_eq!(c.names.len(), 12, "{:?}", c.names);
    assert_eq!(words_per_particle(), 20);

    let (_, global, _) = decorated_cases().swap_remove(1);
    let idx: Vec<usize> = (0..global.len()).rev().step_by(3).collect();
    let mut buf = Vec::new();
    pack(&global, &idx, &mut buf);
    assert_eq!(buf.len(), idx.len() * words_per_particle());
    let mut back = global.clone();
    back.n_owned = 5;
    back.drop_halo();
    assert_eq!(unpack_append(&mut back, &buf), idx.len());
    assert_eq!((back.n_owned, back.len()), (5, 5 + idx.len()));
    for (k, &g) in idx.iter().enumerate() {
        same_particle(&back, 5 + k, &global, g).unwrap();
    }
    // The comparison can tell: one changed field is found.
    back.p_rate[5] = 0.5;
    assert!(same_particle(&back, 5, &global, idx[0]).is_err());
}

/// (a) After `Halo::build` on 2, 3 and 4 ranks (2D and 3D tank), every particle is owned by one
/// rank only, unchanged, and every halo copy equals its global particle in every field, is of
/// another rank's cell, and appears once per rank; the send lists and receive counts agree
/// between the ranks; building again gives the same set (the old copies are dropped first).
#[test]
fn halo_build_owns_each_particle_once_and_copies_every_field() {
    for (name, global, grid) in decorated_cases() {
        let geom = CellGeometry::of_grid(&grid);
        let at = index_of(&global);
        for n in [2, 3, 4] {
            let part = partition(&global, &grid, n);
            let out = run_ranks(n, |comm| {
                let mut p = owned_part(&global, &geom, &part, comm.rank());
                let h = Halo::build(&mut p, &geom, &part, comm);
                let again = p.clone();
                let h2 = Halo::build(&mut p, &geom, &part, comm);
                assert_eq!(h, h2);
                assert_eq!(p.len(), again.len());
                (p, h)
            });
            let label = format!("{name}, {n} ranks");
            let (parts, halos): (Vec<Particles>, Vec<Halo>) = out.into_iter().unzip();
            check_owned(&label, &global, &parts, &geom, &part);
            for (r, (p, h)) in parts.iter().zip(&halos).enumerate() {
                assert_eq!(h.n_owned(), p.n_owned);
                assert_eq!(p.len(), p.n_owned + h.n_halo(), "{label}, rank {r}");
                assert!(h.n_halo() > 0, "{label}, rank {r}: no halo");
                let mut ids: Vec<u64> = p.id.clone();
                ids.sort_unstable();
                ids.dedup();
                assert_eq!(ids.len(), p.len(), "{label}, rank {r}: an id twice");
                // The copies come from rank 0 up, each block of its sender's cells.
                let mut i = p.n_owned;
                for s in 0..n {
                    assert_eq!(h.recv_counts()[s], halos[s].send_lists()[r].len());
                    for k in 0..h.recv_counts()[s] {
                        let g = at[&p.id[i + k]];
                        same_particle(p, i + k, &global, g)
                            .unwrap_or_else(|e| panic!("{label}, rank {r}, copy: {e}"));
                        assert_eq!(part.rank_of(geom.key(p.pos[i + k])), s);
                        assert_eq!(parts[s].id[halos[s].send_lists()[r][k]], p.id[i + k]);
                    }
                    i += h.recv_counts()[s];
                }
            }
        }
    }
}

/// (b) A field set to f(id) on the owners and to NaN on the copies reads f(id) on every copy
/// after `refresh_f64` (p) and `refresh_vec3` (vel); the owned values are untouched.
#[test]
fn refresh_brings_the_owners_values_to_every_copy() {
    let f = |k: u64| 0.25 * k as f64 - 3.0;
    let g = |k: u64| Vec3::new(k as f64, -(k as f64) * 0.5, 1.0 / (k as f64 + 1.0));
    for (name, global, grid) in decorated_cases() {
        let geom = CellGeometry::of_grid(&grid);
        for n in [2, 3, 4] {
            let part = partition(&global, &grid, n);
            let out = run_ranks(n, |comm| {
                let mut p = owned_part(&global, &geom, &part, comm.rank());
                let h = Halo::build(&mut p, &geom, &part, comm);
                for i in 0..p.len() {
                    let owned = i < p.n_owned;
                    p.p[i] = if owned { f(p.id[i]) } else { f64::NAN };
                    p.vel[i] = if owned { g(p.id[i]) } else { Vec3::NAN };
                }
                h.refresh_f64(comm, &mut p.p);
                h.refresh_vec3(comm, &mut p.vel);
                p
            });
            for (r, p) in out.iter().enumerate() {
                for i in 0..p.len() {
                    assert_eq!(
                        p.p[i].to_bits(),
                        f(p.id[i]).to_bits(),
                        "{name}, {n} ranks, rank {r}, id {}",
                        p.id[i]
                    );
                    assert_eq!(
                        p.vel[i],
                        g(p.id[i]),
                        "{name}, {n} ranks, rank {r}, id {}",
                        p.id[i]
                    );
                }
                assert!(p.len() > p.n_owned);
            }
        }
    }
}

/// A seeded displacement of up to one cell edge per axis (0 in y in 2D), from the id alone.
fn shift(k: u64, cell: f64, two_d: bool) -> Vec3 {
    let mut s = k.wrapping_mul(0x9e3779b97f4a7c15) ^ 0x2545f4914f6cdd1d;
    let mut u = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        ((s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * cell
    };
    let v = Vec3::new(u(), u(), u());
    if two_d {
        Vec3::new(v.x, 0.0, v.z)
    } else {
        v
    }
}

/// (c) Particles moved by up to a cell (with a halo built before, which migration drops), and
/// a whole case held by rank 0: after `migrate` every particle is owned by the rank of its cell
/// exactly once with every field unchanged, in the global order restricted to its particles
/// (the ranks held contiguous ranges of that order), the counts sent and received agree, and
/// some particles did move between ranks.
#[test]
fn migration_gives_every_particle_to_the_rank_of_its_cell() {
    for (name, global, grid) in decorated_cases() {
        let geom = CellGeometry::of_grid(&grid);
        let mut moved = global.clone();
        let two_d = geom.dim == crate::dim::Dim::Two;
        for i in 0..moved.len() {
            moved.pos[i] += shift(moved.id[i], geom.cell, two_d);
        }
        for n in [2, 3, 4] {
            let part = partition(&global, &grid, n);
            let out = run_ranks(n, |comm| {
                let mut p = owned_part(&global, &geom, &part, comm.rank());
                Halo::build(&mut p, &geom, &part, comm);
                for i in 0..p.n_owned {
                    p.pos[i] += shift(p.id[i], geom.cell, two_d);
                }
                let m = migrate(&mut p, &geom, &part, comm);
                // Scattering from one rank: rank 0 holds everything, the others nothing.
                let mut q = if comm.rank() == 0 {
                    global.clone()
                } else {
                    Particles::default()
                };
                let m0 = migrate(&mut q, &geom, &part, comm);
                (p, m, q, m0)
            });
            let label = format!("{name}, {n} ranks");
            let parts: Vec<Particles> = out.iter().map(|o| o.0.clone()).collect();
            check_owned(&format!("{label}, moved"), &moved, &parts, &geom, &part);
            let scattered: Vec<Particles> = out.iter().map(|o| o.2.clone()).collect();
            check_owned(
                &format!("{label}, scattered"),
                &global,
                &scattered,
                &geom,
                &part,
            );
            let mut crossed = 0;
            for r in 0..n {
                assert_eq!(parts[r].n_owned, parts[r].len());
                // The global order (the ranks held its ranges) restricted to the new owner's
                // particles: received from lower ranks first, then the kept, then from higher.
                let want: Vec<u64> = (0..moved.len())
                    .filter(|&i| part.rank_of(geom.key(moved.pos[i])) == r)
                    .map(|i| moved.id[i])
                    .collect();
                assert_eq!(parts[r].id, want, "{label}: rank {r}'s order");
                for s in 0..n {
                    assert_eq!(out[r].1.sent[s], out[s].1.received[r], "{label}");
                    assert_eq!(out[r].3.sent[s], out[s].3.received[r], "{label}");
                    crossed += out[r].1.sent[s];
                }
                assert_eq!(out[r].1.sent[r], 0);
            }
            assert!(crossed > 0, "{label}: no particle changed rank");
        }
    }
}

/// (d) One rank: no halo, refresh and migration change nothing, through `SerialComm` and a
/// one-rank `ThreadComm` alike.
#[test]
fn one_rank_is_a_no_op() {
    for (name, global, grid) in decorated_cases() {
        let geom = CellGeometry::of_grid(&grid);
        let part = partition(&global, &grid, 1);
        let check = |comm: &dyn Comm| {
            let mut p = global.clone();
            let h = Halo::build(&mut p, &geom, &part, comm);
            assert_eq!(
                (h.n_halo(), h.n_sent(), p.len(), p.n_owned),
                (0, 0, global.len(), global.len()),
                "{name}"
            );
            let mut vals = p.p.clone();
            h.refresh_f64(comm, &mut vals);
            assert_eq!(
                vals.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                p.p.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            let m = migrate(&mut p, &geom, &part, comm);
            assert_eq!(
                m,
                Migration {
                    sent: vec![0],
                    received: vec![0]
                }
            );
            assert_eq!(p.len(), global.len());
            for i in 0..p.len() {
                same_particle(&p, i, &global, i).unwrap_or_else(|e| panic!("{name}: {e}"));
            }
        };
        check(&SerialComm);
        run_ranks(1, |c| check(c));
    }
}
