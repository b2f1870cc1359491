//! The communicator between ranks: [`Comm`] (collectives, including the variable all-to-all
//! of the halo exchange), with [`SerialComm`] (one rank, no MPI) here and
//! `MpiComm` in the tsph-mpi crate (Open MPI, behind its `mpi` feature). The step on a rank of
//! several uses it (ranks.rs); a run does not yet.
//!
//! # Global sums, bit-identical for any number of ranks
//! A distributed vector is one global index line 0..N (the Morton order of the particles)
//! cut into contiguous rank ranges, rank 0 lowest: [`BlockLayout`], made once per
//! configuration with one all-gather of the local lengths. [`BlockLayout::sum`] returns, on every
//! rank, the bit pattern that [`reduce::sum`] gives for the whole line on one rank:
//! - the blocks are those of `reduce`: global indices b BLOCK..(b + 1) BLOCK, each summed
//!   sequentially from 0.0, the block sums then added in block order;
//! - a rank sums the blocks that start in its range as far as its range goes (the part of a
//!   block on the rank where it starts is an exact prefix of the block's sequential sum);
//! - a block begun on an earlier rank continues into the head of a rank's range (the indices
//!   before its first multiple of BLOCK). Its sequential sum needs those terms one by one, so
//!   the rank sends them as they are;
//! - one all-gather (`MPI_Allgatherv`) brings every rank's head terms and partial sums to all
//!   ranks in rank order, which is global order; every rank continues the open blocks with the
//!   head terms and adds the block sums in order, the same operations as `reduce::sum` on one
//!   rank. Integer sums need no such care ([`Comm::sum_u64`]).
//!
//! Limits: a rank sends up to BLOCK - 1 head terms (32 KiB a sum) and a partial per block it starts,
//! and every rank receives all of them: N / BLOCK partials plus the heads, about 40 KiB per sum
//! for 20 M values plus up to 32 KiB per rank boundary. That is small for a few ranks; at
//! hundreds of ranks the heads dominate and the cheaper exact forms are a point-to-point send of
//! the head terms to the previous rank before the all-gather, or blocks cut at rank boundaries
//! (which changes the 1-rank blocking of `reduce` too). The result equals `reduce::sum` only if
//! the terms are the same numbers in the same global order (e.g. halo rows left out).
//! [`BlockLayout::sum_array`] does K sums in one all-gather and matches `reduce::sum_array`.
//!
//! Max and min gather one value per rank and fold them in rank order with `f64::max` / `f64::min`
//! (as `reduce::max`: a NaN is ignored unless every rank has NaN), so they do not depend on how
//! an MPI library orders NaN.

use crate::reduce::BLOCK;
use rayon::prelude::*;

/// Collective operations among the ranks of one job. Every rank must make the same calls in the
/// same order (a collective missed by one rank hangs the others).
pub trait Comm: Send + Sync {
    /// This rank, 0..size.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Wait until every rank is here.
    fn barrier(&self);
    /// One value per rank, in rank order, on every rank.
    fn all_gather_u64(&self, x: u64) -> Vec<u64>;
    /// The concatenation of every rank's `local` in rank order, on every rank; `counts[r]` is
    /// the length of rank r's `local` (the same `counts` on every rank).
    fn all_gather_f64(&self, local: &[f64], counts: &[usize]) -> Vec<f64>;
    /// Variable all-to-all (`MPI_Alltoallv`): `send[s]` goes to rank s (`send.len() == size`,
    /// any lengths, empty ones included); `result[s]` is what rank s sent to this rank. The
    /// halo exchange (halo.rs) uses it for the requested cell keys and the particle data.
    fn all_to_all_u64(&self, send: &[Vec<u64>]) -> Vec<Vec<u64>>;
    /// [`Comm::all_to_all_u64`] of f64 values.
    fn all_to_all_f64(&self, send: &[Vec<f64>]) -> Vec<Vec<f64>>;
    /// End the whole job with exit code `code` after printing `message` (every rank stops, not
    /// only this one).
    fn abort(&self, code: i32, message: &str) -> !;

