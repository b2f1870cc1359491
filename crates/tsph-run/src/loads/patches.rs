//! Wall patches of the buildings (see the module comment of `loads`).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tsph_core::particles::{Kind, Particles};
use tsph_core::Vec3;

/// The patches of all buildings (module comment) and which surface particle belongs to which.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Patches {
    /// Patch side L (m).
    pub side: f64,
    /// Per patch: the building (index into the building lists of `BuildingLoads`).
    pub building: Vec<u32>,
    /// Per patch: member count n_P and centroid of the members' surface points (m).
    pub count: Vec<u32>,
    pub centre: Vec<[f64; 3]>,
    /// Members: particle ids in increasing order, and each one's patch.
    pub member_id: Vec<u64>,
    pub member_patch: Vec<u32>,
}

/// The patch side L = max(sqrt(A), 2 dx) (m) for a patch area A (m^2) and spacing dx (m).
pub fn patch_side(area: f64, dx: f64) -> f64 {
    area.sqrt().max(2.0 * dx)
}

/// A surface particle while the patches are built.
#[derive(Clone, Copy)]
struct Member {
    id: u64,
    point: Vec3,
}

/// One face: members, the building, its kind (0 wall, 1 roof, 2 underside), offset (spacings)
/// and normal (walls: the rounded azimuth's).
struct Face {
    building: u32,
    kind: u8,
    offset: i64,
    normal: Vec3,
    members: Vec<Member>,
}

impl Patches {
    /// The patches of the buildings: wall particle d belongs to building `building_of(body[d])`
    /// (None: not a building); `ground(building, x, y)` is the ground elevation under a surface
    /// point (NaN: unknown, nothing is cut). `two_d`: the case is 2D (x-z plane).
    pub fn build(
        parts: &Particles,
        building_of: impl Fn(i32) -> Option<u32>,
        dx: f64,
        two_d: bool,
        patch_area: f64,
        ground: impl Fn(u32, f64, f64) -> f64,
    ) -> Patches {
        let side = patch_side(patch_area, dx);
        // The measure of one member and the smallest patch: area in 3D, length in 2D.
        let (cell, full) = if two_d {
            (dx, side)
        } else {
            (dx * dx, side * side)
        };
        let mut faces = faces_of(parts, &building_of, dx, &ground);
        merge_small_faces(&mut faces, full / cell, (!two_d).then_some((side, dx)));
        let mut out = Patches {
            side,
            ..Patches::default()
        };
        let mut members: Vec<(u64, u32)> = Vec::new();
        for f in &faces {
            for bin in bins_of(f, dx, side, two_d, 0.5 * full / cell) {
                let q = out.building.len() as u32;
                let c = bin.iter().fold(Vec3::ZERO, |s, m| s + m.point) / bin.len() as f64;
                out.building.push(f.building);
                out.count.push(bin.len() as u32);
                out.centre.push(c.to_array());
                members.extend(bin.iter().map(|m| (m.id, q)));
            }
        }
        members.sort_unstable();
        out.member_id = members.iter().map(|m| m.0).collect();
        out.member_patch = members.iter().map(|m| m.1).collect();
        out
    }

    pub fn len(&self) -> usize {
        self.building.len()
    }

    pub fn is_empty(&self) -> bool {
        self.building.is_empty()
    }

    /// This step's patch pressures p_P (Pa): the mean over the members of their pressure, 0 for
    /// a member that is not `wet` (indexed like the particles). Only wall particles with
    /// `candidate(d)` (the buildings' walls) are looked up.
    pub fn pressures(
        &self,
        parts: &Particles,
        wet: &[bool],
        candidate: impl Fn(usize) -> bool + Sync,
    ) -> Vec<f64> {
        self.means(&self.member_pressures(parts, wet, candidate))
    }

