//! A case run domain-decomposed: `mpirun -np N tsph_mpi_run CASE.toml --out DIR [--spacing DX]
//! [--t-end T] [--threads K] [--prepared MODEL]` (MODEL: the folder a case's `[model] prepare`
//! configuration was prepared into, by `tsunamisph run` before it hands over), or continued
//! from its checkpoints on as many ranks as wrote them:
//! `mpirun -np N tsph_mpi_run --resume DIR [--threads K]` (the case is DIR/case.toml; tsph-run
//! `runner::run_ranks`: what it supports and what it writes). `tsunamisph run` started under `mpirun` hands its arguments to this program
//! (python/tsunamisph/run/mpi.py). Rank 0 prints the progress and the summary; a bad case file
//! gets one message from rank 0 and every rank ends with code 2, and a failure during the run
//! on any rank ends the whole job with its message (no rank is left waiting).

use std::path::PathBuf;
use std::time::Instant;
use tsph_core::comm_meter::{Metered, KINDS};
use tsph_mpi::{Comm, MpiComm};
use tsph_run::runner::{run_ranks, Progress, ProgressInfo, Summary};

const USAGE: &str = "usage: tsph_mpi_run CASE.toml --out DIR [--spacing DX] [--t-end T] \
                     [--threads K] [--prepared MODEL] | tsph_mpi_run --resume DIR [--threads K]";

struct Args {
    case: PathBuf,
    out: PathBuf,
    resume: bool,
    spacing: Option<f64>,
    t_end: Option<f64>,
    threads: Option<usize>,
    prepared: Option<PathBuf>,
}

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let (mut case, mut out, mut spacing, mut t_end, mut threads) = (None, None, None, None, None);
    let (mut resume, mut prepared) = (None, None);
    let number = |name: &str, v: Option<String>| -> Result<f64, String> {
        let v = v.ok_or(format!("{name} needs a value; {USAGE}"))?;
        v.parse().map_err(|_| format!("{name} {v}: not a number"))
    };
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--out" => out = Some(PathBuf::from(it.next().ok_or(USAGE)?)),
            "--resume" => resume = Some(PathBuf::from(it.next().ok_or(USAGE)?)),
            "--spacing" => spacing = Some(number("--spacing", it.next())?),
            "--t-end" => t_end = Some(number("--t-end", it.next())?),
            "--threads" => threads = Some(number("--threads", it.next())? as usize),
            "--prepared" => prepared = Some(PathBuf::from(it.next().ok_or(USAGE)?)),
            _ if arg.starts_with("--") => return Err(format!("unknown option {arg}; {USAGE}")),
            _ => case = Some(PathBuf::from(arg)),
        }
    }
    if let Some(dir) = resume {
        if case.is_some()
            || out.is_some()
            || spacing.is_some()
            || t_end.is_some()
            || prepared.is_some()
        {
            return Err(format!(
                "--resume DIR continues the run's own case: no case file, --out, --spacing, \
                 --t-end or --prepared with it; {USAGE}"
            ));
        }
        return Ok(Args {
            case: dir.join("case.toml"),
            out: dir,
            resume: true,
            spacing,
            t_end,
            threads,
            prepared: None,
        });
    }
    Ok(Args {
        case: case.ok_or(USAGE)?,
        out: out.ok_or(format!("--out DIR is needed; {USAGE}"))?,
        resume: false,
        spacing,
        t_end,
        threads,
        prepared,
    })
}

/// Rank 0's progress line, every 10 s of wall clock and at the end.
struct Print {
    last: Instant,
}

impl Progress for Print {
    fn update(&mut self, info: &ProgressInfo) -> bool {
        if self.last.elapsed().as_secs_f64() > 10.0 || info.time >= info.end_time {
            println!(
                "    t = {:.4} / {:.4} s, step {}, dt {:.2e} s, PPE {} it, {:.0} s",
                info.time,
                info.end_time,
                info.step,
                info.dt,
                info.ppe_iterations,
                info.wall_seconds
            );
            self.last = Instant::now();
        }
        true
    }
}

fn main() {
    let comm = tsph_mpi::init().unwrap_or_else(|e| {
        eprintln!("tsph_mpi_run: {e}");
        std::process::exit(2)
    });
    let code = run(&comm);
    drop(comm);
    std::process::exit(code);
}

