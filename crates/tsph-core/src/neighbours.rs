//! Cell-linked-list neighbour search.
//!
//! Particles are binned into cubic cells of edge = kernel support, and sorted by the Morton
//! (Z-order) code of their cell, so that particles close in space are close in memory. Occupied
//! cells are kept as a sorted key list (no dense grid: a city-scale domain is mostly empty), each
//! with the indices of its up to 27 (9 in 2D) neighbouring occupied cells. Neighbour lists are
//! stored as CSR (offsets + u32 indices), built in fixed chunks so that the result is identical
//! for any thread count.

use crate::dim::Dim;
use crate::Vec3;
use rayon::prelude::*;

const NONE: u32 = u32::MAX;

/// Interleave the low 21 bits of x, y, z (Morton code).
fn morton(c: [u32; 3]) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut x = (v as u64) & 0x1f_ffff;
        x = (x | (x << 32)) & 0x1f00000000ffff;
        x = (x | (x << 16)) & 0x1f0000ff0000ff;
        x = (x | (x << 8)) & 0x100f00f00f00f00f;
        x = (x | (x << 4)) & 0x10c30c30c30c30c3;
        x = (x | (x << 2)) & 0x1249249249249249;
        x
    }
    spread(c[0]) | (spread(c[1]) << 1) | (spread(c[2]) << 2)
}

/// The occupied cells of one particle configuration (particles already sorted by cell).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    origin: Vec3,
    cell: f64,
    dim: Option<Dim>,
    /// Sorted Morton keys of occupied cells.
    keys: Vec<u64>,
    /// Particle range of cell c: starts[c]..starts[c + 1].
    starts: Vec<u32>,
    /// Neighbouring occupied cells (including itself), NONE-padded.
    adjacent: Vec<[u32; 27]>,
}

impl CellGrid {
    /// Morton order of the particles at `pos` for cells of edge `cell`: returns the permutation
    /// (new index k holds old index perm[k]).
    pub fn sort_order(pos: &[Vec3], cell: f64, dim: Dim) -> Vec<usize> {
        let origin = Self::origin_of(pos, cell);
        let mut keyed: Vec<(u64, usize)> = pos
            .par_iter()
            .enumerate()
            .map(|(i, &x)| (morton(Self::coord(origin, cell, dim, x)), i))
            .collect();
        keyed.par_sort_unstable();
        keyed.into_iter().map(|(_, i)| i).collect()
    }

    fn origin_of(pos: &[Vec3], cell: f64) -> Vec3 {
        let lo = pos
            .par_iter()
            .copied()
            .reduce(|| Vec3::splat(f64::INFINITY), |a, b| a.min(b));
        if lo.is_finite() {
            lo - Vec3::splat(cell)
        } else {
            Vec3::ZERO
        }
    }

    fn coord(origin: Vec3, cell: f64, dim: Dim, x: Vec3) -> [u32; 3] {
        let c = ((x - origin) / cell).floor();
        let clamp = |v: f64| v.clamp(0.0, (1u32 << 21) as f64 - 2.0) as u32;
        let cy = if dim == Dim::Two { 1 } else { clamp(c.y) };
        [clamp(c.x), cy, clamp(c.z)]
    }

    /// Build the cells of particles at `pos`, which must already be in [`Self::sort_order`].
    pub fn build(pos: &[Vec3], cell: f64, dim: Dim) -> CellGrid {
        let origin = Self::origin_of(pos, cell);
        let pkeys: Vec<u64> = pos
            .par_iter()
            .map(|&x| morton(Self::coord(origin, cell, dim, x)))
            .collect();
        debug_assert!(
            pkeys.windows(2).all(|w| w[0] <= w[1]),
            "particles not sorted"
        );
        let mut keys = Vec::new();
        let mut starts = Vec::new();
        for (i, &k) in pkeys.iter().enumerate() {
            if keys.last() != Some(&k) {
                keys.push(k);
                starts.push(i as u32);
            }
        }
        starts.push(pos.len() as u32);
        let mut grid = CellGrid {
            origin,
            cell,
            dim: Some(dim),
            keys,
            starts,
            adjacent: Vec::new(),
        };
        // Representative coordinate of each cell: from its first particle.
        let adjacent: Vec<[u32; 27]> = (0..grid.keys.len())
            .into_par_iter()
            .map(|c| grid.adjacent_of(Self::coord(origin, cell, dim, pos[grid.starts[c] as usize])))
            .collect();
        grid.adjacent = adjacent;
        grid
    }

