//! Cell-linked-list neighbour search.
//!
//! Particles are binned into cubic cells of edge = kernel support, and sorted by the Morton
//! (Z-order) code of their cell, so that particles close in space are close in memory. Occupied
//! cells are kept as a sorted key list (no dense grid: a city-scale domain is mostly empty), each
//! with the indices of its up to 27 (9 in 2D) neighbouring occupied cells, in increasing order:
//! since the particles are sorted by cell, the candidates of a particle then come in increasing
//! index order and the rows need no sort. Neighbour lists are stored as CSR (offsets + u32
//! indices), built in fixed chunks so that the result is identical for any thread count, and
//! appended window by window to the previous list's buffers (no second copy of the lists).

use crate::dim::Dim;
use crate::Vec3;
use rayon::prelude::*;

const NONE: u32 = u32::MAX;

/// Interleave the low 21 bits of x, y, z (Morton code).
pub(crate) fn morton(c: [u32; 3]) -> u64 {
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
    /// Neighbouring occupied cells (including itself) in increasing order, NONE-padded; each
    /// entry is the cell index | its offset code << CELL_BITS (see [`offset_code`]).
    adjacent: Vec<[u32; 27]>,
}

/// Occupied cells in a dense array over their bounding box (transient, for the adjacency).
struct DenseCells {
    lo: [u32; 3],
    n: [usize; 3],
    cell: Vec<u32>,
}

impl DenseCells {
    /// The table of the cells at `coords` (cell c at coords[c]), or None if the bounding box has
    /// more than 16 times as many cells as are occupied (a sparse, city-scale domain: the
    /// binary search of the keys is used there).
    fn of(coords: &[[u32; 3]]) -> Option<DenseCells> {
        let (lo, hi) = coords
            .par_iter()
            .fold_with(([u32::MAX; 3], [0u32; 3]), |(lo, hi), c| {
                (
                    [lo[0].min(c[0]), lo[1].min(c[1]), lo[2].min(c[2])],
                    [hi[0].max(c[0]), hi[1].max(c[1]), hi[2].max(c[2])],
                )
            })
            .reduce(
                || ([u32::MAX; 3], [0u32; 3]),
                |(a, b), (c, d)| {
                    (
                        [a[0].min(c[0]), a[1].min(c[1]), a[2].min(c[2])],
                        [b[0].max(d[0]), b[1].max(d[1]), b[2].max(d[2])],
                    )
                },
            );
        if coords.is_empty() {
            return None;
        }
        let n = [0, 1, 2].map(|a| (hi[a] - lo[a]) as usize + 1);
        let volume = n[0].checked_mul(n[1])?.checked_mul(n[2])?;
        if volume > 16 * coords.len() + 4096 {
            return None;
        }
        let mut cell = vec![NONE; volume];
        for (c, q) in coords.iter().enumerate() {
            let k = ((q[2] - lo[2]) as usize * n[1] + (q[1] - lo[1]) as usize) * n[0]
                + (q[0] - lo[0]) as usize;
            cell[k] = c as u32;
        }
        Some(DenseCells { lo, n, cell })
    }

    /// Index of the occupied cell at coordinate q, NONE if empty or outside the box.
    #[inline]
    fn find(&self, q: [u32; 3]) -> u32 {
        let mut k = 0;
        for a in [2, 1, 0] {
            let d = q[a].wrapping_sub(self.lo[a]) as usize;
            if d >= self.n[a] {
                return NONE;
            }
            k = k * self.n[a] + d;
        }
        self.cell[k]
    }
}

/// Bits of a cell index in an adjacency entry; the 5 bits above hold the offset code.
const CELL_BITS: u32 = 27;
const CELL_MASK: u32 = (1 << CELL_BITS) - 1;

/// Offset code of the adjacent cell at (dx, dy, dz) in {-1, 0, 1}^3: (dx + 1) + 3 (dy + 1) +
/// 9 (dz + 1).
fn offset_code(dx: i64, dy: i64, dz: i64) -> u32 {
    ((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1)) as u32
}

/// Per offset code the (x, y, z) offsets + 1, i.e. the index into [`CellGrid::face_d2`]'s rows.
const CODE_AXES: [[u8; 3]; 27] = {
    let mut t = [[0u8; 3]; 27];
    let mut c = 0;
    while c < 27 {
        t[c] = [(c % 3) as u8, ((c / 3) % 3) as u8, (c / 9) as u8];
        c += 1;
    }
    t
};

