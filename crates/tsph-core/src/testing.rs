//! Test helpers shared by the modules' tests: the box tanks of the halo tests and an
//! in-process communicator of N ranks (threads), so that collectives run as on N MPI ranks.

use crate::comm::Comm;
use crate::dim::Dim;
use crate::kernel::{Kernel, KernelKind};
use crate::neighbours::CellGrid;
use crate::particles::Particles;
use crate::partition::{cell_weights, Partition};
use crate::Vec3;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Duration;

/// A box tank: water nx x ny x nz (2D: nx x nz in the x-z plane, ny unused) on a lattice of
/// spacing dx, slightly jittered, in [0, nx dx] x [0, ny dx] x [0, inf), and `layers` layers
/// of wall particles below the floor and outside the side walls up to z = ntop dx. Wall
/// points are the nearest points of the box surface (the clamp into the box), the way the
/// tank of boundary.rs's tests sets them.
pub fn tank(dim: Dim, n: [i32; 3], ntop: i32, layers: i32, dx: f64) -> Particles {
    let rho0 = 1000.0;
    let mass = rho0 * dim.cell_volume(dx);
    let [nx, ny, nz] = n;
    let ys: Vec<i32> = match dim {
        Dim::Two => vec![0],
        Dim::Three => (-layers..ny + layers).collect(),
    };
    let mut p = Particles::default();
    let mut s: u64 = 0x853c49e6748fea9b;
    let mut jitter = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2 * dx
    };
    let (lx, ly) = (nx as f64 * dx, ny as f64 * dx);
    for k in -layers..ntop {
        for &j in &ys {
            for i in -layers..nx + layers {
                let y = if dim == Dim::Two {
                    0.0
                } else {
                    (j as f64 + 0.5) * dx
                };
                let x = Vec3::new((i as f64 + 0.5) * dx, y, (k as f64 + 0.5) * dx);
                let inside_x = (0..nx).contains(&i);
                let inside_y = dim == Dim::Two || (0..ny).contains(&j);
                if inside_x && inside_y && (0..nz).contains(&k) {
                    let mut jit = Vec3::new(jitter(), jitter(), jitter());
                    if dim == Dim::Two {
                        jit.y = 0.0;
                    }
                    p.push_fluid(x + jit, Vec3::ZERO, rho0, mass);
                } else if k < 0 || !inside_x || !inside_y {
                    let w = Vec3::new(
                        x.x.clamp(0.0, lx),
                        if dim == Dim::Two {
                            0.0
                        } else {
                            x.y.clamp(0.0, ly)
                        },
                        x.z.max(0.0),
                    );
                    p.push_wall(x, w, (w - x).normalize(), 0, rho0, mass);
                }
            }
        }
    }
    p
}

/// The 2D and the 3D tank with the support of a cubic spline of h = 1.3 dx, in Morton order.
pub fn cases() -> Vec<(&'static str, Particles, CellGrid, f64)> {
    let dx = 0.05;
    let mut out = Vec::new();
    for (name, dim, n, ntop) in [
        ("2D", Dim::Two, [80, 1, 10], 14),
        ("3D", Dim::Three, [12, 8, 6], 8),
    ] {
        let support = Kernel::new(KernelKind::CubicSpline, 1.3 * dx, dim).support();
        let mut p = tank(dim, n, ntop, 3, dx);
        let perm = CellGrid::sort_order(&p.pos, support, dim);
        p.permute(&perm);
        let grid = CellGrid::build(&p.pos, support, dim);
        out.push((name, p, grid, support));
    }
    out
}

/// The partition of the tank's cells among `n_ranks` (one unit per fluid and wall particle).
pub fn partition(p: &Particles, grid: &CellGrid, n_ranks: usize) -> Partition {
    let w = cell_weights(grid, &p.kind, &vec![true; p.len()]);
    Partition::balanced(grid.keys(), &w, n_ranks).unwrap()
}

/// What the ranks have posted for the collective in progress.
struct State {
    /// Ranks arrived at the current barrier, and the barrier's generation.
    arrived: usize,
    generation: u64,
    u64s: Vec<Vec<Vec<u64>>>,
    f64s: Vec<Vec<Vec<f64>>>,
}

struct Shared {
    n: usize,
    state: Mutex<State>,
    cv: Condvar,
}

/// One rank of an in-process job of `size` ranks, each on its own thread ([`run_ranks`]). Each
/// collective posts this rank's data, waits for all ranks, reads, and waits again (so the
/// slots can be reused). A rank that waits more than a minute panics (another rank failed),
/// so a broken test fails instead of hanging.
pub struct ThreadComm {
    rank: usize,
    shared: Arc<Shared>,
}

