//! Partition of the occupied cells among ranks, for domain decomposition (MPI comes later:
//! ../shared/docs/roadmap.md, item 2). Pure and rank-independent: every rank given the same
//! keys and weights computes the same partition.
//!
//! The partition cuts the Morton key line (the Z-order code of a cell, `neighbours::morton`)
//! into `n_ranks` contiguous ranges, rank 0 lowest. Why Morton:
//! - locality: a Z-order range of cells is a union of aligned octree boxes, so a rank's
//!   region is mostly compact and its surface, i.e. the halo it needs, small compared with its
//!   volume (a range can still fall into a few disconnected pieces);
//! - it is the order of the neighbour search: particles are sorted by the Morton code of their
//!   cell (`CellGrid::sort_order`), so after that sort a rank's particles are one contiguous
//!   index range and a rank's cells one contiguous run of `CellGrid`'s sorted keys;
//! - a partition given by split keys also places cells that were not occupied when it was made
//!   (a particle entering an empty cell belongs to the rank whose key range holds that cell).
//!
//! The split is at cell boundaries (a cell is never split) and balances the work of each cell,
//! [`cell_weights`]: one unit per fluid or inflow-buffer particle and per wall particle with a
//! wet marker, the rows that carry neighbour sums and PPE rows (one unit per row: a first cost
//! model; rows next to walls have more pairs). Dry walls are Dirichlet rows with no sums of
//! their own and weigh nothing (they still cost memory and halo traffic).
//! Rebalancing moves particles between ranks, so it is done when [`Partition::imbalance`]
//! passes a threshold ([`REBALANCE_IMBALANCE`]), not every step.
//!
//! Halo (not built here): the halo of a rank is the particles of other ranks' cells that its
//! rows read, i.e. the cells within the support radius of its cells (the cell edge is the
//! support, so the adjacent cells that belong to other ranks) plus, for its wall particles,
//! the cells within the support of their virtual markers x_v = 2 x_w - x_d (boundary.rs), which
//! lie up to twice the wall distance beyond the wall particle. The PPE rows read the same
//! neighbours, so the same halo carries the pressure exchange of each solver iteration.

use crate::neighbours::CellGrid;
use crate::particles::Kind;
use std::ops::Range;

/// Imbalance (max rank weight / mean rank weight) above which [`needs_rebalance`] says yes.
///
/// Every rank waits for the most loaded one at the global reductions of the PPE solve, so an
/// imbalance I leaves a fraction 1 - 1/I of the machine idle: 1.10 wastes at most 9%.
/// Rebalancing costs a migration (every moved particle's arrays sent to another rank, halos
/// and neighbour lists rebuilt), while the imbalance drifts slowly (particles cross a cell in
/// several steps), so it is worth it only once the waste is a sizeable part of a step; 1.10 is
/// the starting value, to be tuned against migration timings once MPI runs.
pub const REBALANCE_IMBALANCE: f64 = 1.10;

/// Why a partition could not be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PartitionError {
    #[error("a partition needs at least one rank")]
    NoRanks,
    #[error("{keys} cell keys but {weights} weights")]
    LengthMismatch { keys: usize, weights: usize },
    #[error("cell keys not strictly increasing at cell {cell}")]
    UnsortedKeys { cell: usize },
    #[error("weight of cell {cell} is {weight}: weights must be finite and non-negative")]
    BadWeight { cell: usize, weight: f64 },
}

/// A cut of the Morton key line into `n_ranks` contiguous ranges: rank r owns the keys k with
/// `splits[r - 1] <= k < splits[r]` (no lower bound for rank 0, no upper bound for the last).
///
/// Empty ranks are allowed: with fewer cells than ranks, ranks `cells..n_ranks` get no cell
/// (their split keys are `u64::MAX`, above every Morton key, which has at most 63 bits).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Partition {
    n_ranks: usize,
    /// The lowest key of ranks 1..n_ranks (n_ranks - 1 entries, non-decreasing).
    splits: Vec<u64>,
}