impl CellGrid {
    /// Morton order of the particles at `pos` for cells of edge `cell`: returns the permutation
    /// (new index k holds old index perm[k]).
    pub fn sort_order(pos: &[Vec3], cell: f64, dim: Dim) -> Vec<usize> {
        Self::sort_order_at(Self::origin_of(pos, cell), pos, cell, dim)
    }

    /// [`Self::sort_order`] for the cells from `origin` (not the set's own): a rank's owned
    /// particles and halo copies sorted in the cells of the whole particle set
    /// (`halo::CellGeometry`), which keeps them in their one-rank order. Ties in a cell keep
    /// the index order.
    pub fn sort_order_at(origin: Vec3, pos: &[Vec3], cell: f64, dim: Dim) -> Vec<usize> {
        let mut keyed: Vec<(u64, usize)> = pos
            .par_iter()
            .enumerate()
            .map(|(i, &x)| (morton(Self::coord(origin, cell, dim, x)), i))
            .collect();
        keyed.par_sort_unstable();
        keyed.into_iter().map(|(_, i)| i).collect()
    }

    /// The grid origin for cells of edge `cell`: one cell below the lowest position.
    pub(crate) fn origin_of(pos: &[Vec3], cell: f64) -> Vec3 {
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

    /// The cell coordinate of x (2D: y = 1, one layer of cells).
    pub(crate) fn coord(origin: Vec3, cell: f64, dim: Dim, x: Vec3) -> [u32; 3] {
        let c = ((x - origin) / cell).floor();
        let clamp = |v: f64| v.clamp(0.0, (1u32 << 21) as f64 - 2.0) as u32;
        let cy = if dim == Dim::Two { 1 } else { clamp(c.y) };
        [clamp(c.x), cy, clamp(c.z)]
    }

    /// Build the cells of particles at `pos`, which must already be in [`Self::sort_order`].
    pub fn build(pos: &[Vec3], cell: f64, dim: Dim) -> CellGrid {
        Self::build_at(Self::origin_of(pos, cell), pos, cell, dim)
    }

    /// [`Self::build`] with the cells from `origin`; the particles must be in
    /// [`Self::sort_order_at`] of the same origin.
    pub fn build_at(origin: Vec3, pos: &[Vec3], cell: f64, dim: Dim) -> CellGrid {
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
        assert!(
            grid.keys.len() < CELL_MASK as usize,
            "too many cells for the adjacency entries"
        );
        // Representative coordinate of each cell: from its first particle.
        let coords: Vec<[u32; 3]> = (0..grid.keys.len())
            .into_par_iter()
            .map(|c| Self::coord(origin, cell, dim, pos[grid.starts[c] as usize]))
            .collect();
        grid.adjacent = match DenseCells::of(&coords) {
            // The 27 look-ups of every cell in a dense table of the cells' bounding box
            // instead of binary searches of the keys (these were most of the grid build).
            Some(dense) => coords
                .par_iter()
                .map(|&c| grid.adjacent_with(c, |q| dense.find(q)))
                .collect(),
            None => coords.par_iter().map(|&c| grid.adjacent_of(c)).collect(),
        };
        grid
    }

    /// The grid origin (one cell below the lowest particle of the set it was built from).
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// The cell edge.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// The dimension the grid was built for (None for the empty default grid).
    pub fn dim(&self) -> Option<Dim> {
        self.dim
    }

    /// Sorted Morton keys of the occupied cells (cell c has key `keys()[c]`).
    pub(crate) fn keys(&self) -> &[u64] {
        &self.keys
    }

    /// Particle index range of occupied cell c (sorted indices, as [`Self::build`] got them).
    pub(crate) fn cell_range(&self, c: usize) -> std::ops::Range<usize> {
        self.starts[c] as usize..self.starts[c + 1] as usize
    }

    fn find(&self, key: u64) -> u32 {
        match self.keys.binary_search(&key) {
            Ok(c) => c as u32,
            Err(_) => NONE,
        }
    }

    /// The occupied cells adjacent to cell coordinate c (itself included), in increasing order,
    /// with their offset codes.
    fn adjacent_of(&self, c: [u32; 3]) -> [u32; 27] {
        self.adjacent_with(c, |q| self.find(morton(q)))
    }

    /// [`Self::adjacent_of`] with `find(q)` the index of the occupied cell at coordinate q (NONE
    /// if empty).
    #[inline]
    fn adjacent_with(&self, c: [u32; 3], find: impl Fn([u32; 3]) -> u32) -> [u32; 27] {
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
                    let f = find([q[0] as u32, q[1] as u32, q[2] as u32]);
                    if f != NONE {
                        out[n] = f | offset_code(dx, dy, dz) << CELL_BITS;
                        n += 1;
                    }
                }
            }
        }
        out[..n].sort_unstable_by_key(|&a| a & CELL_MASK);
        out
    }

    /// The particle index ranges (increasing, disjoint) of the cells that have, among their
    /// adjacent cells (themselves included), one holding a particle j with `has(j)`. The
    /// neighbour lists are built from these adjacent cells, so a particle outside the ranges has
    /// no such particle in its list (the wall safeguards visit only the rows near walls).
    pub fn ranges_near(&self, has: impl Fn(usize) -> bool + Sync) -> Vec<std::ops::Range<usize>> {
        let cells = self.keys.len();
        let range = |c: usize| self.starts[c] as usize..self.starts[c + 1] as usize;
        let holds: Vec<bool> = (0..cells)
            .into_par_iter()
            .with_min_len(64)
            .map(|c| range(c).any(&has))
            .collect();
        (0..cells)
            .into_par_iter()
            .with_min_len(64)
            .filter(|&c| {
                self.adjacent[c]
                    .iter()
                    .take_while(|&&e| e != NONE)
                    .any(|&e| holds[(e & CELL_MASK) as usize])
            })
            .map(range)
            .collect()
    }

    /// Cell index of the particle at sorted index i.
    fn cell_of_particle(&self, i: usize) -> usize {
        // starts is sorted: the last start <= i.
        self.starts.partition_point(|&s| s as usize <= i) - 1
    }

    /// Call `f(range)` for the particle index range of every occupied cell adjacent to the cell
    /// of point x whose box is closer than sqrt(r2) to x, in increasing order (candidates: the
    /// caller checks the distance). `r2 = f64::INFINITY` visits all adjacent cells.
    #[inline]
    pub fn for_cells_near(&self, x: Vec3, r2: f64, mut f: impl FnMut(std::ops::Range<usize>)) {
        let Some(dim) = self.dim else { return };
        let c = (x - self.origin) / self.cell;
        if c.min_element() < -1.0 {
            return;
        }
        let coord = Self::coord(self.origin, self.cell, dim, x);
        // An occupied cell has its adjacency cached; only a point in an empty cell needs the
        // 27 look-ups.
        let own = self.find(morton(coord));
        let computed;
        let adj = if own != NONE {
            &self.adjacent[own as usize]
        } else {
            computed = self.adjacent_of(coord);
            &computed
        };
        self.for_ranges(adj, x, r2, &mut f);
    }

    /// Call `f(j)` for every particle j in the cells adjacent to the cell of point x, in
    /// increasing order (candidates: the caller checks the distance).
    #[inline]
    pub fn for_candidates_near(&self, x: Vec3, mut f: impl FnMut(usize)) {
        self.for_cells_near(x, f64::INFINITY, |r| r.for_each(&mut f));
    }

    /// [`Self::for_cells_near`] for sorted particle i at x (its cell's cached adjacency, no
    /// look-up).
    #[inline]
    pub fn for_cells_of(
        &self,
        i: usize,
        x: Vec3,
        r2: f64,
        mut f: impl FnMut(std::ops::Range<usize>),
    ) {
        let c = self.cell_of_particle(i);
        self.for_ranges(&self.adjacent[c], x, r2, &mut f);
    }

    /// Squared distances from x to its own cell's faces along each axis, as a table indexed by
    /// [axis][offset + 1]: [lower face^2, 0, upper face^2]; a cell at offset o is at least
    /// sqrt(sum_a face_d2[a][o_a + 1]) away from x. Computed in cell units from the same
    /// t = (x - origin)/cell as [`Self::coord`] and shrunk by 1e-6 cell per axis, which covers
    /// the rounding of t (~2^-31 cell at the largest coordinate 2^21) many times over, so the
    /// bound never exceeds the true distance to a particle of that cell. Axes on which t is
    /// outside the grid (clamped coordinates, query points below the origin) get no bound.
    #[inline]
    fn face_d2(&self, x: Vec3) -> [[f64; 3]; 3] {
        let t = (x - self.origin) / self.cell;
        let axis = |ta: f64| {
            if !(0.0..(1u32 << 21) as f64 - 2.0).contains(&ta) {
                return [0.0; 3];
            }
            let f = ta - ta.floor();
            let lo = (f - 1e-6).max(0.0) * self.cell;
            let hi = (1.0 - f - 1e-6).max(0.0) * self.cell;
            [lo * lo, 0.0, hi * hi]
        };
        [axis(t.x), axis(t.y), axis(t.z)]
    }

    /// The particle ranges of the cells `adj` (adjacent to the cell of x) that may hold points
    /// closer than sqrt(r2) to x, i.e. whose lower distance bound from [`Self::face_d2`] is below
    /// it, in increasing order, ranges that touch merged into one. With r = the cell edge this
    /// leaves out about a quarter of the 27 (the corner and edge cells that the sphere around x
    /// does not reach). In 2D all offsets in y are 0, so the y faces do not count.
    #[inline]
    fn for_ranges(
        &self,
        adj: &[u32; 27],
        x: Vec3,
        r2: f64,
        f: &mut impl FnMut(std::ops::Range<usize>),
    ) {
        let fd = self.face_d2(x);
        let mut run = 0u32..0u32;
        for &e in adj.iter().take_while(|&&e| e != NONE) {
            let o = CODE_AXES[(e >> CELL_BITS) as usize];
            let d2 = fd[0][o[0] as usize] + fd[1][o[1] as usize] + fd[2][o[2] as usize];
            if d2 < r2 {
                // Cells adjacent in the sorted order hold adjacent particle ranges: they are
                // passed as one range (fewer, longer ranges for the callers' loops).
                let a = (e & CELL_MASK) as usize;
                let (s, e) = (self.starts[a], self.starts[a + 1]);
                if s == run.end {
                    run.end = e;
                } else {
                    if !run.is_empty() {
                        f(run.start as usize..run.end as usize);
                    }
                    run = s..e;
                }
            }
        }
        if !run.is_empty() {
            f(run.start as usize..run.end as usize);
        }
    }
}

