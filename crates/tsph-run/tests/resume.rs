//! A run stopped after a checkpoint and resumed ends identical to an uninterrupted run.
mod common;

use tsph_run::runner::{run, Progress, ProgressInfo};

struct StopAt(u64);
impl Progress for StopAt {
    fn update(&mut self, info: &ProgressInfo) -> bool {
        info.step < self.0
    }
}

#[test]
fn resume_is_bit_identical() {
    let mut case = common::case("dam_break_2d.toml", Some(0.0146), Some(0.1));
    case.run.checkpoint_every_steps = 7;
    let full = common::tmpdir("full");
    let part = common::tmpdir("part");
    let a = run(&case, &full, false, &mut ()).unwrap();
    assert_eq!(a.status, "completed");
    assert!(a.steps > 20, "{} steps", a.steps);
    let stop = a.steps / 2 + 1; // not a multiple of the checkpoint interval
    let b = run(&case, &part, false, &mut StopAt(stop)).unwrap();
    assert_eq!(b.status, "interrupted");
    assert_eq!(b.steps, stop);
    let c = run(&case, &part, true, &mut ()).unwrap();
    assert_eq!(c.status, "completed");
    assert_eq!(a.steps, c.steps);
    let pa = std::fs::read_to_string(full.join("probes.csv")).unwrap();
    let pc = std::fs::read_to_string(part.join("probes.csv")).unwrap();
    assert_eq!(pa, pc, "probes differ after resume");
    let sa = std::fs::read_to_string(full.join("steps.csv")).unwrap();
    let sc = std::fs::read_to_string(part.join("steps.csv")).unwrap();
    assert_eq!(sa, sc);
    let last = |d: &std::path::Path| std::fs::read(common::snapshots(d).last().unwrap()).unwrap();
    assert_eq!(last(&full), last(&part), "final snapshots differ");
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&part);
}
