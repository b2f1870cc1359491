//! The particle data that crosses ranks: halo copies, their per-iteration refresh, and the
//! migration of owned particles to the rank of their cell (domain decomposition: partition.rs
//! says which rank owns a cell, halo.rs which cells a rank must read).
//!
//! # One message per rank pair, all fields, in one list
//! A halo copy is a full particle: every per-particle array of [`Particles`] (pos, vel, rho,
//! p, p_rate, mass, kind, surface, id, wall_point, normal, body) is sent, so that any operator
//! that reads a neighbour on one rank reads the same numbers on N ranks, and a migrated
//! particle is the particle it was. The arrays are named once, by the `each_array!` list of
//! particles.rs, whose exhaustive destructuring makes a field added to `Particles` a compile
//! error there until it is listed; the same list drives `permute`/`retain`, the packing and the
//! unpacking here, so no field can be forgotten by one of them.
//!
//! The message to rank s is one f64 buffer (one `Comm::all_to_all_f64` for all ranks), field
//! by field ("structure of arrays", the layout of `Particles`): all positions of the sent
//! particles, then all velocities, ... in the `each_array!` order. A particle takes
//! [`words_per_particle`] f64 words ([`Wire::WORDS`] per field: 3 per Vec3, 1 otherwise).
//! Values that are not f64 travel as the bits of one f64 word ([`Wire`]): u64 ids as
//! `f64::from_bits(id)`, i32 body ids as the bits of the sign-extended i64, the kind code and
//! the surface flag as small integers. Nothing is computed on those words (MPI copies bytes
//! for `MPI_DOUBLE`), so every value, NaN payloads and signed zeros included, arrives bit for
//! bit. One f64 stream rather than an f64 and a u64 message halves the number of collectives;
//! it costs 8 bytes for a 1-byte kind or flag (20 words = 160 bytes a particle against the 142
//! bytes held, [`Particles::bytes_per_particle`]).
//!
//! # Halo
//! [`Halo::build`] drops the halo copies a set holds, makes the request of the receiver
//! (halo.rs: the cells around its particles and its wall markers), passes the requests, makes
//! the send lists (the owned particles in the cells asked of this rank) and ships those
//! particles; the copies are appended after the owned particles, from rank 0 up, each rank's
//! in the sender's index order: `n_owned` stays the owned count, the copies are
//! `n_owned..len()`. The [`Halo`] keeps the send lists and the receive counts, so that a field
//! changed on the owners (the pressure of each PPE iteration; vel, rho after a step) is brought
//! to the copies by one all-to-all of that field alone ([`Halo::refresh`]), in the same order.
//! The lists name indices: they hold until the owned particles are reordered, moved to other
//! cells or migrated; then the halo is built again.
//!
//! # Migration
//! [`migrate`] drops the halo copies, sends every owned particle whose cell
//! (`partition.rank_of(geom.key(pos))`) belongs to another rank to that rank, keeps the others
//! in their order and puts the received ones in rank order (each rank's in the sender's
//! index order) around them: those of lower ranks before the kept ones, those of higher ranks
//! after. Deterministic, so the caller's sort by cell gives the same set on every run; and if
//! the ranks' owned particles were their ranges of one global order (the last step's sort by
//! cell, ranks owning contiguous ranges of it), each rank's set is that order restricted to
//! its new particles, so a stable sort by cell gives the one-rank order (ranks.rs).
//! After it every rank owns exactly the particles of its cells (a particle that left the
//! partition's occupied cells still has an owner: a partition covers the whole key line). It
//! serves after a step (particles cross a rank boundary), after a new partition (rebalancing)
//! and to scatter a case read on one rank.
//!
//! Every function here is a collective: every rank calls it, in the same order.

use crate::comm::Comm;
use crate::halo::{send_lists, CellGeometry, HaloRequest};
use crate::particles::{ArrayVisitor, ArrayVisitorMut, Kind, Particles};
use crate::partition::Partition;
use crate::Vec3;