/// Positions relative to the grid origin in single precision, one array per axis (the
/// candidate test of [`NeighbourList::rebuild`]), padded with LANES infinite entries so that a
/// block of LANES may start at any particle. Transient: 12 B per particle while the lists are
/// built (the refresh is not the memory peak of a step).
struct Coords32 {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

/// Candidates tested per block.
const LANES: usize = 8;

/// The f32 squared-distance bounds of a radius: d2f < `inside` only if the f64 test
/// |x_i - x_j|^2 < radius^2 holds, d2f >= `outside` only if it fails; between them the f64 test
/// decides.
#[derive(Clone, Copy)]
struct Band {
    inside: f32,
    outside: f32,
}

impl Coords32 {
    /// The coordinates and the [`Band`] of `radius`.
    fn of(pos: &[Vec3], origin: Vec3, radius: f64) -> (Coords32, Band) {
        let n = pos.len();
        let (mut x, mut y, mut z) = (
            vec![0f32; n + LANES],
            vec![0f32; n + LANES],
            vec![0f32; n + LANES],
        );
        const BLOCK: usize = 4096;
        let extent = x
            .par_chunks_mut(BLOCK)
            .zip(y.par_chunks_mut(BLOCK))
            .zip(z.par_chunks_mut(BLOCK))
            .enumerate()
            .map(|(b, ((x, y), z))| {
                let mut e = 0.0f64;
                for k in 0..x.len() {
                    let i = b * BLOCK + k;
                    let r = if i < n {
                        let d = pos[i] - origin;
                        e = e.max(d.abs().max_element());
                        d.as_vec3()
                    } else {
                        glam::Vec3::INFINITY
                    };
                    (x[k], y[k], z[k]) = (r.x, r.y, r.z);
                }
                e
            })
            .reduce(|| 0.0, f64::max);
        (Coords32 { x, y, z }, Band::of(radius, extent))
    }

