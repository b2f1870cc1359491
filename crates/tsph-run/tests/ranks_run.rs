//! The run loop on the decomposed path (`runner::run_ranks`) against the one-rank loop
//! (`runner::run`), on one rank of a `SerialComm`: the same partition, migration, halo and
//! reduction code a run on N ranks takes (with an empty halo), so the tables must be the
//! one-rank tables bit for bit. 2 ranks under MPI: scripts/test-mpi.sh.
mod common;

use tsph_core::comm::SerialComm;
use tsph_core::params::PpePreconditioner;
use tsph_run::runner;

/// cases/dam_break_2d.toml at 4 times its spacing to 0.15 s (through the impact on the far
/// wall), with the PPE preconditioner `pre`.
fn dam_break(pre: PpePreconditioner) -> tsph_run::case::Case {
    let mut c = common::case("dam_break_2d.toml", Some(4.0 * 0.00365), Some(0.15));
    c.numerics.ppe_preconditioner = pre;
    c
}

/// With Jacobi and with the multigrid (its coarse levels kept between steps on both paths, by
/// the same rule): the decomposed loop on one rank writes the one-rank tables byte for byte.
#[test]
fn the_decomposed_loop_on_one_rank_writes_the_one_rank_tables() {
    for (pre, tag) in [
        (PpePreconditioner::Jacobi, "jacobi"),
        (PpePreconditioner::Multigrid, "multigrid"),
    ] {
        let case = dam_break(pre);
        let one = common::tmpdir(&format!("ranks-one-{tag}"));
        let many = common::tmpdir(&format!("ranks-many-{tag}"));
        let a = runner::run(&case, &one, false, &mut ()).unwrap();
        let b = runner::run_ranks(&case, &many, &mut (), &SerialComm).unwrap();
        assert_eq!(a.status, "completed");
        assert_eq!(
            (a.steps, a.n_fluid, a.n_wall),
            (b.steps, b.n_fluid, b.n_wall)
        );
        assert!(a.steps > 50, "{} steps", a.steps);
        for table in ["steps.csv", "probes.csv", "particles.pvd"] {
            let (x, y) = (
                std::fs::read_to_string(one.join(table)).unwrap(),
                std::fs::read_to_string(many.join(table)).unwrap(),
            );
            assert!(x == y, "{tag}: {table} differs");
        }
    }
}

#[test]
fn what_the_decomposed_loop_does_not_support_is_refused_before_it_runs() {
    let case = common::case("channel_2d.toml", None, Some(0.01));
    let dir = common::tmpdir("ranks-refused");
    let e =
        runner::run_ranks(&case, &dir, &mut (), &SerialComm).expect_err("an inlet case is refused");
    let msg = e.to_string();
    assert!(msg.contains("does not support inlets and outlets"), "{msg}");
    assert!(!dir.join("steps.csv").exists(), "nothing written");
}