/// A per-particle value as f64 words of a message, exactly (module doc).
pub trait Wire: Copy + Send + Sync + 'static {
    /// Number of f64 words of one value.
    const WORDS: usize;
    /// Append the `WORDS` words of `self`.
    fn put(self, out: &mut Vec<f64>);
    /// The value of `w` (`w.len() == WORDS`), as written by [`Wire::put`].
    fn get(w: &[f64]) -> Self;
}

impl Wire for f64 {
    const WORDS: usize = 1;
    fn put(self, out: &mut Vec<f64>) {
        out.push(self);
    }
    fn get(w: &[f64]) -> f64 {
        w[0]
    }
}

impl Wire for Vec3 {
    const WORDS: usize = 3;
    fn put(self, out: &mut Vec<f64>) {
        out.extend_from_slice(&[self.x, self.y, self.z]);
    }
    fn get(w: &[f64]) -> Vec3 {
        Vec3::new(w[0], w[1], w[2])
    }
}

impl Wire for u64 {
    const WORDS: usize = 1;
    fn put(self, out: &mut Vec<f64>) {
        out.push(f64::from_bits(self));
    }
    fn get(w: &[f64]) -> u64 {
        w[0].to_bits()
    }
}

impl Wire for i32 {
    const WORDS: usize = 1;
    fn put(self, out: &mut Vec<f64>) {
        out.push(f64::from_bits(self as i64 as u64));
    }
    fn get(w: &[f64]) -> i32 {
        let v = w[0].to_bits() as i64;
        i32::try_from(v).unwrap_or_else(|_| panic!("not an i32 on the wire: {v:#x}"))
    }
}

impl Wire for bool {
    const WORDS: usize = 1;
    fn put(self, out: &mut Vec<f64>) {
        out.push(f64::from_bits(u64::from(self)));
    }
    fn get(w: &[f64]) -> bool {
        match w[0].to_bits() {
            0 => false,
            1 => true,
            b => panic!("not a bool on the wire: {b:#x}"),
        }
    }
}

impl Wire for Kind {
    const WORDS: usize = 1;
    fn put(self, out: &mut Vec<f64>) {
        out.push(f64::from_bits(self as u8 as u64));
    }
    fn get(w: &[f64]) -> Kind {
        let b = w[0].to_bits();
        u8::try_from(b)
            .ok()
            .and_then(Kind::from_code)
            .unwrap_or_else(|| panic!("not a kind code on the wire: {b:#x}"))
    }
}

/// f64 words of one particle in a message: the sum of [`Wire::WORDS`] over the arrays.
pub fn words_per_particle() -> usize {
    struct Words(usize);
    impl ArrayVisitor for Words {
        fn visit<T: Wire>(&mut self, _: &'static str, _: &[T]) {
            self.0 += T::WORDS;
        }
    }
    let mut w = Words(0);
    Particles::default().visit_arrays(&mut w);
    w.0
}

/// Append the message of particles `idx` (any indices of `parts`, in that order) to `out`:
/// field by field, in the `each_array!` order (module doc).
pub fn pack(parts: &Particles, idx: &[usize], out: &mut Vec<f64>) {
    struct Pack<'a> {
        idx: &'a [usize],
        out: &'a mut Vec<f64>,
    }
    impl ArrayVisitor for Pack<'_> {
        fn visit<T: Wire>(&mut self, _: &'static str, a: &[T]) {
            for &i in self.idx {
                a[i].put(self.out);
            }
        }
    }
    out.reserve(idx.len() * words_per_particle());
    parts.visit_arrays(&mut Pack { idx, out });
}