    /// Bits l < LANES of the block at k0: (d2f < band.inside, d2f < band.outside), with
    /// d2f = (dx^2 + dy^2) + dz^2 in f32.
    #[inline]
    fn block_masks(&self, k0: usize, xf: [f32; 3], band: Band) -> (u32, u32) {
        let bx: &[f32; LANES] = self.x[k0..k0 + LANES].try_into().unwrap();
        let by: &[f32; LANES] = self.y[k0..k0 + LANES].try_into().unwrap();
        let bz: &[f32; LANES] = self.z[k0..k0 + LANES].try_into().unwrap();
        #[cfg(target_arch = "x86_64")]
        {
            // SSE is part of the x86_64 baseline; LLVM does not turn the portable loop below
            // into packed compares and a movemask by itself.
            use std::arch::x86_64::*;
            // SAFETY: bx, by, bz hold LANES = 8 floats each, so the unaligned 4-float loads at
            // offsets 0 and 4 are in bounds.
            unsafe {
                let (xi, yi, zi) = (_mm_set1_ps(xf[0]), _mm_set1_ps(xf[1]), _mm_set1_ps(xf[2]));
                let (lo, hi) = (_mm_set1_ps(band.inside), _mm_set1_ps(band.outside));
                let half = |o: usize| {
                    let dx = _mm_sub_ps(_mm_loadu_ps(bx.as_ptr().add(o)), xi);
                    let dy = _mm_sub_ps(_mm_loadu_ps(by.as_ptr().add(o)), yi);
                    let dz = _mm_sub_ps(_mm_loadu_ps(bz.as_ptr().add(o)), zi);
                    let d2 = _mm_add_ps(
                        _mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                        _mm_mul_ps(dz, dz),
                    );
                    (
                        _mm_movemask_ps(_mm_cmplt_ps(d2, lo)) as u32,
                        _mm_movemask_ps(_mm_cmplt_ps(d2, hi)) as u32,
                    )
                };
                let (a, b) = (half(0), half(4));
                (a.0 | (b.0 << 4), a.1 | (b.1 << 4))
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let (mut inside, mut maybe) = (0u32, 0u32);
            for l in 0..LANES {
                let (dx, dy, dz) = (bx[l] - xf[0], by[l] - xf[1], bz[l] - xf[2]);
                let d2 = dx * dx + dy * dy + dz * dz;
                inside |= u32::from(d2 < band.inside) << l;
                maybe |= u32::from(d2 < band.outside) << l;
            }
            (inside, maybe)
        }
    }

    #[inline]
    fn at(&self, i: usize) -> [f32; 3] {
        [self.x[i], self.y[i], self.z[i]]
    }
}

impl Band {
    /// Bounds for `radius` with coordinates of magnitude <= `extent` (relative to the origin).
    ///
    /// Error of the f32 distance df against the exact d (u = 2^-24): each coordinate is rounded
    /// to f32 within ~u E (E = extent; the f64 subtraction of the origin adds 2^-53 E), so the
    /// difference vector is within 2 sqrt(3) u E + u |d| (its own rounding) of the exact one,
    /// and the f32 squared length carries a relative error below 3 u (below 1.5 u on df):
    /// |df - d| < 3.5 u E + 2.5 u d. The f64 test itself is within 2^-52 of the exact one.
    /// The band takes delta = 8 u E + 1e-5 radius, a few times that bound, and rounds its
    /// squares outwards by 1e-6 (the f32 conversion errs by at most u).
    fn of(radius: f64, extent: f64) -> Band {
        let u = f64::from(f32::EPSILON) * 0.5;
        let delta = 8.0 * u * extent + 1e-5 * radius;
        let lo = (radius - delta).max(0.0);
        let hi = radius + delta;
        Band {
            inside: (lo * lo * (1.0 - 1e-6)) as f32,
            outside: (hi * hi * (1.0 + 1e-6)) as f32,
        }
    }
}

/// Left-packing table: LEFT_PACK[m] lists the set bits of the 8-bit mask m in increasing order
/// (the rest of the entry is unused), LEFT_PACK_N[m] how many there are. 8 KiB: stays in L1.
static LEFT_PACK: [[u32; LANES]; 256] = {
    let mut t = [[0u32; LANES]; 256];
    let mut m = 0;
    while m < 256 {
        let (mut k, mut l) = (0, 0);
        while l < LANES {
            if m & (1 << l) != 0 {
                t[m][k] = l as u32;
                k += 1;
            }
            l += 1;
        }
        m += 1;
    }
    t
};
static LEFT_PACK_N: [u8; 256] = {
    let mut t = [0u8; 256];
    let mut m = 0;
    while m < 256 {
        t[m] = (m as u32).count_ones() as u8;
        m += 1;
    }
    t
};

/// dst[l] = base + lanes[l] for l < LANES.
#[inline]
fn write_lanes(dst: &mut [u32; LANES], lanes: &[u32; LANES], base: u32) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: dst and lanes hold 8 u32 each: two unaligned 4-lane loads and stores.
        unsafe {
            let b = _mm_set1_epi32(base as i32);
            let (s, d) = (
                lanes.as_ptr() as *const __m128i,
                dst.as_mut_ptr() as *mut __m128i,
            );
            _mm_storeu_si128(d, _mm_add_epi32(_mm_loadu_si128(s), b));
            _mm_storeu_si128(d.add(1), _mm_add_epi32(_mm_loadu_si128(s.add(1)), b));
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    for l in 0..LANES {
        dst[l] = base + lanes[l];
    }
}

/// Append to `out` the candidates j in `range` with |x - pos[j]|^2 < r2 (the f64 test) and
/// j != skip, in order. Blocks of LANES candidates are tested in f32 against the [`Band`] of
/// the radius: the lanes surely inside are taken, the (rare) lanes in the band get the f64
/// test, and the block's accepted indices are written with one table look-up (left-packing,
/// no data-dependent branch: the old per-candidate branch-free f64 loop cost about twice as
/// much). The result is exactly the f64 test's.
#[allow(clippy::too_many_arguments)]
#[inline]
fn push_within_banded(
    out: &mut Vec<u32>,
    pos: &[Vec3],
    c32: &Coords32,
    range: std::ops::Range<usize>,
    x: Vec3,
    xf: [f32; 3],
    r2: f64,
    band: Band,
    skip: usize,
) {
    let start = out.len();
    // Room for every candidate plus one full block of slack.
    out.resize(start + range.len() + LANES, 0);
    let slots = &mut out[start..];
    let mut m = 0;
    let mut k0 = range.start;
    while k0 < range.end {
        // A full block (the arrays are padded); lanes past the range are masked off.
        let (mut take, maybe) = c32.block_masks(k0, xf, band);
        let left = range.end - k0;
        let valid = if left < LANES {
            (1u32 << left) - 1
        } else {
            0xff
        };
        let mut band_lanes = maybe & !take & valid;
        while band_lanes != 0 {
            let l = band_lanes.trailing_zeros();
            band_lanes &= band_lanes - 1;
            take |= u32::from((x - pos[k0 + l as usize]).length_squared() < r2) << l;
        }
        // The particle itself (d = 0) is not its own neighbour.
        let own = skip.wrapping_sub(k0);
        if own < LANES {
            take &= !(1u32 << own);
        }
        let take = (take & valid) as usize;
        let dst: &mut [u32; LANES] = (&mut slots[m..m + LANES]).try_into().unwrap();
        write_lanes(dst, &LEFT_PACK[take], k0 as u32);
        m += LEFT_PACK_N[take] as usize;
        k0 += LANES;
    }
    out.truncate(start + m);
}

/// Neighbour lists in CSR form: the neighbours of i are `idx[off[i]..off[i + 1]]`, excluding i,
/// in increasing index order.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    pub off: Vec<usize>,
    pub idx: Vec<u32>,
    /// Per-chunk buffers of the build (indices, row counts), kept so that a rebuild neither
    /// allocates nor faults in fresh pages for them.
    scratch: Vec<(Vec<u32>, Vec<u32>)>,
}

/// Rows built per parallel task (fixed, so the CSR layout does not depend on the thread count).
const CHUNK: usize = 2048;

/// Chunks built in parallel before they are appended to the list: bounds the temporary memory to
/// WINDOW chunks instead of a second copy of all lists.
const WINDOW: usize = 16;

impl NeighbourList {
    /// Neighbours within `radius` of every particle for which `wanted(i)` is true (other rows
    /// stay empty).
    pub fn build(
        grid: &CellGrid,
        pos: &[Vec3],
        radius: f64,
        wanted: impl Fn(usize) -> bool + Sync,
    ) -> NeighbourList {
        let mut nl = NeighbourList::default();
        nl.rebuild(grid, pos, radius, wanted);
        nl
    }