    /// Per member (in member order), its pressure p_d if it is among the wall particles of
    /// `parts` and `wet` there, else -inf ("not wet here"). On several ranks each rank sees its
    /// own particles and halo copies (a copy's p is its owner's): the element-wise maximum over
    /// the ranks is then the pressure of every member wet on some rank, and -inf where none.
    pub fn member_pressures(
        &self,
        parts: &Particles,
        wet: &[bool],
        candidate: impl Fn(usize) -> bool + Sync,
    ) -> Vec<f64> {
        let found: Vec<(usize, f64)> = (0..parts.len())
            .into_par_iter()
            .filter(|&d| parts.kind[d] == Kind::Wall && candidate(d) && wet[d])
            .filter_map(|d| {
                let k = self.member_id.binary_search(&parts.id[d]).ok()?;
                Some((k, parts.p[d]))
            })
            .collect();
        let mut value = vec![f64::NEG_INFINITY; self.member_id.len()];
        for (k, p) in found {
            value[k] = p;
        }
        value
    }

    /// The patch pressures p_P from the members' values of [`Self::member_pressures`] (-inf,
    /// not wet, counts 0).
    pub fn means(&self, value: &[f64]) -> Vec<f64> {
        // Sums in member (id) order: the same for any particle order, thread and rank count.
        let mut sum = vec![0.0; self.len()];
        for (k, &p) in value.iter().enumerate() {
            if p > f64::NEG_INFINITY {
                sum[self.member_patch[k] as usize] += p;
            }
        }
        sum.iter()
            .zip(&self.count)
            .map(|(s, &n)| s / n as f64)
            .collect()
    }
}

/// The surface particles of the buildings grouped into faces (module comment), in a fixed order.
fn faces_of(
    parts: &Particles,
    building_of: &impl Fn(i32) -> Option<u32>,
    dx: f64,
    ground: &impl Fn(u32, f64, f64) -> f64,
) -> Vec<Face> {
    // (building, kind, azimuth, offset, id, point, normal) of every surface particle.
    let mut rows: Vec<(u32, u8, i64, i64, u64, Vec3, Vec3)> = Vec::new();
    for d in 0..parts.len() {
        if parts.kind[d] != Kind::Wall {
            continue;
        }
        let Some(b) = building_of(parts.body[d]) else {
            continue;
        };
        let (x, w, n) = (parts.pos[d], parts.wall_point[d], parts.normal[d]);
        if (x - w).length() >= dx || w.z <= ground(b, w.x, w.y) {
            continue;
        }
        let (kind, azimuth, offset) = if n.z >= 0.5 {
            (1, 0, (w.z / dx).round() as i64)
        } else if n.z <= -0.5 {
            (2, 0, (w.z / dx).round() as i64)
        } else {
            let az = (n.y.atan2(n.x).to_degrees().round() as i64).rem_euclid(360);
            (0, az, (w.dot(n) / dx).round() as i64)
        };
        rows.push((b, kind, azimuth, offset, parts.id[d], w, n));
    }
    rows.sort_unstable_by_key(|r| (r.0, r.1, r.2, r.3, r.4));
    let mut faces: Vec<Face> = Vec::new();
    for run in rows.chunk_by(|a, b| (a.0, a.1, a.2, a.3) == (b.0, b.1, b.2, b.3)) {
        let (b, kind, azimuth, offset) = (run[0].0, run[0].1, run[0].2, run[0].3);
        let normal = match kind {
            1 => Vec3::Z,
            2 => -Vec3::Z,
            _ => {
                let a = (azimuth as f64).to_radians();
                Vec3::new(a.cos(), a.sin(), 0.0)
            }
        };
        faces.push(Face {
            building: b,
            kind,
            offset,
            normal,
            members: run
                .iter()
                .map(|r| Member {
                    id: r.4,
                    point: r.5,
                })
                .collect(),
        });
    }
    faces
}