/// Append the particles of message `buf` ([`pack`]) to `parts`, `n_owned` unchanged (they
/// come after the owned particles, as halo copies, unless the caller owns them). Returns
/// their number.
pub fn unpack_append(parts: &mut Particles, buf: &[f64]) -> usize {
    struct Unpack<'a> {
        buf: &'a [f64],
        n: usize,
        at: usize,
    }
    impl ArrayVisitorMut for Unpack<'_> {
        fn visit<T: Wire>(&mut self, _: &'static str, a: &mut Vec<T>) {
            let end = self.at + self.n * T::WORDS;
            a.extend(self.buf[self.at..end].chunks_exact(T::WORDS).map(T::get));
            self.at = end;
        }
    }
    let w = words_per_particle();
    assert_eq!(
        buf.len() % w,
        0,
        "a message of {} words is not of {w}-word particles",
        buf.len()
    );
    let n = buf.len() / w;
    let mut u = Unpack { buf, n, at: 0 };
    parts.visit_arrays_mut(&mut u);
    debug_assert_eq!(u.at, buf.len());
    n
}

/// The messages of `lists` (one per rank).
fn pack_lists(parts: &Particles, lists: &[Vec<usize>]) -> Vec<Vec<f64>> {
    lists
        .iter()
        .map(|l| {
            let mut out = Vec::new();
            pack(parts, l, &mut out);
            out
        })
        .collect()
}

fn check_sizes(partition: &Partition, comm: &dyn Comm) {
    assert_eq!(
        partition.n_ranks(),
        comm.size(),
        "a partition among {} ranks on {} ranks",
        partition.n_ranks(),
        comm.size()
    );
}

/// The halo of a rank, as exchanged (module doc): which owned particles went to which rank and
/// how many copies came from each.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Halo {
    /// `send[s]`: the indices of the owned particles sent to rank s (increasing).
    send: Vec<Vec<usize>>,
    /// `recv[s]`: the number of copies received from rank s (stored from rank 0 up).
    recv: Vec<usize>,
    /// The owned count when the halo was built.
    n_owned: usize,
}

impl Halo {
    /// Drop the halo copies of `parts`, then request, receive and append the halo of this rank
    /// (module doc). `parts` holds this rank's owned particles (`0..n_owned`), `geom` and
    /// `partition` are those of every rank. A collective (three all-to-alls).
    pub fn build(
        parts: &mut Particles,
        geom: &CellGeometry,
        partition: &Partition,
        comm: &dyn Comm,
    ) -> Halo {
        check_sizes(partition, comm);
        parts.drop_halo();
        let n_owned = parts.n_owned;
        let request = HaloRequest::build(parts, geom, partition, comm.rank());
        let asked = request.exchange(comm);
        let send = send_lists(parts, geom, &asked);
        let got = comm.all_to_all_f64(&pack_lists(parts, &send));
        let mut recv = Vec::with_capacity(got.len());
        for (s, buf) in got.iter().enumerate() {
            let start = parts.len();
            recv.push(unpack_append(parts, buf));
            debug_assert!(
                parts.pos[start..]
                    .iter()
                    .all(|&x| request.per_rank[s].binary_search(&geom.key(x)).is_ok()),
                "rank {s} sent a particle of a cell not asked for"
            );
        }
        parts.n_owned = n_owned;
        Halo {
            send,
            recv,
            n_owned,
        }
    }

    /// The owned count the halo was built for (the copies start there).
    pub fn n_owned(&self) -> usize {
        self.n_owned
    }

    /// Number of halo copies.
    pub fn n_halo(&self) -> usize {
        self.recv.iter().sum()
    }

    /// `send_lists()[s]`: the owned indices sent to rank s.
    pub fn send_lists(&self) -> &[Vec<usize>] {
        &self.send
    }

    /// `recv_counts()[s]`: the copies received from rank s (stored in rank order).
    pub fn recv_counts(&self) -> &[usize] {
        &self.recv
    }

    /// Number of owned particles sent (a particle sent to two ranks counts twice): the
    /// particles of one refresh; times `T::WORDS * 8` its bytes.
    pub fn n_sent(&self) -> usize {
        self.send.iter().map(Vec::len).sum()
    }