    /// [`Self::build`] into this list's buffers (reused: no allocation once they are big enough).
    ///
    /// The candidates of the cells near x_i are tested in single precision, eight at a time,
    /// against bounds of the f32 rounding error (see [`Band`], [`push_within_banded`]); only
    /// candidates within those bounds of the radius get the f64 test |x_i - x_j|^2 < radius^2.
    /// The lists are exactly those of the f64 test alone, in the same order.
    pub fn rebuild(
        &mut self,
        grid: &CellGrid,
        pos: &[Vec3],
        radius: f64,
        wanted: impl Fn(usize) -> bool + Sync,
    ) {
        self.rebuild_with_rows(grid, pos, radius, wanted, |_, _| 0.0);
    }

    /// [`Self::rebuild`] that also returns `row_value(i, neighbours of i)` for every row (also
    /// for rows that are not wanted, which have no neighbours), evaluated right after row i was
    /// built, while its neighbours' data are in cache (the density is summed this way).
    pub fn rebuild_with_rows(
        &mut self,
        grid: &CellGrid,
        pos: &[Vec3],
        radius: f64,
        wanted: impl Fn(usize) -> bool + Sync,
        row_value: impl Fn(usize, &[u32]) -> f64 + Sync,
    ) -> Vec<f64> {
        let r2 = radius * radius;
        let (c32, band) = Coords32::of(pos, grid.origin, radius);
        let (_, values) = self.build_rows_and_values(pos.len(), |i, out, _: &mut Vec<()>| {
            let before = out.len();
            if wanted(i) {
                let xi = pos[i];
                let xf = c32.at(i);
                grid.for_cells_of(i, xi, r2, |range| {
                    push_within_banded(out, pos, &c32, range, xi, xf, r2, band, i)
                });
            }
            row_value(i, &out[before..])
        });
        values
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
        let mut nl = NeighbourList::default();
        nl.build_rows(q.len(), |k, out, _: &mut Vec<()>| {
            let xq = q[k];
            if !xq.is_finite() {
                return;
            }
            grid.for_candidates_near(xq, |j| {
                if accept(j) && (xq - pos[j]).length_squared() < r2 {
                    out.push(j as u32);
                }
            });
        });
        nl
    }

