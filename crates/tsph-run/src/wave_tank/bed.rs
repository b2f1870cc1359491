//! The bed profile z_b(x) as geometry: heights, nearest points, the wall particles under it
//! and the water sites above it.
//!
//! The profile cuts the lattice: a site at or below z_b(x) closer than the wall thickness
//! L = layers dx to the profile is a wall particle (the convention of a prepared model's
//! terrain, python/tsunamisph/model/terrain_fill.py), every site above it may hold water. Water
//! and walls are thus one spacing apart or more (one lattice), and the mean gap across the bed
//! is one spacing as at a box wall. A clearance of half a spacing between the water and the
//! profile (the rule of a prepared model's water, clearance = 0.5) leaves a mean gap of 1.5
//! spacings on a slope, and still water did not stay still over it: on the 1:19.85 beach of
//! cases/solitary_runup_2d.toml (dx = d / 10, 1 s) u_max peaked at 0.74 m/s with it (median
//! over the steps 0.32), at 0.72 (0.21) with a clearance of 0.25 dx and at 0.074 (0.022) with
//! the cut; kinetic energy at 1 s 0.67, 0.23 and 0.0007 J/m; the motion was in the thin water
//! near the shore.
//!
//! Wall particles (as the box walls of build.rs): its surface point
//! x_w is the nearest point of the profile and its outward normal n = (x_w - x) / |x_w - x|,
//! the gradient of the distance to the bed (what the virtual-marker mirror x_v = 2 x_w - x
//! assumes). Below a segment that is the segment's normal; below a slope break the nearest
//! point is the vertex for the sites in the fan between the two segment normals (a concave
//! break seen from the water, e.g. a beach toe), so their normals turn continuously from one
//! segment's normal to the other's; under a convex break (a crest) each site takes the nearer
//! segment. A site on the profile itself takes the mean normal of the segments through it.

use tsph_core::Vec3;

/// A profile cut to the tank's x range [x_lo, x_hi]: vertices (x, z) with x strictly
/// increasing.
#[derive(Clone, Debug)]
pub struct Profile {
    pts: Vec<(f64, f64)>,
}

/// The nearest point of the profile to a point.
#[derive(Clone, Copy, Debug)]
pub struct Nearest {
    /// The point on the profile (x, z).
    pub x: f64,
    pub z: f64,
    /// Distance to it (m).
    pub dist: f64,
}

/// A wall particle of the bed: lattice site, surface point, outward unit normal.
#[derive(Clone, Copy, Debug)]
pub struct WallSite {
    pub pos: Vec3,
    pub point: Vec3,
    pub normal: Vec3,
}

impl Profile {
    /// The profile of checked `points` ([[x, z], ...], x increasing, spanning [x_lo, x_hi])
    /// cut to [x_lo, x_hi].
    pub fn new(points: &[Vec<f64>], x_lo: f64, x_hi: f64) -> Profile {
        let raw: Vec<(f64, f64)> = points.iter().map(|p| (p[0], p[1])).collect();
        let at = |x: f64| interpolate(&raw, x);
        let mut pts = vec![(x_lo, at(x_lo))];
        pts.extend(raw.iter().copied().filter(|p| p.0 > x_lo && p.0 < x_hi));
        pts.push((x_hi, at(x_hi)));
        Profile { pts }
    }

    /// Bed height z_b(x) (m), held constant beyond the ends.
    pub fn height(&self, x: f64) -> f64 {
        interpolate(&self.pts, x)
    }

