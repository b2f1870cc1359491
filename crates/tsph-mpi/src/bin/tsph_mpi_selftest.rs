//! Self-test of the MPI communicator: `mpirun -np 2 tsph_mpi_selftest` runs the checks (a line
//! each on rank 0, exit code 0 only if all pass on every rank); `--panic` makes rank 1 panic
//! while the others wait in a barrier, and the job must end with a non-zero code instead of
//! hanging (scripts/test-mpi.sh runs both under `timeout`).

use tsph_core::reduce::{self, BLOCK};
use tsph_mpi::{BlockLayout, Comm, MpiComm};

/// A deterministic pseudo-random line (xorshift64), of many magnitudes and both signs.
fn data(n: usize) -> Vec<f64> {
    let mut s: u64 = 0x9e3779b97f4a7c15;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let m = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            m * 10f64.powi((s % 13) as i32 - 6)
        })
        .collect()
}

/// Local lengths of an uneven split of n among p ranks: rank r holds the cuts
/// n r^2 / p^2 .. n (r + 1)^2 / p^2 (for p = 2: a quarter and three quarters).
fn uneven(n: usize, p: usize) -> Vec<u64> {
    let cut = |r: usize| (n as u128 * (r * r) as u128 / (p * p) as u128) as u64;
    (0..p).map(|r| cut(r + 1) - cut(r)).collect()
}

struct Checks<'a> {
    comm: &'a MpiComm,
    failed: usize,
}

impl Checks<'_> {
    /// Record a check: it passes only if it passes on every rank; rank 0 prints the line.
    fn check(&mut self, name: &str, ok_here: bool, detail: String) {
        let ok = self.comm.sum_u64(u64::from(!ok_here)) == 0;
        if !ok {
            self.failed += 1;
        }
        if self.comm.rank() == 0 {
            println!("{} {name}: {detail}", if ok { "ok  " } else { "FAIL" });
        }
    }
}

fn sums(c: &mut Checks, v: &[f64], lens: &[u64], label: &str) {
    let comm = c.comm;
    let layout = BlockLayout::new(comm, lens[comm.rank()] as usize);
    let local = &v[layout.local()];
    let serial = reduce::sum(v.len(), |i| v[i]);
    let global = layout.sum(comm, |i| local[i]);
    c.check(
        &format!("sum, {label}"),
        global.to_bits() == serial.to_bits() && layout.n_global() == v.len(),
        format!(
            "{global:e} vs serial {serial:e} (bits {:#x}), local lengths {lens:?}",
            serial.to_bits()
        ),
    );
    let f = |x: f64| [x, x * x, x.abs(), 1.0];
    let serial = reduce::sum_array(v.len(), |i| f(v[i]));
    let global = layout.sum_array(comm, |i| f(local[i]));
    c.check(
        &format!("sum_array of 4, {label}"),
        global.map(f64::to_bits) == serial.map(f64::to_bits),
        format!("{global:?}"),
    );
}

fn main() {
    let comm = tsph_mpi::init().unwrap_or_else(|e| {
        eprintln!("tsph_mpi_selftest: {e}");
        std::process::exit(2)
    });
    let (rank, size) = (comm.rank(), comm.size());
    if std::env::args().any(|a| a == "--panic") {
        panic_check(&comm);
    }
    let mut c = Checks {
        comm: &comm,
        failed: 0,
    };

    let ranks = comm.all_gather_u64(rank as u64);
    c.check(
        "rank/size",
        size >= 2 && ranks == (0..size as u64).collect::<Vec<_>>(),
        format!("{size} ranks, gathered ranks {ranks:?}"),
    );
    comm.barrier();
    c.check("barrier", true, "every rank passed".into());

    let n = 25 * BLOCK + 1234;
    let v = data(n);
    sums(&mut c, &v, &uneven(n, size), "uneven split");
    let mut last_only = vec![0; size];
    last_only[size - 1] = n as u64;
    sums(&mut c, &v, &last_only, "all on the last rank");
    if rank == 0 {
        // For contrast: each rank's own reduce::sum, added, changes the bits.
        let lens = uneven(n, size);
        let mut o = 0;
        let naive: f64 = lens
            .iter()
            .map(|&l| {
                let (a, b) = (o, o + l as usize);
                o = b;
                reduce::sum(b - a, |i| v[a + i])
            })
            .sum();
        let serial = reduce::sum(n, |i| v[i]);
        println!(
            "     (per-rank sums added: {naive:e}, {} bits from serial)",
            naive.to_bits().abs_diff(serial.to_bits())
        );
    }

    let x = if rank == 0 {
        f64::NAN
    } else {
        rank as f64 + 0.5
    };
    let (mx, mn) = (comm.max(x), comm.min(-(rank as f64) - 0.25));
    c.check(
        "max/min",
        (size == 1 || mx == size as f64 - 0.5) && mn == -(size as f64) + 0.75,
        format!("max {mx} (NaN on rank 0 ignored), min {mn}"),
    );
    let s = comm.sum_u64(rank as u64 + 1);
    c.check(
        "sum_u64",
        s == (size * (size + 1) / 2) as u64,
        format!("{s}"),
    );

    all_to_all(&mut c);

    let failed = c.failed;
    drop(comm);
    if failed > 0 {
        if rank == 0 {
            eprintln!("tsph_mpi_selftest: {failed} check(s) failed");
        }
        std::process::exit(1);
    }
}