    fn find(&self, key: u64) -> u32 {
        match self.keys.binary_search(&key) {
            Ok(c) => c as u32,
            Err(_) => NONE,
        }
    }

    fn adjacent_of(&self, c: [u32; 3]) -> [u32; 27] {
        let mut out = [NONE; 27];
        let mut n = 0;
        let yr: &[i64] = if self.dim == Some(Dim::Two) {
            &[0]
        } else {
            &[-1, 0, 1]
        };
        for dz in -1i64..=1 {
            for &dy in yr {
                for dx in -1i64..=1 {
                    let q = [c[0] as i64 + dx, c[1] as i64 + dy, c[2] as i64 + dz];
                    if q.iter().any(|&v| v < 0) {
                        continue;
                    }
                    let f = self.find(morton([q[0] as u32, q[1] as u32, q[2] as u32]));
                    if f != NONE {
                        out[n] = f;
                        n += 1;
                    }
                }
            }
        }
        out
    }

    /// Cell index of the particle at sorted index i.
    fn cell_of_particle(&self, i: usize) -> usize {
        // starts is sorted: the last start <= i.
        self.starts.partition_point(|&s| s as usize <= i) - 1
    }

    /// Call `f(j)` for every particle j in the cells adjacent to the cell of point x (candidates:
    /// the caller checks the distance).
    #[inline]
    pub fn for_candidates_near(&self, x: Vec3, mut f: impl FnMut(usize)) {
        let Some(dim) = self.dim else { return };
        let c = (x - self.origin) / self.cell;
        if c.min_element() < -1.0 {
            return;
        }
        let adj = self.adjacent_of(Self::coord(self.origin, self.cell, dim, x));
        for &a in adj.iter().take_while(|&&a| a != NONE) {
            for j in self.starts[a as usize]..self.starts[a as usize + 1] {
                f(j as usize);
            }
        }
    }

    /// Call `f(j)` for the candidates of sorted particle i (cached adjacency).
    #[inline]
    pub fn for_candidates_of(&self, i: usize, mut f: impl FnMut(usize)) {
        let c = self.cell_of_particle(i);
        for &a in self.adjacent[c].iter().take_while(|&&a| a != NONE) {
            for j in self.starts[a as usize]..self.starts[a as usize + 1] {
                f(j as usize);
            }
        }
    }
}

/// Neighbour lists in CSR form: the neighbours of i are `idx[off[i]..off[i + 1]]`, excluding i,
/// in increasing index order.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    pub off: Vec<usize>,
    pub idx: Vec<u32>,
}

/// Rows built per parallel task (fixed, so the CSR layout does not depend on the thread count).
const CHUNK: usize = 2048;

impl NeighbourList {
    /// Neighbours within `radius` of every particle for which `wanted(i)` is true (other rows
    /// stay empty).
    pub fn build(
        grid: &CellGrid,
        pos: &[Vec3],
        radius: f64,
        wanted: impl Fn(usize) -> bool + Sync,
    ) -> NeighbourList {
        let r2 = radius * radius;
        Self::build_rows(pos.len(), |i, out| {
            if !wanted(i) {
                return;
            }
            let xi = pos[i];
            grid.for_candidates_of(i, |j| {
                if j != i && (xi - pos[j]).length_squared() < r2 {
                    out.push(j as u32);
                }
            });
        })
    }