/// Small faces join the face of the same building and kind whose normal is closest (ties: the
/// nearest offset, then the first): faces of fewer than `min_members` members, and with
/// `narrow = Some((L, dx))` walls narrower than L along the face.
fn merge_small_faces(faces: &mut Vec<Face>, min_members: f64, narrow: Option<(f64, f64)>) {
    let width = |f: &Face| {
        let (lo, hi) = f
            .members
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), m| {
                let u = uv(f, m.point).0;
                (a.min(u), b.max(u))
            });
        hi - lo
    };
    let big: Vec<bool> = faces
        .iter()
        .map(|f| {
            f.members.len() as f64 >= min_members
                && narrow
                    .is_none_or(|(side, dx)| f.kind != 0 || width(f) + dx >= side * (1.0 - 1e-9))
        })
        .collect();
    let mut moved: Vec<(usize, usize)> = Vec::new();
    for (s, f) in faces.iter().enumerate() {
        if big[s] {
            continue;
        }
        let target = faces
            .iter()
            .enumerate()
            .filter(|&(i, g)| big[i] && g.building == f.building && g.kind == f.kind)
            .min_by(|(i, a), (j, b)| {
                let key = |g: &Face| (-g.normal.dot(f.normal), (g.offset - f.offset).abs());
                let (ka, kb) = (key(a), key(b));
                ka.0.total_cmp(&kb.0).then(ka.1.cmp(&kb.1)).then(i.cmp(j))
            })
            .map(|(i, _)| i);
        if let Some(t) = target {
            moved.push((s, t));
        }
    }
    for &(s, t) in &moved {
        let m = std::mem::take(&mut faces[s].members);
        faces[t].members.extend(m);
    }
    faces.retain(|f| !f.members.is_empty());
}

/// The surface coordinates (u, v) of a point of face `f`: walls (horizontal along the face, z),
/// roofs and undersides (x, y).
fn uv(f: &Face, p: Vec3) -> (f64, f64) {
    if f.kind == 0 {
        let t = Vec3::new(-f.normal.y, f.normal.x, 0.0);
        (p.dot(t), p.z)
    } else {
        (p.x, p.y)
    }
}

/// The members of face `f` cut into bins (module comment), bins of fewer than `min_members`
/// members merged into the nearest bin of the face; in a fixed order.
fn bins_of(f: &Face, dx: f64, side: f64, two_d: bool, min_members: f64) -> Vec<Vec<Member>> {
    let coords: Vec<(f64, f64)> = f.members.iter().map(|m| uv(f, m.point)).collect();
    // One axis of the 2D plane has no extent: walls (u along y) and roofs (v along y).
    let flat_u = two_d && f.kind == 0;
    let flat_v = two_d && f.kind != 0;
    let axis = |vals: &mut dyn Iterator<Item = f64>, flat: bool| -> (f64, usize, f64) {
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        let span = hi - lo + dx;
        let n = if flat {
            1
        } else {
            // (a span of exactly k L is k bins despite rounding)
            ((span / side + 1e-9).floor() as usize).max(1)
        };
        (lo - 0.5 * dx, n, span / n as f64)
    };
    let (u0, nu, wu) = axis(&mut coords.iter().map(|c| c.0), flat_u);
    let (v0, nv, wv) = axis(&mut coords.iter().map(|c| c.1), flat_v);
    let index =
        |x: f64, x0: f64, w: f64, n: usize| (((x - x0) / w).floor().max(0.0) as usize).min(n - 1);
    let mut bins: Vec<Vec<Member>> = vec![Vec::new(); nu * nv];
    for (m, &(u, v)) in f.members.iter().zip(&coords) {
        bins[index(v, v0, wv, nv) * nu + index(u, u0, wu, nu)].push(*m);
    }
    bins.retain(|b| !b.is_empty());
    let centre = |b: &[Member]| b.iter().fold(Vec3::ZERO, |s, m| s + m.point) / b.len() as f64;
    loop {
        if bins.len() < 2 {
            break;
        }
        // The smallest bin below the limit (first of equals) joins the nearest other bin.
        let Some(s) = (0..bins.len())
            .filter(|&i| (bins[i].len() as f64) < min_members)
            .min_by_key(|&i| (bins[i].len(), i))
        else {
            break;
        };
        let cs = centre(&bins[s]);
        let t = (0..bins.len())
            .filter(|&i| i != s)
            .min_by(|&i, &j| {
                let (di, dj) = (
                    (centre(&bins[i]) - cs).length_squared(),
                    (centre(&bins[j]) - cs).length_squared(),
                );
                di.total_cmp(&dj).then(i.cmp(&j))
            })
            .expect("two bins at least");
        let m = std::mem::take(&mut bins[s]);
        bins[t].extend(m);
        bins.remove(s);
    }
    bins
}