impl ThreadComm {
    fn lock(&self) -> MutexGuard<'_, State> {
        self.shared.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Run `f` on `n` ranks, each on a thread with its [`ThreadComm`]; the results in rank order.
pub fn run_ranks<R: Send>(n: usize, f: impl Fn(&ThreadComm) -> R + Sync) -> Vec<R> {
    let shared = Arc::new(Shared {
        n,
        state: Mutex::new(State {
            arrived: 0,
            generation: 0,
            u64s: vec![Vec::new(); n],
            f64s: vec![Vec::new(); n],
        }),
        cv: Condvar::new(),
    });
    std::thread::scope(|sc| {
        let handles: Vec<_> = (0..n)
            .map(|rank| {
                let comm = ThreadComm {
                    rank,
                    shared: shared.clone(),
                };
                let f = &f;
                sc.spawn(move || f(&comm))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a rank panicked"))
            .collect()
    })
}

impl Comm for ThreadComm {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.shared.n
    }
    fn barrier(&self) {
        let mut st = self.lock();
        let gen = st.generation;
        st.arrived += 1;
        if st.arrived == self.shared.n {
            st.arrived = 0;
            st.generation += 1;
            self.shared.cv.notify_all();
            return;
        }
        while st.generation == gen {
            let (g, t) = self
                .shared
                .cv
                .wait_timeout(st, Duration::from_secs(60))
                .unwrap_or_else(|e| e.into_inner());
            st = g;
            assert!(
                !(t.timed_out() && st.generation == gen),
                "rank {}: a collective waited a minute (another rank failed?)",
                self.rank
            );
        }
    }
    fn all_gather_u64(&self, x: u64) -> Vec<u64> {
        self.lock().u64s[self.rank] = vec![vec![x]];
        self.barrier();
        let out = (0..self.shared.n)
            .map(|s| self.lock().u64s[s][0][0])
            .collect();
        self.barrier();
        out
    }
    fn all_gather_f64(&self, local: &[f64], counts: &[usize]) -> Vec<f64> {
        assert_eq!(counts[self.rank], local.len(), "rank {}: counts", self.rank);
        self.lock().f64s[self.rank] = vec![local.to_vec()];
        self.barrier();
        let out: Vec<f64> = {
            let st = self.lock();
            (0..self.shared.n)
                .flat_map(|s| st.f64s[s][0].clone())
                .collect()
        };
        self.barrier();
        assert_eq!(
            out.len(),
            counts.iter().sum::<usize>(),
            "counts of another rank"
        );
        out
    }
    fn all_to_all_u64(&self, send: &[Vec<u64>]) -> Vec<Vec<u64>> {
        assert_eq!(send.len(), self.shared.n, "a message per rank");
        self.lock().u64s[self.rank] = send.to_vec();
        self.barrier();
        let out = {
            let st = self.lock();
            (0..self.shared.n)
                .map(|s| st.u64s[s][self.rank].clone())
                .collect()
        };
        self.barrier();
        out
    }
    fn all_to_all_f64(&self, send: &[Vec<f64>]) -> Vec<Vec<f64>> {
        assert_eq!(send.len(), self.shared.n, "a message per rank");
        self.lock().f64s[self.rank] = send.to_vec();
        self.barrier();
        let out = {
            let st = self.lock();
            (0..self.shared.n)
                .map(|s| st.f64s[s][self.rank].clone())
                .collect()
        };
        self.barrier();
        out
    }
    fn abort(&self, code: i32, message: &str) -> ! {
        panic!("rank {}: abort({code}): {message}", self.rank)
    }
}

#[test]
fn thread_comm_collectives() {
    let out = run_ranks(3, |c| {
        let send: Vec<Vec<u64>> = (0..3)
            .map(|to| vec![10 * c.rank() as u64 + to; to as usize])
            .collect();
        let got = c.all_to_all_u64(&send);
        let g = c.all_gather_u64(c.rank() as u64 + 1);
        let f = c.all_gather_f64(&vec![c.rank() as f64; c.rank()], &[0, 1, 2]);
        (got, g, f, c.sum_u64(2), c.max(c.rank() as f64))
    });
    for (r, (got, g, f, s, m)) in out.into_iter().enumerate() {
        let want: Vec<Vec<u64>> = (0..3).map(|from| vec![10 * from + r as u64; r]).collect();
        assert_eq!(got, want);
        assert_eq!(g, vec![1, 2, 3]);
        assert_eq!(f, vec![1.0, 2.0, 2.0]);
        assert_eq!((s, m), (6, 2.0));
    }
}
