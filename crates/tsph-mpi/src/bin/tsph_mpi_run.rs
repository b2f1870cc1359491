//! A case run domain-decomposed: `mpirun -np N tsph_mpi_run CASE.toml --out DIR [--spacing DX]
//! [--t-end T] [--threads K]`, or continued from its checkpoints on as many ranks as wrote them:
//! `mpirun -np N tsph_mpi_run --resume DIR [--threads K]` (the case is DIR/case.toml; tsph-run
//! `runner::run_ranks`: what it supports and what it writes). `tsunamisph run` started under `mpirun` hands its arguments to this program
//! (python/tsunamisph/run/mpi.py). Rank 0 prints the progress and the summary; a bad case file
//! gets one message from rank 0 and every rank ends with code 2, and a failure during the run
//! on any rank ends the whole job with its message (no rank is left waiting).

use std::path::PathBuf;
use std::time::Instant;
use tsph_mpi::{Comm, MpiComm};
use tsph_run::runner::{run_ranks, Progress, ProgressInfo};

const USAGE: &str = "usage: tsph_mpi_run CASE.toml --out DIR [--spacing DX] [--t-end T] \
                     [--threads K] | tsph_mpi_run --resume DIR [--threads K]";

struct Args {
    case: PathBuf,
    out: PathBuf,
    resume: bool,
    spacing: Option<f64>,
    t_end: Option<f64>,
    threads: Option<usize>,
}

fn parse_args() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let (mut case, mut out, mut spacing, mut t_end, mut threads) = (None, None, None, None, None);
    let mut resume = None;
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
            _ if arg.starts_with("--") => return Err(format!("unknown option {arg}; {USAGE}")),
            _ => case = Some(PathBuf::from(arg)),
        }
    }
    if let Some(dir) = resume {
        if case.is_some() || out.is_some() || spacing.is_some() || t_end.is_some() {
            return Err(format!(
                "--resume DIR continues the run's own case: no case file, --out, --spacing or \
                 --t-end with it; {USAGE}"
            ));
        }
        return Ok(Args {
            case: dir.join("case.toml"),
            out: dir,
            resume: true,
            spacing,
            t_end,
            threads,
        });
    }
    Ok(Args {
        case: case.ok_or(USAGE)?,
        out: out.ok_or(format!("--out DIR is needed; {USAGE}"))?,
        resume: false,
        spacing,
        t_end,
        threads,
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
        let mut case = tsph_run::validate::load_case(&args.case).map_err(|e| e.to_string())?;
        let file = args.case.display().to_string();
        tsph_run::validate::apply_overrides(&mut case, &file, args.spacing, args.t_end)
            .map_err(|e| e.to_string())?;
        if let Some(why) = tsph_run::runner::not_distributable(&case, comm.size()) {
            return Err(format!("{file}: {why}"));
        }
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
    let summary = run_ranks(&case, &args.out, args.resume, &mut progress, comm)
        .unwrap_or_else(|e| fail(format!("{}: {e}", args.out.display())));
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