    /// Rows 0..n: `row(i, idx, vals)` appends row i's neighbour indices, in increasing order, and
    /// as many per-pair values (`V = ()` for none) to its arguments; the pair values of all rows,
    /// aligned with `self.idx`, end up in `vals`. Rows are built in parallel in fixed chunks of
    /// CHUNK rows, WINDOW chunks at a time, and appended in row order to the reused buffers.
    pub fn build_rows<V: Send>(
        &mut self,
        n: usize,
        row: impl Fn(usize, &mut Vec<u32>, &mut Vec<V>) + Sync,
    ) -> Vec<V> {
        let (vals, _) = self.build_rows_and_values(n, |i, idx, v| {
            row(i, idx, v);
            0.0
        });
        vals
    }

    /// [`Self::build_rows`] whose `row` also returns one value per row; returns the pair values
    /// and the row values.
    fn build_rows_and_values<V: Send>(
        &mut self,
        n: usize,
        row: impl Fn(usize, &mut Vec<u32>, &mut Vec<V>) -> f64 + Sync,
    ) -> (Vec<V>, Vec<f64>) {
        self.off.clear();
        self.off.resize(n + 1, 0);
        self.idx.clear();
        let mut vals = Vec::new();
        let mut row_vals = vec![0.0; n];
        let chunks = n.div_ceil(CHUNK);
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.resize_with(WINDOW, Default::default);
        for w in (0..chunks).step_by(WINDOW) {
            let wn = (w + WINDOW).min(chunks) - w;
            let rows = w * CHUNK..((w + wn) * CHUNK).min(n);
            // Rows of the window's chunks in parallel, each chunk into its own buffers; the
            // row values straight into their place.
            let pair_vals: Vec<Vec<V>> = scratch[..wn]
                .par_iter_mut()
                .zip(row_vals[rows.clone()].par_chunks_mut(CHUNK))
                .enumerate()
                .map(|(k, ((idx, counts), rv))| {
                    let first = (w + k) * CHUNK;
                    idx.clear();
                    counts.clear();
                    let mut v = Vec::new();
                    for (l, rv) in rv.iter_mut().enumerate() {
                        let before = idx.len();
                        *rv = row(first + l, idx, &mut v);
                        debug_assert!(idx[before..].windows(2).all(|p| p[0] < p[1]));
                        counts.push((idx.len() - before) as u32);
                    }
                    debug_assert!(v.is_empty() || v.len() == idx.len());
                    v
                })
                .collect();
            let mut last = self.off[rows.start];
            let mut i = rows.start;
            for (_, counts) in &scratch[..wn] {
                for &c in counts {
                    last += c as usize;
                    i += 1;
                    self.off[i] = last;
                }
            }
            // Append the window's indices, chunk by chunk in parallel.
            let start = self.idx.len();
            let total = last - start;
            self.idx.reserve(total);
            let mut rest = &mut self.idx.spare_capacity_mut()[..total];
            let mut parts = Vec::with_capacity(wn);
            for (idx, _) in &scratch[..wn] {
                let (head, tail) = rest.split_at_mut(idx.len());
                parts.push((head, idx));
                rest = tail;
            }
            parts.into_par_iter().for_each(|(dst, src)| {
                for (d, &s) in dst.iter_mut().zip(src.iter()) {
                    d.write(s);
                }
            });
            // SAFETY: the `total` entries after `start` were all written just above.
            unsafe { self.idx.set_len(start + total) };
            for v in pair_vals {
                vals.extend(v);
            }
        }
        self.scratch = scratch;
        (vals, row_vals)
    }

    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.idx[self.off[i]..self.off[i + 1]]
    }

