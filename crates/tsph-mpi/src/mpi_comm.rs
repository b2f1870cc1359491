//! [`MpiComm`]: [`Comm`] over MPI_COMM_WORLD.

use mpi::collective::SystemOperation;
use mpi::datatype::{Equivalence, Partition, PartitionMut};
use mpi::environment::Universe;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::{Count, Threading};
use std::sync::Mutex;
use tsph_core::comm::Comm;

/// Exit code of a job ended by a panic on some rank (Rust's own code for a panic).
pub const PANIC_EXIT_CODE: i32 = 101;

/// [`Comm`] over all ranks of the job (MPI_COMM_WORLD). Dropping it finalises MPI.
pub struct MpiComm {
    world: SimpleCommunicator,
    rank: usize,
    size: usize,
    /// Serialises the MPI calls of this process (MPI was initialised at
    /// `MPI_THREAD_SERIALIZED`: threads may call, never two at once).
    lock: Mutex<()>,
    /// Declared last so that it drops last: its drop calls MPI_Finalize.
    _universe: Universe,
}

// SAFETY: the communicator is a handle that MPI allows any thread to use at
// MPI_THREAD_SERIALIZED (checked by `init`) provided the calls do not overlap, which `lock`
// ensures for every call made through `Comm`.
unsafe impl Send for MpiComm {}
unsafe impl Sync for MpiComm {}

/// Initialise MPI (once per process) and install the panic hook; `Err` if MPI was already
/// initialised or provides no `MPI_THREAD_SERIALIZED`.
///
/// The hook: a Rust panic on one rank unwinds that rank only; dropping its `Universe` calls
/// MPI_Finalize, which waits for the other ranks, and they wait in their next collective for
/// the rank that failed, so the job hangs instead of failing. The hook runs the usual panic
/// report (message, location) and then `MPI_Abort` on MPI_COMM_WORLD, which makes mpirun end
/// every rank with [`PANIC_EXIT_CODE`]. It aborts on every panic of the process, also one that
/// a `catch_unwind` would have caught; it may call MPI_Abort while another thread is inside an
/// MPI call, which the serialised mode does not allow but is the only way out at that point.
pub fn init() -> Result<MpiComm, String> {
    let (universe, provided) = mpi::initialize_with_threading(Threading::Serialized)
        .ok_or("MPI is already initialised in this process")?;
    if !matches!(provided, Threading::Serialized | Threading::Multiple) {
        return Err(format!(
            "the MPI library provides thread level {provided:?}, MPI_THREAD_SERIALIZED is needed"
        ));
    }
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        previous(info);
        // SAFETY: plain FFI call on the world communicator, valid between MPI_Init and
        // MPI_Finalize, which is while `universe` lives.
        unsafe {
            mpi::ffi::MPI_Abort(mpi::ffi::RSMPI_COMM_WORLD, PANIC_EXIT_CODE);
        }
    }));
    let world = universe.world();
    Ok(MpiComm {
        rank: world.rank() as usize,
        size: world.size() as usize,
        world,
        lock: Mutex::new(()),
        _universe: universe,
    })
}

impl MpiComm {
    fn locked(&self) -> std::sync::MutexGuard<'_, ()> {
        // A poisoned lock means a panic, which has aborted the job already (init's hook).
        self.lock.lock().unwrap_or_else(|e| e.into_inner())
    }
}

fn count(n: usize) -> Count {
    Count::try_from(n).expect("an MPI message of more than 2^31 - 1 values")
}

/// Displacements of consecutive blocks of `counts` values (exclusive prefix sums).
fn displacements(counts: &[Count]) -> Vec<Count> {
    counts
        .iter()
        .scan(0, |d, &n| {
            let here = *d;
            *d = count(*d as usize + n as usize);
            Some(here)
        })
        .collect()
}

impl MpiComm {
    /// Variable all-to-all of `send[s]` to rank s: `MPI_Alltoall` of the lengths, then
    /// `MPI_Alltoallv` of the values, both under the lock.
    fn all_to_all_var<T: Equivalence + Copy + Default>(&self, send: &[Vec<T>]) -> Vec<Vec<T>> {
        assert_eq!(send.len(), self.size, "one send buffer per rank");
        let send_counts: Vec<Count> = send.iter().map(|v| count(v.len())).collect();
        let send_displs = displacements(&send_counts);
        let flat: Vec<T> = send.iter().flatten().copied().collect();
        let mut recv_counts = vec![0 as Count; self.size];
        let guard = self.locked();
        self.world
            .all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        let recv_displs = displacements(&recv_counts);
        let total: usize = recv_counts.iter().map(|&n| n as usize).sum();
        let mut recv = vec![T::default(); total];
        {
            let part_send = Partition::new(&flat[..], &send_counts[..], &send_displs[..]);
            let mut part_recv =
                PartitionMut::new(&mut recv[..], &recv_counts[..], &recv_displs[..]);
            self.world
                .all_to_all_varcount_into(&part_send, &mut part_recv);
        }
        drop(guard);
        recv_counts
            .iter()
            .zip(&recv_displs)
            .map(|(&n, &d)| recv[d as usize..(d + n) as usize].to_vec())
            .collect()
    }
}

impl Comm for MpiComm {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.size
    }
    fn barrier(&self) {
        let _g = self.locked();
        self.world.barrier();
    }
    fn all_gather_u64(&self, x: u64) -> Vec<u64> {
        let mut out = vec![0u64; self.size];
        let _g = self.locked();
        self.world.all_gather_into(&x, &mut out[..]);
        out
    }
    fn all_gather_f64(&self, local: &[f64], counts: &[usize]) -> Vec<f64> {
        assert_eq!(counts.len(), self.size, "one count per rank");
        assert_eq!(counts[self.rank], local.len(), "this rank's count");
        let c: Vec<Count> = counts.iter().map(|&n| count(n)).collect();
        let displs: Vec<Count> = c
            .iter()
            .scan(0, |d, &n| {
                let here = *d;
                *d += n;
                Some(here)
            })
            .collect();
        let mut out = vec![0.0; counts.iter().sum()];
        count(out.len());
        let mut part = PartitionMut::new(&mut out[..], c, displs);
        let _g = self.locked();
        self.world.all_gather_varcount_into(local, &mut part);
        drop(part);
        out
    }
    fn all_to_all_u64(&self, send: &[Vec<u64>]) -> Vec<Vec<u64>> {
        self.all_to_all_var(send)
    }
    fn all_to_all_f64(&self, send: &[Vec<f64>]) -> Vec<Vec<f64>> {
        self.all_to_all_var(send)
    }
    fn max_elementwise(&self, local: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; local.len()];
        count(out.len());
        let _g = self.locked();
        self.world
            .all_reduce_into(local, &mut out[..], SystemOperation::max());
        out
    }
    fn abort(&self, code: i32, message: &str) -> ! {
        eprintln!("rank {} of {}: {message}", self.rank, self.size);
        self.world.abort(code)
    }
}