impl Partition {
    /// The partition of the occupied cells `keys` (sorted Morton keys, strictly increasing) with
    /// work `weights` (one per cell) among `n_ranks` ranks.
    ///
    /// Greedy prefix-sum split, W(b) being the summed weight of cells 0..b:
    /// 1. the bottleneck B: the smallest max rank weight of any split into `n_ranks`
    ///    contiguous runs (bisection on B; whether B is enough is a greedy fill, exact for
    ///    contiguous runs). A cell heavier than W(n) / n_ranks makes B exceed the mean, and no
    ///    partition does better;
    /// 2. rank by rank, rank r starts at cell s and ends at the boundary e whose W(e) - W(s) is
    ///    closest to the mean of the work still to place, (W(n) - W(s)) / (n_ranks - r) (ties:
    ///    the lower boundary), clamped to the boundaries that keep its weight at most B and
    ///    leave cells that the later ranks can hold within B. So the max rank weight is B, the
    ///    best achievable, and the other ranks are as close to the mean as the cells allow.
    ///    Taking the mean of what is left, not W(n) / n_ranks, lets the ranks after a heavy
    ///    cell share the rest.
    ///
    /// Each rank gets at least one cell while there are as many cells as ranks left (a cell
    /// weighs at most B, so this never raises the maximum). Equal weights give every rank
    /// n / n_ranks cells, rounded either way.
    ///
    /// All-zero weights (no work anywhere) fall back to equal cell counts. NaN, infinite or
    /// negative weights, unsorted keys or mismatched lengths are an error. Cost: O(n) for the
    /// prefix sums plus at most 64 bisection steps of n_ranks binary searches each; the sums
    /// run in cell order, so the result is the same on every rank and thread count.
    pub fn balanced(
        keys: &[u64],
        weights: &[f64],
        n_ranks: usize,
    ) -> Result<Partition, PartitionError> {
        if n_ranks == 0 {
            return Err(PartitionError::NoRanks);
        }
        if keys.len() != weights.len() {
            return Err(PartitionError::LengthMismatch {
                keys: keys.len(),
                weights: weights.len(),
            });
        }
        if let Some(c) = keys.windows(2).position(|w| w[0] >= w[1]) {
            return Err(PartitionError::UnsortedKeys { cell: c + 1 });
        }
        if let Some(c) = weights.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(PartitionError::BadWeight {
                cell: c,
                weight: weights[c],
            });
        }
        let n = keys.len();
        // prefix[b] = W(b), the summed weight of cells 0..b (unit weights if all are zero).
        let all_zero = weights.iter().all(|&w| w == 0.0);
        let mut prefix = Vec::with_capacity(n + 1);
        prefix.push(0.0);
        for &w in weights {
            let w = if all_zero { 1.0 } else { w };
            prefix.push(prefix.last().unwrap() + w);
        }
        // The bottleneck: the smallest cap with which the n cells fit into n_ranks runs.
        // Non-negative f64 order as their bit patterns, so the bisection is on the bits and
        // ends on the exact smallest representable cap (W(n) itself always fits).
        let fits = |cap: f64| lowest_starts(&prefix, n_ranks, cap)[n_ranks] == 0;
        let (mut lo_bits, mut hi_bits) = (0u64, prefix[n].to_bits());
        while lo_bits < hi_bits {
            let mid = lo_bits + (hi_bits - lo_bits) / 2;
            if fits(f64::from_bits(mid)) {
                hi_bits = mid;
            } else {
                lo_bits = mid + 1;
            }
        }
        let cap = f64::from_bits(hi_bits);
        // floor[m]: the lowest boundary from which the remaining cells fit into m runs.
        let floor = lowest_starts(&prefix, n_ranks - 1, cap);
        let mut splits = Vec::with_capacity(n_ranks - 1);
        let mut start = 0;
        for r in 0..n_ranks - 1 {
            let left = n_ranks - r;
            let target = prefix[start] + (prefix[n] - prefix[start]) / left as f64;
            // First boundary at or above the target, then the closer of it and the one below.
            let above = (start + prefix[start..].partition_point(|&p| p < target)).min(n);
            let closest = if above > start && target - prefix[above - 1] <= prefix[above] - target {
                above - 1
            } else {
                above
            };
            // Within the cap, the later ranks within the cap, and at least one cell for this
            // rank and for each later one as far as they go.
            let furthest =
                start + prefix[start..].partition_point(|&p| p - prefix[start] <= cap) - 1;
            let lo = (start + 1).min(n).max(floor[left - 1]);
            let hi = n.saturating_sub(left - 1).min(furthest).max(lo);
            let end = closest.clamp(lo, hi);
            splits.push(keys.get(end).copied().unwrap_or(u64::MAX));
            start = end;
        }
        Ok(Partition { n_ranks, splits })
    }

    pub fn n_ranks(&self) -> usize {
        self.n_ranks
    }

    /// The lowest key of ranks 1..n_ranks.
    pub fn splits(&self) -> &[u64] {
        &self.splits
    }

    /// The rank owning the cell of Morton key `key` (any key, occupied or not).
    pub fn rank_of(&self, key: u64) -> usize {
        self.splits.partition_point(|&s| s <= key)
    }

    /// The index ranges into the sorted `keys` of each rank's cells (the particles of rank r are
    /// those of its cells: one contiguous range after the Morton sort).
    pub fn cell_ranges(&self, keys: &[u64]) -> Vec<Range<usize>> {
        let mut bounds = vec![0];
        bounds.extend(
            self.splits
                .iter()
                .map(|&s| keys.partition_point(|&k| k < s)),
        );
        bounds.push(keys.len());
        bounds.windows(2).map(|b| b[0]..b[1]).collect()
    }

    /// Summed weight of each rank's cells (`keys` sorted, one weight per key).
    pub fn rank_weights(&self, keys: &[u64], weights: &[f64]) -> Vec<f64> {
        assert_eq!(keys.len(), weights.len(), "one weight per cell");
        self.cell_ranges(keys)
            .into_iter()
            .map(|r| weights[r].iter().sum())
            .collect()
    }

    /// max rank weight / mean rank weight, the mean being total / n_ranks (empty ranks count):
    /// 1.0 is perfect balance, n_ranks all the work on one rank. 1.0 if there is no work.
    /// The cells need not be those the partition was made from (particles have moved since).
    pub fn imbalance(&self, keys: &[u64], weights: &[f64]) -> f64 {
        let w = self.rank_weights(keys, weights);
        let total: f64 = w.iter().sum();
        if total == 0.0 {
            return 1.0;
        }
        let max = w.iter().copied().fold(0.0, f64::max);
        max / (total / self.n_ranks as f64)
    }
}