    /// The vertex x within [x0, x1] (m).
    pub fn vertices_between(&self, x0: f64, x1: f64) -> impl Iterator<Item = f64> + '_ {
        self.pts
            .iter()
            .map(|p| p.0)
            .filter(move |&x| x >= x0 && x <= x1)
    }

    /// Lowest and highest vertex z (m).
    pub fn z_range(&self) -> (f64, f64) {
        self.pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            })
    }

    /// Segments k (from vertex k to k + 1) whose x range meets [x - r, x + r]: the only ones
    /// that can hold a point within r of (x, z).
    fn segments_near(&self, x: f64, r: f64) -> std::ops::Range<usize> {
        let n = self.pts.len() - 1;
        // First segment whose end is at or beyond x - r; last whose start is at or before x + r.
        let a = self.pts[1..].partition_point(|p| p.0 < x - r);
        let b = self.pts[..n].partition_point(|p| p.0 <= x + r);
        a.min(n)..b.max(a.min(n))
    }

    /// Unit normal of segment k, pointing up (into the water).
    fn segment_normal(&self, k: usize) -> (f64, f64) {
        let (a, b) = (self.pts[k], self.pts[k + 1]);
        let (tx, tz) = (b.0 - a.0, b.1 - a.1);
        let len = tx.hypot(tz);
        (-tz / len, tx / len)
    }

    /// Distance from (x, z) to segment k and the nearest point on it.
    fn to_segment(&self, k: usize, x: f64, z: f64) -> Nearest {
        let (a, b) = (self.pts[k], self.pts[k + 1]);
        let (tx, tz) = (b.0 - a.0, b.1 - a.1);
        let s = (((x - a.0) * tx + (z - a.1) * tz) / (tx * tx + tz * tz)).clamp(0.0, 1.0);
        let (qx, qz) = (a.0 + s * tx, a.1 + s * tz);
        Nearest {
            x: qx,
            z: qz,
            dist: (x - qx).hypot(z - qz),
        }
    }

    /// The nearest profile point to (x, z) if it is within `r` (m).
    pub fn nearest_within(&self, x: f64, z: f64, r: f64) -> Option<Nearest> {
        self.segments_near(x, r)
            .map(|k| self.to_segment(k, x, z))
            .filter(|q| q.dist <= r)
            .min_by(|p, q| p.dist.total_cmp(&q.dist))
    }

    /// Outward unit normal (x, z) at a site at distance `dist` from the profile whose nearest
    /// point is `q`: the direction to q, or on the profile (dist below `tiny`) the mean normal
    /// of the segments through the site.
    fn normal_at(&self, x: f64, z: f64, q: &Nearest, tiny: f64) -> (f64, f64) {
        if q.dist > tiny {
            return ((q.x - x) / q.dist, (q.z - z) / q.dist);
        }
        let (mut nx, mut nz) = (0.0, 0.0);
        for k in self.segments_near(x, tiny) {
            if self.to_segment(k, x, z).dist <= tiny {
                let (a, b) = self.segment_normal(k);
                nx += a;
                nz += b;
            }
        }
        let len = nx.hypot(nz);
        (nx / len, nz / len)
    }

    /// The bed's wall particles among the lattice `sites`: those at or below z_b(x) (with a
    /// tolerance of 1e-9 dx) closer than `thickness` (m) to the profile.
    pub fn wall_sites(&self, sites: &[Vec3], thickness: f64, dx: f64) -> Vec<WallSite> {
        let tol = 1e-9 * dx;
        sites
            .iter()
            .filter(|p| p.z <= self.height(p.x) + tol)
            .filter_map(|p| {
                let q = self.nearest_within(p.x, p.z, thickness)?;
                (q.dist < thickness).then(|| {
                    let (nx, nz) = self.normal_at(p.x, p.z, &q, 1e-6 * dx);
                    WallSite {
                        pos: *p,
                        point: Vec3::new(q.x, p.y, q.z),
                        normal: Vec3::new(nx, 0.0, nz),
                    }
                })
            })
            .collect()
    }

    /// True when the lattice site `p` is above the bed: not a wall site ([`Self::wall_sites`],
    /// the same tolerance of 1e-9 dx), so it may hold water.
    pub fn is_water(&self, p: Vec3, dx: f64) -> bool {
        p.z > self.height(p.x) + 1e-9 * dx
    }
}