    /// Exact sum of one integer per rank.
    fn sum_u64(&self, x: u64) -> u64 {
        self.all_gather_u64(x).iter().sum()
    }
    /// Largest of one value per rank (module doc: NaN).
    fn max(&self, x: f64) -> f64 {
        let v = self.all_gather_f64(&[x], &vec![1; self.size()]);
        v.into_iter().reduce(f64::max).unwrap_or(x)
    }
    /// Smallest of one value per rank (module doc: NaN).
    fn min(&self, x: f64) -> f64 {
        let v = self.all_gather_f64(&[x], &vec![1; self.size()]);
        v.into_iter().reduce(f64::min).unwrap_or(x)
    }
    /// Element-wise largest of every rank's `local` (the same length on each), on every rank.
    /// This default gathers every rank's vector (N times the data on each rank); an MPI
    /// communicator overrides it with one `MPI_Allreduce` (`MPI_MAX`), whose traffic does not
    /// grow with N. Max is exact in any order, so both give the same bits for finite values
    /// and infinities; NaN is the module doc's rule here and the MPI library's under MPI.
    fn max_elementwise(&self, local: &[f64]) -> Vec<f64> {
        gathered_fold(self, local, f64::max)
    }
}

/// Every rank's `local` (the same length on each) gathered and folded element-wise with `f`
/// in rank order, on every rank: rank 0's value, then `f` with rank 1's, and so on. The order
/// is fixed, so a sum gives the same bits on every rank and for every run.
pub fn gathered_fold<C: Comm + ?Sized>(
    comm: &C,
    local: &[f64],
    f: impl Fn(f64, f64) -> f64,
) -> Vec<f64> {
    let (n, size) = (local.len(), comm.size());
    let all = comm.all_gather_f64(local, &vec![n; size]);
    (0..n)
        .map(|k| (1..size).fold(all[k], |s, r| f(s, all[r * n + k])))
        .collect()
}

/// One rank, no MPI: the collectives are identities.
#[derive(Clone, Copy, Debug, Default)]
pub struct SerialComm;

impl Comm for SerialComm {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn barrier(&self) {}
    fn all_gather_u64(&self, x: u64) -> Vec<u64> {
        vec![x]
    }
    fn all_gather_f64(&self, local: &[f64], counts: &[usize]) -> Vec<f64> {
        assert_eq!(counts, [local.len()], "one rank");
        local.to_vec()
    }
    fn all_to_all_u64(&self, send: &[Vec<u64>]) -> Vec<Vec<u64>> {
        assert_eq!(send.len(), 1, "one rank");
        send.to_vec()
    }
    fn all_to_all_f64(&self, send: &[Vec<f64>]) -> Vec<Vec<f64>> {
        assert_eq!(send.len(), 1, "one rank");
        send.to_vec()
    }
    fn abort(&self, code: i32, message: &str) -> ! {
        eprintln!("{message}");
        std::process::exit(code)
    }
}

/// The rank ranges of one global index line: rank r holds `offsets[r]..offsets[r + 1]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BlockLayout {
    offsets: Vec<usize>,
    rank: usize,
}

impl BlockLayout {
    /// The layout of `n_local` values on each rank (one all-gather: a collective).
    pub fn new(comm: &dyn Comm, n_local: usize) -> BlockLayout {
        let lens = comm.all_gather_u64(n_local as u64);
        BlockLayout::from_lengths(&lens, comm.rank())
    }

    /// The layout of ranks holding `lens[r]` values, seen from `rank` (no communication).
    pub fn from_lengths(lens: &[u64], rank: usize) -> BlockLayout {
        assert!(rank < lens.len(), "rank {rank} of {} ranks", lens.len());
        let mut offsets = vec![0];
        for &l in lens {
            offsets.push(offsets.last().unwrap() + l as usize);
        }
        BlockLayout { offsets, rank }
    }

    /// Length of the whole line.
    pub fn n_global(&self) -> usize {
        *self.offsets.last().unwrap()
    }

    /// This rank's range of the line.
    pub fn local(&self) -> std::ops::Range<usize> {
        self.offsets[self.rank]..self.offsets[self.rank + 1]
    }