    /// Call `f(j, x_i - x_j, |x_i - x_j|)` for the neighbours j of row i, in order, skipping
    /// those at distance `min_r` or closer (a coincident pair has no kernel-gradient direction).
    #[inline]
    pub fn for_pairs_apart(
        &self,
        pos: &[Vec3],
        i: usize,
        min_r: f64,
        mut f: impl FnMut(usize, Vec3, f64),
    ) {
        let xi = pos[i];
        for &j in self.of(i) {
            let j = j as usize;
            let d = xi - pos[j];
            let r = d.length();
            if r > min_r {
                f(j, d, r);
            }
        }
    }

    pub fn rows(&self) -> usize {
        self.off.len().saturating_sub(1)
    }

    /// Heap bytes held.
    pub fn bytes(&self) -> usize {
        let scratch: usize = self
            .scratch
            .iter()
            .map(|(i, c)| (i.capacity() + c.capacity()) * 4)
            .sum();
        self.off.capacity() * 8 + self.idx.capacity() * 4 + scratch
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

    /// The particles closer than `radius` to particle i, by testing every particle.
    fn brute_force(pos: &[Vec3], i: usize, radius: f64) -> Vec<u32> {
        (0..pos.len())
            .filter(|&j| j != i && (pos[i] - pos[j]).length_squared() < radius * radius)
            .map(|j| j as u32)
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
                assert_eq!(
                    nl.of(i),
                    &brute_force(&pos, i, radius)[..],
                    "{dim:?} particle {i}"
                );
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

    /// Pairs at exactly the radius (a lattice of spacing radius/2) and far from the origin
    /// (the f32 band widens with the coordinates): the lists are those of the f64 test alone.
    #[test]
    fn lattice_pairs_at_the_radius_and_far_from_the_origin() {
        for (dim, offset) in [
            (Dim::Three, Vec3::ZERO),
            (Dim::Three, Vec3::new(3.0e4, -1.0e3, 7.5e3)),
            (Dim::Two, Vec3::new(-2.0e5, 0.0, 1.0e5)),
        ] {
            let (dx, radius) = (0.05, 0.1);
            let ny = if dim == Dim::Three { 9 } else { 1 };
            let mut raw = Vec::new();
            for k in 0..9 {
                for j in 0..ny {
                    for i in 0..9 {
                        raw.push(offset + Vec3::new(i as f64, j as f64, k as f64) * dx);
                    }
                }
            }
            let perm = CellGrid::sort_order(&raw, radius, dim);
            let pos: Vec<Vec3> = perm.iter().map(|&i| raw[i]).collect();
            let grid = CellGrid::build(&pos, radius, dim);
            let nl = NeighbourList::build(&grid, &pos, radius, |_| true);
            let mut n_pairs = 0;
            for i in 0..pos.len() {
                let brute = brute_force(&pos, i, radius);
                assert_eq!(nl.of(i), &brute[..], "{dim:?} {offset} particle {i}");
                n_pairs += brute.len();
            }
            assert!(n_pairs > 0);
        }
    }

    /// Two clumps far apart: the bounding box of the cells is mostly empty, so the adjacency
    /// comes from the binary search of the keys instead of the dense table.
    #[test]
    fn sparse_domain_matches_brute_force() {
        let radius = 0.07;
        let mut raw = cloud(800, Dim::Three);
        raw.extend(
            cloud(800, Dim::Three)
                .iter()
                .map(|&x| x + Vec3::new(40.0, 3.0, 25.0)),
        );
        let perm = CellGrid::sort_order(&raw, radius, Dim::Three);
        let pos: Vec<Vec3> = perm.iter().map(|&i| raw[i]).collect();
        let grid = CellGrid::build(&pos, radius, Dim::Three);
        let coords: Vec<[u32; 3]> = (0..grid.keys.len())
            .map(|c| {
                CellGrid::coord(
                    grid.origin,
                    radius,
                    Dim::Three,
                    pos[grid.starts[c] as usize],
                )
            })
            .collect();
        assert!(DenseCells::of(&coords).is_none());
        let nl = NeighbourList::build(&grid, &pos, radius, |_| true);
        for i in 0..pos.len() {
            assert_eq!(nl.of(i), &brute_force(&pos, i, radius)[..], "particle {i}");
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