    /// Rows of neighbours of arbitrary query points `q[k]` among particles accepted by `accept`.
    pub fn build_for_points(
        grid: &CellGrid,
        pos: &[Vec3],
        q: &[Vec3],
        radius: f64,
        accept: impl Fn(usize) -> bool + Sync,
    ) -> NeighbourList {
        let r2 = radius * radius;
        Self::build_rows(q.len(), |k, out| {
            let xq = q[k];
            if !xq.is_finite() {
                return;
            }
            grid.for_candidates_near(xq, |j| {
                if accept(j) && (xq - pos[j]).length_squared() < r2 {
                    out.push(j as u32);
                }
            });
        })
    }

    fn build_rows(n: usize, row: impl Fn(usize, &mut Vec<u32>) + Sync) -> NeighbourList {
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut counts = Vec::with_capacity(CHUNK);
                let mut idx = Vec::new();
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let before = idx.len();
                    row(i, &mut idx);
                    idx[before..].sort_unstable();
                    counts.push((idx.len() - before) as u32);
                }
                (counts, idx)
            })
            .collect();
        let total: usize = chunks.iter().map(|(_, v)| v.len()).sum();
        let mut off = Vec::with_capacity(n + 1);
        let mut idx = Vec::with_capacity(total);
        off.push(0);
        for (counts, v) in chunks {
            for c in counts {
                off.push(off.last().unwrap() + c as usize);
            }
            idx.extend_from_slice(&v);
        }
        NeighbourList { off, idx }
    }

    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.idx[self.off[i]..self.off[i + 1]]
    }

    pub fn rows(&self) -> usize {
        self.off.len().saturating_sub(1)
    }

    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        self.off.capacity() * 8 + self.idx.capacity() * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(n: usize, dim: Dim) -> Vec<Vec3> {
        // Deterministic pseudo-random points (xorshift) in a 1 x 0.6 x 0.8 box.
        let mut s: u64 = 0x9e3779b97f4a7c15;
        let mut r = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let y = if dim == Dim::Three { 0.6 * r() } else { 0.0 };
                Vec3::new(r(), y, 0.8 * r())
            })
            .collect()
    }

    #[test]
    fn matches_brute_force_2d_and_3d() {
        for dim in [Dim::Two, Dim::Three] {
            let radius = 0.07;
            let raw = cloud(3000, dim);
            let perm = CellGrid::sort_order(&raw, radius, dim);
            let pos: Vec<Vec3> = perm.iter().map(|&i| raw[i]).collect();
            let grid = CellGrid::build(&pos, radius, dim);
            let nl = NeighbourList::build(&grid, &pos, radius, |_| true);
            for i in 0..pos.len() {
                let brute: Vec<u32> = (0..pos.len())
                    .filter(|&j| j != i && (pos[i] - pos[j]).length_squared() < radius * radius)
                    .map(|j| j as u32)
                    .collect();
                assert_eq!(nl.of(i), &brute[..], "{dim:?} particle {i}");
            }
            // Arbitrary points, including one outside the cloud.
            let q = vec![Vec3::new(0.5, 0.0, 0.4), Vec3::new(2.0, 0.0, 2.0), pos[17]];
            let ql = NeighbourList::build_for_points(&grid, &pos, &q, radius, |j| j % 2 == 0);
            for (k, xq) in q.iter().enumerate() {
                let brute: Vec<u32> = (0..pos.len())
                    .filter(|&j| j % 2 == 0 && (*xq - pos[j]).length_squared() < radius * radius)
                    .map(|j| j as u32)
                    .collect();
                assert_eq!(ql.of(k), &brute[..], "{dim:?} point {k}");
            }
        }
    }

    #[test]
    fn morton_order_is_local() {
        assert_eq!(morton([1, 0, 0]), 1);
        assert_eq!(morton([0, 1, 0]), 2);
        assert_eq!(morton([0, 0, 1]), 4);
        assert_eq!(morton([3, 3, 3]), 63);
    }
}