    /// sum_i f(i) over the whole line, f taking local indices 0..n_local; bit-identical to
    /// `reduce::sum` of the whole line on one rank (module doc). A collective.
    pub fn sum<F>(&self, comm: &dyn Comm, f: F) -> f64
    where
        F: Fn(usize) -> f64 + Sync,
    {
        let parts = self.gathered_blocks(comm, |i| [f(i)]);
        parts.iter().map(|p| p[0]).sum()
    }

    /// The K sums sum_i f(i)[k] in one all-gather; bit-identical to `reduce::sum_array`.
    pub fn sum_array<const K: usize, F>(&self, comm: &dyn Comm, f: F) -> [f64; K]
    where
        F: Fn(usize) -> [f64; K] + Sync,
    {
        let mut out = [0.0; K];
        for s in &self.gathered_blocks(comm, f) {
            for (a, b) in out.iter_mut().zip(s) {
                *a += b;
            }
        }
        out
    }

    /// The sequential sums of all global blocks, in order, on every rank.
    fn gathered_blocks<const K: usize, F>(&self, comm: &dyn Comm, f: F) -> Vec<[f64; K]>
    where
        F: Fn(usize) -> [f64; K] + Sync,
    {
        debug_assert_eq!(
            comm.size() + 1,
            self.offsets.len(),
            "layout of another comm"
        );
        let local = self.contribution(f);
        let counts: Vec<usize> = (0..comm.size()).map(|r| K * self.count(r)).collect();
        self.assemble(&comm.all_gather_f64(&local, &counts))
    }

    /// Head length and number of blocks starting in rank r's range.
    fn head_and_blocks(&self, r: usize) -> (usize, usize) {
        let (o, e) = (self.offsets[r], self.offsets[r + 1]);
        let head = (o.next_multiple_of(BLOCK) - o).min(e - o);
        (head, (e - o - head).div_ceil(BLOCK))
    }

    /// Number of K-tuples rank r sends: its head terms and its block partials.
    fn count(&self, r: usize) -> usize {
        let (head, blocks) = self.head_and_blocks(r);
        head + blocks
    }

    /// This rank's head terms, then the partial sums of the blocks starting in its range.
    fn contribution<const K: usize, F>(&self, f: F) -> Vec<f64>
    where
        F: Fn(usize) -> [f64; K] + Sync,
    {
        let (head, blocks) = self.head_and_blocks(self.rank);
        let n = self.local().len();
        let mut out: Vec<f64> = (0..head).flat_map(&f).collect();
        let parts: Vec<[f64; K]> = (0..blocks)
            .into_par_iter()
            .map(|b| {
                let mut s = [0.0; K];
                for i in head + b * BLOCK..(head + (b + 1) * BLOCK).min(n) {
                    for (a, v) in s.iter_mut().zip(f(i)) {
                        *a += v;
                    }
                }
                s
            })
            .collect();
        out.extend(parts.iter().flatten());
        out
    }