    /// Overwrite the halo copies' entries of `values` (indices `n_owned..n_owned + n_halo`,
    /// one per particle of the set the halo was built on) with the owners' current values:
    /// each rank sends `values[i]` for its send lists, one all-to-all. A collective.
    pub fn refresh<T: Wire>(&self, comm: &dyn Comm, values: &mut [T]) {
        assert_eq!(
            values.len(),
            self.n_owned + self.n_halo(),
            "values of another particle set"
        );
        assert_eq!(self.send.len(), comm.size(), "a halo of another comm");
        let msgs: Vec<Vec<f64>> = self
            .send
            .iter()
            .map(|l| {
                let mut out = Vec::with_capacity(l.len() * T::WORDS);
                for &i in l {
                    values[i].put(&mut out);
                }
                out
            })
            .collect();
        let got = comm.all_to_all_f64(&msgs);
        let mut at = self.n_owned;
        for (s, buf) in got.iter().enumerate() {
            assert_eq!(
                buf.len(),
                self.recv[s] * T::WORDS,
                "rank {s} sent {} words for {} copies",
                buf.len(),
                self.recv[s]
            );
            for (v, w) in values[at..at + self.recv[s]]
                .iter_mut()
                .zip(buf.chunks_exact(T::WORDS))
            {
                *v = T::get(w);
            }
            at += self.recv[s];
        }
    }

    /// [`Self::refresh`] of a scalar field (the pressure of each PPE iteration, rho).
    pub fn refresh_f64(&self, comm: &dyn Comm, values: &mut [f64]) {
        self.refresh(comm, values)
    }

    /// [`Self::refresh`] of a vector field (vel).
    pub fn refresh_vec3(&self, comm: &dyn Comm, values: &mut [Vec3]) {
        self.refresh(comm, values)
    }
}

/// What a [`migrate`] moved: `sent[s]` / `received[s]` particles to / from rank s.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Migration {
    pub sent: Vec<usize>,
    pub received: Vec<usize>,
}

/// Give every owned particle to the rank of its cell (module doc): drop the halo copies, send
/// the owned particles of other ranks' cells there, keep the rest in order, the received ones
/// of lower ranks before them and those of higher ranks after them (rank order), all owned. A
/// collective (one all-to-all).
pub fn migrate(
    parts: &mut Particles,
    geom: &CellGeometry,
    partition: &Partition,
    comm: &dyn Comm,
) -> Migration {
    check_sizes(partition, comm);
    parts.drop_halo();
    let rank = comm.rank();
    let dest: Vec<usize> = parts
        .pos
        .iter()
        .map(|&x| partition.rank_of(geom.key(x)))
        .collect();
    let mut lists = vec![Vec::new(); comm.size()];
    for (i, &d) in dest.iter().enumerate() {
        if d != rank {
            lists[d].push(i);
        }
    }
    let got = comm.all_to_all_f64(&pack_lists(parts, &lists));
    let sent: Vec<usize> = lists.iter().map(Vec::len).collect();
    if sent.iter().any(|&n| n > 0) {
        let keep: Vec<bool> = dest.iter().map(|&d| d == rank).collect();
        parts.retain(&keep);
    }
    // Kept, then the received ones in rank order; then those of lower ranks moved before the
    // kept ones (module doc).
    let kept = parts.len();
    let received: Vec<usize> = got.iter().map(|b| unpack_append(parts, b)).collect();
    let lower: usize = received[..rank].iter().sum();
    if lower > 0 {
        let order: Vec<usize> = (kept..kept + lower)
            .chain(0..kept)
            .chain(kept + lower..parts.len())
            .collect();
        parts.permute(&order);
    }
    parts.n_owned = parts.len();
    Migration { sent, received }
}

#[cfg(test)]
mod tests;