/// The values rank `from` sends to rank `to` in the all-to-all checks: (from + 2 to) mod 4
/// values (rank 0 sends rank 0 nothing, rank 0 sends rank 1 two, rank 1 sends rank 0 one, rank 1
/// sends itself three), each naming the pair and its place.
fn pair_values(from: usize, to: usize) -> Vec<u64> {
    let n = (from + 2 * to) % 4;
    (0..n as u64)
        .map(|k| 1_000_000 * from as u64 + 1000 * to as u64 + k)
        .collect()
}

/// `Comm::all_to_all_u64` and `all_to_all_f64`: every rank sends every rank (itself included)
/// data of a length that depends on both, some of them empty, and checks what arrived from
/// each; the f64 values carry a fraction and a sign so that a conversion would show.
fn all_to_all(c: &mut Checks) {
    let comm = c.comm;
    let (rank, size) = (comm.rank(), comm.size());
    let send: Vec<Vec<u64>> = (0..size).map(|to| pair_values(rank, to)).collect();
    let got = comm.all_to_all_u64(&send);
    let want: Vec<Vec<u64>> = (0..size).map(|from| pair_values(from, rank)).collect();
    let lens: Vec<usize> = got.iter().map(Vec::len).collect();
    let empty = (0..size).any(|to| send[to].is_empty()) || got.iter().any(Vec::is_empty);
    c.check(
        "all_to_all_u64",
        got == want && comm.sum_u64(u64::from(empty)) > 0,
        format!("rank {rank} received lengths {lens:?} (an empty message among them)"),
    );
    let f = |v: &[u64]| -> Vec<f64> { v.iter().map(|&x| -(x as f64) - 0.375).collect() };
    let send_f: Vec<Vec<f64>> = send.iter().map(|v| f(v)).collect();
    let got_f = comm.all_to_all_f64(&send_f);
    let want_f: Vec<Vec<f64>> = want.iter().map(|v| f(v)).collect();
    let bits = |v: &[Vec<f64>]| -> Vec<Vec<u64>> {
        v.iter()
            .map(|w| w.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    c.check(
        "all_to_all_f64",
        bits(&got_f) == bits(&want_f),
        format!("rank {rank} received lengths {lens:?}, bit for bit"),
    );
    // Everything empty: lengths 0 everywhere.
    let none = comm.all_to_all_f64(&vec![Vec::new(); size]);
    c.check(
        "all_to_all_f64, all empty",
        none.len() == size && none.iter().all(Vec::is_empty),
        format!("{size} empty messages"),
    );
}

/// Rank 1 panics; the others wait in a barrier that it never reaches. Without init's panic hook
/// the job would hang there.
fn panic_check(comm: &MpiComm) -> ! {
    comm.barrier();
    if comm.rank() == 0 {
        println!("panic check: rank 1 panics, the other ranks wait in a barrier");
    }
    if comm.rank() == 1 {
        panic!("deliberate panic on rank 1 (tsph_mpi_selftest --panic)");
    }
    comm.barrier();
    comm.abort(
        3,
        "panic check: the barrier returned, so no rank panicked (run it on 2 ranks)",
    )
}