/// `out[m]` for m in 0..=runs: the lowest boundary b from which cells b..n fit into m runs of
/// summed weight at most `cap` (`prefix` the prefix sums of the n cells). Filled from the end,
/// each run as long as the cap allows, which covers the longest suffix: the cells fit into m
/// runs at all iff `out[m] == 0`.
fn lowest_starts(prefix: &[f64], runs: usize, cap: f64) -> Vec<usize> {
    let mut out = Vec::with_capacity(runs + 1);
    let mut b = prefix.len() - 1;
    out.push(b);
    for _ in 0..runs {
        b = prefix[..=b].partition_point(|&p| prefix[b] - p > cap);
        out.push(b);
    }
    out
}

/// Whether a partition of this `imbalance` should be rebalanced: above `threshold` (usually
/// [`REBALANCE_IMBALANCE`]), or NaN (bad weights: [`Partition::balanced`] names the cell).
/// A threshold below the imbalance right after a rebalance (a few heavy cells among few
/// ranks) would rebalance every step: compare with the larger of the two.
pub fn needs_rebalance(imbalance: f64, threshold: f64) -> bool {
    imbalance.is_nan() || imbalance > threshold
}

/// Work of each occupied cell of `grid`, in the order of its sorted keys: the number of its
/// fluid and inflow-buffer particles (fluid rows of the neighbour sums and the PPE) plus the
/// number of its wall particles with a wet marker. `kind` and `wet` (wall particle d has a wet
/// marker, `Markers::is_wet`; ignored for other kinds) are per particle, in the sorted order
/// the grid was built from.
pub fn cell_weights(grid: &CellGrid, kind: &[Kind], wet: &[bool]) -> Vec<f64> {
    assert_eq!(kind.len(), wet.len(), "one wet flag per particle");
    (0..grid.keys().len())
        .map(|c| {
            grid.cell_range(c)
                .filter(|&i| kind[i].moves() || (kind[i] == Kind::Wall && wet[i]))
                .count() as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dim::Dim;
    use crate::particles::Particles;
    use crate::Vec3;

    /// Keys 0, 3, 6, ... (gaps between the cells, so rank_of also sees unoccupied keys).
    fn keys(n: usize) -> Vec<u64> {
        (0..n as u64).map(|k| 3 * k).collect()
    }

    fn counts(p: &Partition, keys: &[u64]) -> Vec<usize> {
        p.cell_ranges(keys).iter().map(|r| r.len()).collect()
    }

    /// The smallest max rank weight of any split of `w` into `n_ranks` contiguous runs.
    fn best_max(w: &[f64], n_ranks: usize) -> f64 {
        if n_ranks == 1 {
            return w.iter().sum();
        }
        (0..=w.len())
            .map(|b| {
                let head: f64 = w[..b].iter().sum();
                head.max(best_max(&w[b..], n_ranks - 1))
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn equal_weights_give_equal_counts() {
        for n in [1, 7, 10, 64, 101] {
            let k = keys(n);
            let w = vec![2.5; n];
            for n_ranks in 1..=n.min(9) {
                let p = Partition::balanced(&k, &w, n_ranks).unwrap();
                assert_eq!(p.n_ranks(), n_ranks);
                let c = counts(&p, &k);
                assert_eq!(c.iter().sum::<usize>(), n);
                let (lo, hi) = (c.iter().min().unwrap(), c.iter().max().unwrap());
                assert!(hi - lo <= 1, "{n} cells, {n_ranks} ranks: {c:?}");
            }
        }
        // One rank owns everything, including keys beyond the cells.
        let p = Partition::balanced(&keys(5), &[1.0; 5], 1).unwrap();
        assert!(p.splits().is_empty());
        assert_eq!(p.rank_of(u64::MAX), 0);
        assert_eq!(p.imbalance(&keys(5), &[1.0; 5]), 1.0);
    }

    /// One cell holds half the work, wherever it is: the imbalance is that of the best split
    /// (by exhaustive search) and no rank is empty.
    #[test]
    fn a_heavy_cell_gets_the_best_achievable_imbalance() {
        let n = 9;
        let k = keys(n);
        for heavy in 0..n {
            let mut w = vec![1.0; n];
            w[heavy] = (n - 1) as f64;
            let total: f64 = w.iter().sum();
            for n_ranks in 2..=4 {
                let p = Partition::balanced(&k, &w, n_ranks).unwrap();
                let best = best_max(&w, n_ranks) / (total / n_ranks as f64);
                let got = p.imbalance(&k, &w);
                assert!(
                    (got - best).abs() < 1e-12,
                    "heavy cell {heavy}, {n_ranks} ranks: {got} vs best {best}, {:?}",
                    p.rank_weights(&k, &w)
                );
                assert!(counts(&p, &k).iter().all(|&c| c > 0));
            }
        }
    }

    /// Pseudo-random profiles (integer weights 0..6, some cells empty of work): the max rank
    /// weight is always that of the best split, and no rank is empty while cells suffice.
    #[test]
    fn random_profiles_get_the_best_achievable_imbalance() {
        let mut state: u64 = 0x9e3779b97f4a7c15;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..300 {
            let n = 1 + (next() % 10) as usize;
            let n_ranks = 1 + (next() % 4) as usize;
            let w: Vec<f64> = (0..n).map(|_| (next() % 7) as f64).collect();
            let k = keys(n);
            let p = Partition::balanced(&k, &w, n_ranks).unwrap();
            let got = p.rank_weights(&k, &w).into_iter().fold(0.0, f64::max);
            if w.iter().any(|&x| x > 0.0) {
                assert_eq!(got, best_max(&w, n_ranks), "{w:?} on {n_ranks} ranks");
            }
            if n >= n_ranks {
                assert!(counts(&p, &k).iter().all(|&c| c > 0), "{w:?}");
            }
        }
    }

    #[test]
    fn rank_of_is_monotone_and_matches_the_ranges() {
        let n = 50;
        let k = keys(n);
        let w: Vec<f64> = (0..n).map(|c| ((c * 7) % 5) as f64).collect();
        let p = Partition::balanced(&k, &w, 6).unwrap();
        let ranges = p.cell_ranges(&k);
        assert_eq!(ranges.len(), 6);
        assert_eq!(ranges[0].start, 0);
        assert_eq!(ranges[5].end, n);
        for (r, range) in ranges.iter().enumerate() {
            if r > 0 {
                assert_eq!(range.start, ranges[r - 1].end);
            }
            for c in range.clone() {
                assert_eq!(p.rank_of(k[c]), r, "cell {c}");
            }
        }
        // Every key, occupied or not, in increasing order: the rank never decreases.
        let mut last = 0;
        for key in 0..=3 * n as u64 + 5 {
            let r = p.rank_of(key);
            assert!(r >= last && r < 6, "key {key}");
            last = r;
        }
        assert_eq!(last, 5);
    }

    #[test]
    fn more_ranks_than_cells_leaves_the_last_ranks_empty() {
        let k = keys(3);
        let w = [1.0, 5.0, 2.0];
        let p = Partition::balanced(&k, &w, 5).unwrap();
        assert_eq!(counts(&p, &k), vec![1, 1, 1, 0, 0]);
        assert_eq!(p.splits(), &[3, 6, u64::MAX, u64::MAX]);
        assert_eq!(p.rank_of(1_000), 2);
        // Max 5 over a mean of 8 / 5.
        assert!((p.imbalance(&k, &w) - 5.0 / 1.6).abs() < 1e-12);
        // No cells at all: every rank empty, nothing to balance.
        let p = Partition::balanced(&[], &[], 3).unwrap();
        assert_eq!(counts(&p, &[]), vec![0, 0, 0]);
        assert_eq!(p.imbalance(&[], &[]), 1.0);
    }

    #[test]
    fn zero_weights_fall_back_to_equal_counts() {
        let k = keys(10);
        let p = Partition::balanced(&k, &[0.0; 10], 3).unwrap();
        assert_eq!(counts(&p, &k), vec![3, 3, 4]);
        assert_eq!(p.imbalance(&k, &[0.0; 10]), 1.0);
    }

    #[test]
    fn bad_input_is_rejected() {
        let k = keys(4);
        let err = Partition::balanced(&k, &[1.0, f64::NAN, 1.0, 1.0], 2).unwrap_err();
        assert!(matches!(err, PartitionError::BadWeight { cell: 1, weight } if weight.is_nan()));
        assert_eq!(
            Partition::balanced(&k, &[1.0, 1.0, -0.5, 1.0], 2),
            Err(PartitionError::BadWeight {
                cell: 2,
                weight: -0.5
            })
        );
        assert!(Partition::balanced(&k, &[1.0, f64::INFINITY, 1.0, 1.0], 2).is_err());
        assert_eq!(
            Partition::balanced(&k, &[1.0; 3], 2),
            Err(PartitionError::LengthMismatch {
                keys: 4,
                weights: 3
            })
        );
        assert_eq!(
            Partition::balanced(&[0, 5, 5, 9], &[1.0; 4], 2),
            Err(PartitionError::UnsortedKeys { cell: 2 })
        );
        assert_eq!(
            Partition::balanced(&k, &[1.0; 4], 0),
            Err(PartitionError::NoRanks)
        );
    }

    /// Weights 4, 1, 1, 1, 1 on 2 ranks: the split after the first cell gives 4 | 4. The same
    /// partition after the work moved (weights 1, 1, 1, 1, 6): ranks 1 | 9 of mean 5, 1.8.
    #[test]
    fn imbalance_of_a_hand_computed_case() {
        let k = keys(5);
        let p = Partition::balanced(&k, &[4.0, 1.0, 1.0, 1.0, 1.0], 2).unwrap();
        assert_eq!(p.splits(), &[3]);
        assert_eq!(p.imbalance(&k, &[4.0, 1.0, 1.0, 1.0, 1.0]), 1.0);
        let moved = [1.0, 1.0, 1.0, 1.0, 6.0];
        assert_eq!(p.rank_weights(&k, &moved), vec![1.0, 9.0]);
        let i = p.imbalance(&k, &moved);
        assert!((i - 1.8).abs() < 1e-12, "{i}");
        assert!(needs_rebalance(i, REBALANCE_IMBALANCE));
        assert!(!needs_rebalance(1.05, REBALANCE_IMBALANCE));
        assert!(!needs_rebalance(REBALANCE_IMBALANCE, REBALANCE_IMBALANCE));
        assert!(needs_rebalance(f64::NAN, REBALANCE_IMBALANCE));
    }

    /// Three cells of edge 1 along x (2D): cell A holds 2 fluid and a wet wall, cell B an
    /// inflow particle, a dry wall and a wet wall, cell C a dry wall only.
    #[test]
    fn cell_weights_count_fluid_and_wet_walls() {
        let mut raw = Particles::default();
        let fluid = |p: &mut Particles, x: f64| {
            p.push_fluid(Vec3::new(x, 0.0, 0.5), Vec3::ZERO, 1000.0, 1.0)
        };
        let wall = |p: &mut Particles, x: f64| {
            p.push_wall(
                Vec3::new(x, 0.0, 0.5),
                Vec3::new(x, 0.0, 0.6),
                Vec3::Z,
                0,
                1000.0,
                1.0,
            )
        };
        // Wet flags by id: walls 2 and 5 are wet, 4 and 6 dry.
        fluid(&mut raw, 0.2);
        fluid(&mut raw, 0.7);
        wall(&mut raw, 0.5);
        raw.push_inflow(Vec3::new(1.3, 0.0, 0.5), Vec3::X, 1000.0, 1.0);
        wall(&mut raw, 1.5);
        wall(&mut raw, 1.8);
        wall(&mut raw, 2.5);
        let wet_by_id = [false, false, true, false, false, true, false];
        let perm = CellGrid::sort_order(&raw.pos, 1.0, Dim::Two);
        raw.permute(&perm);
        let grid = CellGrid::build(&raw.pos, 1.0, Dim::Two);
        assert_eq!(grid.keys().len(), 3);
        let wet: Vec<bool> = raw.id.iter().map(|&id| wet_by_id[id as usize]).collect();
        assert_eq!(cell_weights(&grid, &raw.kind, &wet), vec![3.0, 2.0, 0.0]);
        // The weights partition the grid's cells.
        let w = cell_weights(&grid, &raw.kind, &wet);
        let p = Partition::balanced(grid.keys(), &w, 2).unwrap();
        assert_eq!(p.rank_weights(grid.keys(), &w), vec![3.0, 2.0]);
    }
}
