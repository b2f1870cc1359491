//! The cost of the communication calls the distributed solver makes, through the [`Comm`] trait
//! (so what is timed is what a run will pay, the crate's locking and buffer handling included):
//!
//! `mpirun -np 2 tsph_mpi_bench [--json FILE]` (2 ranks or more; rank 0 prints and writes):
//! - `all_to_all_f64` with n f64 values from every rank to every other (the halo exchange of p
//!   in each PPE iteration and of the particle data each step): the time per call for n = 1
//!   (latency) up to 2^20 (8 MiB per message: bandwidth = bytes sent by one rank / time);
//! - `max` of one f64 (the global time step, each step);
//! - `BlockLayout::sum` of a line of 2^20 values split evenly (a BiCGSTAB dot product: two to
//!   four per iteration), against `reduce::sum` of the rank's own part (the work without the
//!   communication).
//!
//! Each figure is the median of `REPEATS` timed calls after `WARMUP` untimed ones; the record
//! (one JSON line per run with `--json`, appended) carries the rank count, the host's load
//! average before and after, and every figure, for docs/scaling.md (`python -m
//! validation.report mpi_bench --write`).

use std::io::Write;
use std::time::Instant;
use tsph_core::reduce;
use tsph_mpi::{BlockLayout, Comm, MpiComm};

const WARMUP: usize = 20;
const REPEATS: usize = 200;

/// Median wall time (s) of `f` over REPEATS calls, every rank in step (a barrier before each).
fn timed(comm: &MpiComm, mut f: impl FnMut()) -> f64 {
    for _ in 0..WARMUP {
        f();
    }
    let mut t: Vec<f64> = (0..REPEATS)
        .map(|_| {
            comm.barrier();
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    // The slowest rank's median: a collective costs what its last rank waits.
    comm.max(t[REPEATS / 2])
}

fn load_average() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(f64::NAN)
}

fn main() {
    let comm = tsph_mpi::init().unwrap_or_else(|e| {
        eprintln!("tsph_mpi_bench: {e}");
        std::process::exit(2)
    });
    let args: Vec<String> = std::env::args().collect();
    let json = args
        .iter()
        .position(|a| a == "--json")
        .and_then(|k| args.get(k + 1).cloned());
    let (rank, size) = (comm.rank(), comm.size());
    if size < 2 {
        eprintln!("tsph_mpi_bench: run it with mpirun -np 2 (or more)");
        std::process::exit(2)
    }
    let load_before = load_average();
    let mut exchange = Vec::new();
    for shift in [0u32, 4, 8, 12, 16, 20] {
        let n = 1usize << shift;
        let send: Vec<Vec<f64>> = (0..size)
            .map(|s| {
                if s == rank {
                    vec![]
                } else {
                    vec![rank as f64; n]
                }
            })
            .collect();
        let t = timed(&comm, || {
            let got = comm.all_to_all_f64(&send);
            assert_eq!(got.iter().map(Vec::len).sum::<usize>(), n * (size - 1));
        });
        let bytes = (8 * n * (size - 1)) as f64;
        exchange.push((n, t, bytes / t));
    }
    let t_max = timed(&comm, || {
        std::hint::black_box(comm.max(rank as f64));
    });
    let n_line = 1usize << 20;
    let line: Vec<f64> = (0..n_line).map(|i| (i as f64).sin()).collect();
    let layout = BlockLayout::new(&comm, n_line / size + usize::from(rank < n_line % size));
    let start = (0..rank)
        .map(|r| n_line / size + usize::from(r < n_line % size))
        .sum::<usize>();
    let local = &line[start..start + layout.local().len()];
    let t_sum = timed(&comm, || {
        std::hint::black_box(layout.sum(&comm, |i| local[i]));
    });
    let t_local = timed(&comm, || {
        std::hint::black_box(reduce::sum(local.len(), |i| local[i]));
    });
    let load_after = load_average();
    if rank == 0 {
        println!("tsph_mpi_bench: {size} ranks, load average {load_before:.2} / {load_after:.2}");
        for &(n, t, bw) in &exchange {
            println!(
                "  all_to_all_f64, {n:>8} values to each other rank: {:>10.2} us, {:>8.3} GB/s",
                t * 1e6,
                bw / 1e9
            );
        }
        println!("  max of one f64: {:.2} us", t_max * 1e6);
        println!(
            "  BlockLayout::sum of 2^20 values: {:.1} us (the rank's own reduce::sum: {:.1} us)",
            t_sum * 1e6,
            t_local * 1e6
        );
        if let Some(path) = json {
            let ex: Vec<String> = exchange
                .iter()
                .map(|&(n, t, bw)| {
                    format!(r#"{{"values":{n},"seconds":{t:e},"bytes_per_second":{bw:e}}}"#)
                })
                .collect();
            let rec = format!(
                r#"{{"ranks":{size},"load_before":{load_before},"load_after":{load_after},"repeats":{REPEATS},"all_to_all_f64":[{}],"max_seconds":{t_max:e},"block_sum_values":{n_line},"block_sum_seconds":{t_sum:e},"local_sum_seconds":{t_local:e}}}"#,
                ex.join(",")
            );
            let mut f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .unwrap_or_else(|e| panic!("{path}: {e}"));
            writeln!(f, "{rec}").unwrap();
        }
    }
}