/// Linear interpolation of the vertices `pts` at x, constant beyond the ends.
fn interpolate(pts: &[(f64, f64)], x: f64) -> f64 {
    let k = pts.partition_point(|p| p.0 <= x);
    if k == 0 {
        return pts[0].1;
    }
    if k == pts.len() {
        return pts[k - 1].1;
    }
    let (a, b) = (pts[k - 1], pts[k]);
    a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn beach() -> Profile {
        // Flat at z = 0 up to x = 1, then a 1:2 slope to x = 3, then flat again (a crest).
        let pts = [
            vec![-1.0, 0.0],
            vec![1.0, 0.0],
            vec![3.0, 1.0],
            vec![5.0, 1.0],
        ];
        Profile::new(&pts, 0.0, 4.0)
    }

    #[test]
    fn heights_are_linear_between_vertices_and_cut_at_the_tank() {
        let b = beach();
        assert_eq!(b.height(0.5), 0.0);
        assert!((b.height(2.0) - 0.5).abs() < 1e-12);
        assert_eq!(b.height(3.5), 1.0);
        assert_eq!(b.pts.first().unwrap().0, 0.0);
        assert_eq!(b.pts.last().unwrap().0, 4.0);
        assert_eq!(b.z_range(), (0.0, 1.0));
    }

    #[test]
    fn normals_point_out_of_the_slope_and_fan_at_the_toe() {
        let b = beach();
        let dx = 0.1;
        let slope = (-1.0 / 5f64.sqrt(), 2.0 / 5f64.sqrt());
        // Under the middle of the slope: the slope's normal, surface point on the slope.
        let sites = [
            Vec3::new(2.0, 0.0, 0.3),
            // Under the toe, in the fan: the direction to the vertex (1, 0).
            Vec3::new(1.05, 0.0, -0.1),
            // Under the flat part: straight up.
            Vec3::new(0.5, 0.0, -0.05),
            // On the profile: the mean of the flat and slope normals.
            Vec3::new(1.0, 0.0, 0.0),
            // Above the bed: not a wall.
            Vec3::new(2.0, 0.0, 0.6),
            // Too deep.
            Vec3::new(0.5, 0.0, -0.5),
        ];
        let w = b.wall_sites(&sites, 0.3, dx);
        assert_eq!(w.len(), 4, "{w:?}");
        let n = w[0].normal;
        assert!((n.x - slope.0).abs() < 1e-12 && (n.z - slope.1).abs() < 1e-12);
        assert!((b.height(w[0].point.x) - w[0].point.z).abs() < 1e-12);
        let n = w[1].normal;
        let d = Vec3::new(-0.05, 0.0, 0.1).normalize();
        assert!((n - d).length() < 1e-12, "{n:?}");
        assert_eq!(w[1].point, Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(w[2].normal, Vec3::Z);
        let mean = Vec3::new(slope.0, 0.0, 1.0 + slope.1).normalize();
        assert!((w[3].normal - mean).length() < 1e-12, "{:?}", w[3].normal);
        for s in &w {
            assert!((s.normal.length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn walls_and_water_split_the_lattice_at_the_profile() {
        let b = beach();
        let dx = 0.1;
        // A column of sites under and over the slope, one exactly on the profile (x = 2.2,
        // z_b = 0.6): each site is a wall (within the thickness), water, or deeper than the
        // walls; never two of these.
        let sites: Vec<Vec3> = (0..12)
            .map(|k| Vec3::new(2.2, 0.0, 0.1 * k as f64))
            .collect();
        let walls = b.wall_sites(&sites, 0.3, dx);
        for p in &sites {
            let wall = walls.iter().any(|w| w.pos == *p);
            assert!(!(wall && b.is_water(*p, dx)), "{p:?} both");
            let below = p.z <= 0.6 + 1e-9;
            assert_eq!(b.is_water(*p, dx), !below, "{p:?}");
            // 0.3 perpendicular is 0.3 sqrt(5) / 2 = 0.335 vertically.
            assert_eq!(wall, below && p.z > 0.6 - 0.335, "{p:?}");
        }
        assert_eq!(walls.len(), 4, "{walls:?}");
    }
}