    /// The block sums from the gathered contributions of all ranks (rank order).
    fn assemble<const K: usize>(&self, gathered: &[f64]) -> Vec<[f64; K]> {
        let tuple = |j: usize| -> [f64; K] { std::array::from_fn(|k| gathered[K * j + k]) };
        let mut blocks: Vec<[f64; K]> = Vec::with_capacity(self.n_global().div_ceil(BLOCK));
        let mut j = 0;
        for r in 0..self.offsets.len() - 1 {
            let (head, n_blocks) = self.head_and_blocks(r);
            if head > 0 {
                // A head continues the block begun on an earlier rank: the last one so far.
                let open = blocks
                    .last_mut()
                    .expect("a head follows the start of its block");
                for t in j..j + head {
                    for (a, v) in open.iter_mut().zip(tuple(t)) {
                        *a += v;
                    }
                }
            }
            blocks.extend((j + head..j + head + n_blocks).map(tuple));
            j += head + n_blocks;
        }
        debug_assert_eq!(K * j, gathered.len());
        blocks
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reduce;

    /// Values of many magnitudes and both signs, so that the summation order shows in the bits.
    fn data(n: usize) -> Vec<f64> {
        let mut s: u64 = 0x2545f4914f6cdd1d;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                let m = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                m * 10f64.powi((s % 17) as i32 - 8)
            })
            .collect()
    }

    /// The all-gather of several ranks done in one process: each rank's contribution
    /// concatenated in rank order, then assembled as every rank would.
    fn split_sum<const K: usize>(
        v: &[f64],
        lens: &[u64],
        f: impl Fn(f64) -> [f64; K] + Sync,
    ) -> [f64; K] {
        let layouts: Vec<BlockLayout> = (0..lens.len())
            .map(|r| BlockLayout::from_lengths(lens, r))
            .collect();
        let mut gathered = Vec::new();
        for l in &layouts {
            let o = l.local().start;
            let c = l.contribution(|i| f(v[o + i]));
            assert_eq!(c.len(), K * l.count(l.rank));
            gathered.extend(c);
        }
        let mut out = [0.0; K];
        for s in &layouts[lens.len() - 1].assemble::<K>(&gathered) {
            for (a, b) in out.iter_mut().zip(s) {
                *a += b;
            }
        }
        out
    }

    #[test]
    fn serial_sums_equal_reduce_bit_for_bit() {
        for n in [0, 1, 4095, 4096, 4097, 3 * BLOCK + 17] {
            let v = data(n);
            let l = BlockLayout::new(&SerialComm, n);
            assert_eq!(l.local(), 0..n);
            let s = l.sum(&SerialComm, |i| v[i]);
            assert_eq!(s.to_bits(), reduce::sum(n, |i| v[i]).to_bits(), "n = {n}");
            let a = l.sum_array(&SerialComm, |i| [v[i], v[i] * v[i]]);
            let b = reduce::sum_array(n, |i| [v[i], v[i] * v[i]]);
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "n = {n}");
        }
        assert_eq!(SerialComm.max(2.5), 2.5);
        assert_eq!(SerialComm.min(-1.0), -1.0);
        assert_eq!(SerialComm.sum_u64(7), 7);
        assert_eq!(SerialComm.all_gather_u64(3), vec![3]);
        assert_eq!(SerialComm.all_to_all_u64(&[vec![4, 5]]), vec![vec![4, 5]]);
        assert_eq!(
            SerialComm.all_to_all_f64(&[vec![]]),
            vec![Vec::<f64>::new()]
        );
    }

    /// Uneven splits, ranks inside one block, empty ranks, boundaries on and off block edges:
    /// always the bits of the one-rank sum.
    #[test]
    fn any_split_gives_the_bits_of_the_one_rank_sum() {
        let n = 5 * BLOCK + 123;
        let v = data(n);
        let one = reduce::sum_array(n, |i| [v[i], v[i].abs(), 1.0]);
        let b = BLOCK as u64;
        let splits: [&[u64]; 6] = [
            &[n as u64],
            &[1000, n as u64 - 1000],
            &[b, n as u64 - b],
            &[0, 10, 0, 2 * b, 5, 3000, n as u64 - 2 * b - 3015],
            &[b - 1, 2, b - 1, n as u64 - 2 * b],
            &[n as u64, 0, 0],
        ];
        for lens in splits {
            let got = split_sum(&v, lens, |x| [x, x.abs(), 1.0]);
            assert_eq!(got.map(f64::to_bits), one.map(f64::to_bits), "{lens:?}");
        }
        // Many random splits into up to 6 ranks, scalar path.
        let s1 = reduce::sum(n, |i| v[i]);
        // Summing each rank's part on its own blocks would change the bits (the test can tell).
        let naive = reduce::sum(1000, |i| v[i]) + reduce::sum(n - 1000, |i| v[1000 + i]);
        assert_ne!(naive.to_bits(), s1.to_bits());
        let mut s: u64 = 99;
        for _ in 0..200 {
            let ranks = 1 + (s % 6) as usize;
            let mut cuts: Vec<u64> = (0..ranks - 1)
                .map(|_| {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (s >> 33) % (n as u64 + 1)
                })
                .collect();
            cuts.sort();
            cuts.insert(0, 0);
            cuts.push(n as u64);
            let lens: Vec<u64> = cuts.windows(2).map(|w| w[1] - w[0]).collect();
            let got = split_sum(&v, &lens, |x| [x])[0];
            // sum_array's 0.0-start fold and sum's Sum agree except for an all -0.0 line.
            assert_eq!(got.to_bits(), s1.to_bits(), "{lens:?}");
            s = s.wrapping_add(lens.len() as u64);
        }
    }
}
