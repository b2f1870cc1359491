//! Per-step wall time of the runner loop (`tsph_run::runner::run_with_threads` with 2 threads,
//! what `tsunamisph run` and `tsunamisph bench` call) without Python:
//! `cargo run --release -p tsph-run --example runner_bench -- CASE.toml OUT_DIR [THREADS]`
//! (OUT_DIR is replaced; THREADS defaults to 2). Compare with `step_bench`, which calls `Solver::step` alone.
use std::path::Path;
use std::time::Instant;
use tsph_run::runner::{run_with_threads, Progress, ProgressInfo};
use tsph_run::validate;

struct Print(Instant, f64);
impl Progress for Print {
    fn update(&mut self, info: &ProgressInfo) -> bool {
        let t = self.0.elapsed().as_secs_f64();
        println!(
            "step {}: {:.3} s, PPE {}",
            info.step,
            t - self.1,
            info.ppe_iterations
        );
        self.1 = t;
        true
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let case = validate::load_case(Path::new(&args[1])).unwrap();
    let out = Path::new(&args[2]);
    let _ = std::fs::remove_dir_all(out);
    let mut p = Print(Instant::now(), 0.0);
    let threads = args
        .get(3)
        .map_or(2, |t| t.parse().expect("THREADS: a number"));
    run_with_threads(&case, out, false, Some(threads), &mut p).unwrap();
}
