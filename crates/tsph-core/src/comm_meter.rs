//! A metered communicator: [`Metered`] wraps any [`Comm`] and counts, per kind of collective,
//! the calls, the wall time spent in them and the bytes this rank sends to the other ranks
//! (its own part of an all-to-all or an all-gather is not counted). It changes no result: every
//! call is passed on unchanged. A decomposed run (tsph-mpi `tsph_mpi_run`) runs on one and
//! reports the figures per step (docs/scaling.md).

use crate::comm::Comm;
use serde::Serialize;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The kinds of collective counted apart, in [`Metered::report`] order.
pub const KINDS: [&str; 4] = ["all_to_all", "all_gather", "reduction", "barrier"];

#[derive(Default)]
struct Counter {
    calls: AtomicU64,
    nanos: AtomicU64,
    bytes: AtomicU64,
}

/// One kind's figures on this rank.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Metered1 {
    pub kind: &'static str,
    pub calls: u64,
    pub seconds: f64,
    /// Bytes sent to the other ranks.
    pub bytes_sent: u64,
}

/// [`Comm`] with the calls, time and bytes of each kind of collective counted (module doc).
pub struct Metered<'c> {
    inner: &'c dyn Comm,
    counters: [Counter; 4],
}

impl<'c> Metered<'c> {
    pub fn new(inner: &'c dyn Comm) -> Metered<'c> {
        Metered {
            inner,
            counters: Default::default(),
        }
    }

    /// Run `f`, counting one call of kind `k` sending `bytes`.
    fn meter<T>(&self, k: usize, bytes: u64, f: impl FnOnce() -> T) -> T {
        let t = Instant::now();
        let r = f();
        let c = &self.counters[k];
        c.calls.fetch_add(1, Ordering::Relaxed);
        c.nanos
            .fetch_add(t.elapsed().as_nanos() as u64, Ordering::Relaxed);
        c.bytes.fetch_add(bytes, Ordering::Relaxed);
        r
    }

    /// This rank's figures so far, per kind ([`KINDS`]).
    pub fn report(&self) -> Vec<Metered1> {
        KINDS
            .iter()
            .zip(&self.counters)
            .map(|(&kind, c)| Metered1 {
                kind,
                calls: c.calls.load(Ordering::Relaxed),
                seconds: c.nanos.load(Ordering::Relaxed) as f64 * 1e-9,
                bytes_sent: c.bytes.load(Ordering::Relaxed),
            })
            .collect()
    }

    /// Bytes of the `send` vectors (of 8-byte words) addressed to other ranks.
    fn to_others<T>(&self, send: &[Vec<T>]) -> u64 {
        let me = self.inner.rank();
        let words: usize = (0..send.len())
            .filter(|&s| s != me)
            .map(|s| send[s].len())
            .sum();
        8 * words as u64
    }

    /// Bytes of `words` 8-byte words sent to each of the other ranks.
    fn to_each(&self, words: usize) -> u64 {
        8 * (words * self.inner.size().saturating_sub(1)) as u64
    }
}

impl Comm for Metered<'_> {
    fn rank(&self) -> usize {
        self.inner.rank()
    }
    fn size(&self) -> usize {
        self.inner.size()
    }
    fn barrier(&self) {
        self.meter(3, 0, || self.inner.barrier())
    }
    fn all_gather_u64(&self, x: u64) -> Vec<u64> {
        self.meter(1, self.to_each(1), || self.inner.all_gather_u64(x))
    }
    fn all_gather_f64(&self, local: &[f64], counts: &[usize]) -> Vec<f64> {
        self.meter(1, self.to_each(local.len()), || {
            self.inner.all_gather_f64(local, counts)
        })
    }
    fn all_to_all_u64(&self, send: &[Vec<u64>]) -> Vec<Vec<u64>> {
        self.meter(0, self.to_others(send), || self.inner.all_to_all_u64(send))
    }
    fn all_to_all_f64(&self, send: &[Vec<f64>]) -> Vec<Vec<f64>> {
        self.meter(0, self.to_others(send), || self.inner.all_to_all_f64(send))
    }
    fn abort(&self, code: i32, message: &str) -> ! {
        self.inner.abort(code, message)
    }
    fn sum_u64(&self, x: u64) -> u64 {
        self.meter(2, self.to_each(1), || self.inner.sum_u64(x))
    }
    fn max(&self, x: f64) -> f64 {
        self.meter(2, self.to_each(1), || self.inner.max(x))
    }
    fn min(&self, x: f64) -> f64 {
        self.meter(2, self.to_each(1), || self.inner.min(x))
    }
    /// Metered as a ring all-reduce sends: 2 (N - 1) / N of the vector (an all-gather's
    /// N - 1 times the vector is what the trait's default sends).
    fn max_elementwise(&self, local: &[f64]) -> Vec<f64> {
        let size = self.inner.size() as u64;
        let bytes = 16 * local.len() as u64 * size.saturating_sub(1) / size.max(1);
        self.meter(2, bytes, || self.inner.max_elementwise(local))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::run_ranks;

    /// On 3 ranks (threads): the results are the inner communicator's, and the counts are
    /// what each rank sent to the others.
    #[test]
    fn it_counts_what_a_rank_sends_and_changes_nothing() {
        let out = run_ranks(3, |c| {
            let m = Metered::new(c);
            let r = m.rank();
            // Rank r sends r + 1 words to each other rank and 5 to itself.
            let send: Vec<Vec<u64>> = (0..3)
                .map(|s| vec![r as u64; if s == r { 5 } else { r + 1 }])
                .collect();
            let got = m.all_to_all_u64(&send);
            let plain = c.all_to_all_u64(&send);
            let mx = m.max(r as f64);
            let g = m.all_gather_f64(&[1.0, 2.0], &[2, 2, 2]);
            (got == plain, mx, g.len(), m.report())
        });
        for (r, (same, mx, n, rep)) in out.iter().enumerate() {
            assert!(*same);
            assert_eq!((*mx, *n), (2.0, 6));
            assert_eq!(
                (rep[0].calls, rep[0].bytes_sent),
                (1, 8 * 2 * (r as u64 + 1))
            );
            assert_eq!((rep[1].calls, rep[1].bytes_sent), (1, 8 * 2 * 2));
            assert_eq!((rep[2].calls, rep[2].bytes_sent), (1, 8 * 2));
            assert_eq!(rep[3].calls, 0);
        }
    }
}