fn run(comm: &MpiComm) -> i32 {
    // Arguments and the case are checked the same way on every rank before any collective:
    // rank 0 prints the one message and every rank ends cleanly.
    let checked = parse_args().and_then(|args| {
        let mut case = tsph_run::validate::load_case_prepared(&args.case, args.prepared.as_deref())
            .map_err(|e| e.to_string())?;
        let file = args.case.display().to_string();
        tsph_run::validate::apply_overrides(&mut case, &file, args.spacing, args.t_end)
            .map_err(|e| e.to_string())?;
        Ok((args, case))
    });
    let (args, case) = match checked {
        Ok(v) => v,
        Err(e) => {
            if comm.rank() == 0 {
                eprintln!("tsph_mpi_run: {e}");
            }
            return 2;
        }
    };
    // Past here a failure may be one rank's: it ends the whole job.
    let fail = |msg: String| -> ! { comm.abort(2, &format!("tsph_mpi_run: {msg}")) };
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .unwrap_or_else(|e| fail(e.to_string()));
    }
    let mut progress = Print {
        last: Instant::now(),
    };
    let metered = Metered::new(comm);
    let summary = run_ranks(&case, &args.out, args.resume, &mut progress, &metered)
        .unwrap_or_else(|e| fail(format!("{}: {e}", args.out.display())));
    if !args.resume {
        communication(comm, &metered, &summary, &args.out)
            .unwrap_or_else(|e| fail(format!("{}: {e}", args.out.display())));
    }
    if comm.rank() == 0 {
        println!(
            "{}: {} steps, t = {:.4} s, {} fluid + {} wall particles on {} ranks, PPE {:.1} \
             it; results in {}",
            summary.status,
            summary.steps,
            summary.simulated_seconds,
            summary.n_fluid,
            summary.n_wall,
            comm.size(),
            summary.ppe_iterations_mean,
            args.out.display()
        );
    }
    i32::from(summary.status != "completed")
}

/// `DIR/communication.json` (rank 0) and a line: per kind of collective, the calls, seconds and
/// bytes sent of every rank over the run (`tsph_core::comm_meter`), and per step the bytes the
/// busiest rank sent and the largest time a rank spent in collectives, against the step's wall
/// time. Not written for a resumed run (its counts would cover only the resumed steps).
/// Collective.
fn communication(
    comm: &MpiComm,
    metered: &Metered,
    summary: &Summary,
    dir: &std::path::Path,
) -> std::io::Result<()> {
    let mine = metered.report();
    let (n, k) = (comm.size(), mine.len());
    let local: Vec<f64> = mine
        .iter()
        .flat_map(|m| [m.calls as f64, m.seconds, m.bytes_sent as f64])
        .collect();
    let all = comm.all_gather_f64(&local, &vec![3 * k; n]);
    if comm.rank() != 0 {
        return Ok(());
    }
    let at = |r: usize, kind: usize, f: usize| all[r * 3 * k + 3 * kind + f];
    let steps = summary.steps.max(1) as f64;
    let per_rank = |f: usize| -> Vec<f64> {
        (0..n)
            .map(|r| (0..k).map(|kind| at(r, kind, f)).sum())
            .collect()
    };
    let (seconds, bytes) = (per_rank(1), per_rank(2));
    let max = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
    let kinds: Vec<serde_json::Value> = (0..k)
        .map(|kind| {
            serde_json::json!({
                "kind": KINDS[kind],
                "calls_per_rank": (0..n).map(|r| at(r, kind, 0)).collect::<Vec<_>>(),
                "seconds_per_rank": (0..n).map(|r| at(r, kind, 1)).collect::<Vec<_>>(),
                "bytes_sent_per_rank": (0..n).map(|r| at(r, kind, 2)).collect::<Vec<_>>(),
            })
        })
        .collect();
    let wall = summary.wall_clock_seconds;
    let doc = serde_json::json!({
        "ranks": n,
        "steps": summary.steps,
        "wall_clock_seconds": wall,
        "seconds_per_step": wall / steps,
        "bytes_sent_per_step_max_rank": max(&bytes) / steps,
        "communication_seconds_per_step_max_rank": max(&seconds) / steps,
        "communication_share_max_rank": if wall > 0.0 { max(&seconds) / wall } else { 0.0 },
        "kinds": kinds,
    });
    let text = serde_json::to_string_pretty(&doc).map_err(std::io::Error::other)?;
    tsph_io::write_atomic(&dir.join("communication.json"), text.as_bytes())?;
    println!(
        "communication: {:.2} MB sent per step by the busiest rank, {:.1} ms per step in \
         collectives ({:.1} % of the wall clock); {}",
        max(&bytes) / steps / 1e6,
        1e3 * max(&seconds) / steps,
        100.0 * max(&seconds) / wall.max(1e-300),
        dir.join("communication.json").display()
    );
    Ok(())
}
