//! Checks of the case's `[[evacuation_site]]` polygons before a run (the sites are evaluated by
//! `tsunamisph post` on the hazard grids, docs/post.md): a name, at least 3 finite [x, y]
//! vertices, a non-zero area, no self-intersection, and every vertex on the model's land grid.

use crate::case::Case;
use crate::model::ModelData;
use crate::validate::CaseError;

fn site_err(file: &str, k: usize, name: &str, message: String, fix: &str) -> CaseError {
    CaseError {
        file: file.into(),
        field: format!("evacuation_site[{k}] ({name}).polygon"),
        message,
        fix: Some(fix.into()),
    }
}

/// Twice the signed area of a ring.
fn area2(p: &[[f64; 2]]) -> f64 {
    (0..p.len())
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum()
}

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Do the closed segments ab and cd intersect (touching counts)?
fn segments_meet(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |p: [f64; 2], q: [f64; 2], r: [f64; 2], o: f64| {
        o == 0.0
            && r[0] >= p[0].min(q[0])
            && r[0] <= p[0].max(q[0])
            && r[1] >= p[1].min(q[1])
            && r[1] <= p[1].max(q[1])
    };
    on(c, d, a, d1) || on(c, d, b, d2) || on(a, b, c, d3) || on(a, b, d, d4)
}

/// First pair of non-adjacent edges that meet, if any (O(n^2), sites are small).
fn self_intersection(p: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = p.len();
    for i in 0..n {
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue; // adjacent through the closing vertex
            }
            if segments_meet(p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]) {
                return Some((i, j));
            }
        }
    }
    None
}

/// The plan box (x0, y0, x1, y1) sites must lie in: the land grid, else the model's particles.
fn land_box(model: &ModelData) -> Result<[f64; 4], CaseError> {
    if let Some((g, _)) = crate::hazard::load_land_grid(&model.dir.join("model"))? {
        let [ox, oy] = g.origin;
        let s = g.cell_size;
        return Ok([ox, oy, ox + g.nx as f64 * s, oy + g.ny as f64 * s]);
    }
    let (lo, hi) = model.bounds();
    Ok([lo.x, lo.y, hi.x, hi.y])
}

pub fn check_sites(c: &Case, file: &str, model: Option<&ModelData>) -> Result<(), CaseError> {
    if c.evacuation_site.is_empty() {
        return Ok(());
    }
    let Some(model) = model else {
        return Err(CaseError {
            file: file.into(),
            field: "evacuation_site".into(),
            message: "evacuation sites are evaluated on a prepared model's land grid, and the \
                      case has no [model]"
                .into(),
            fix: Some("add a [model] section or remove the [[evacuation_site]]s".into()),
        });
    };
    let bx = land_box(model)?;
    let mut names: Vec<&str> = Vec::new();
    for (k, s) in c.evacuation_site.iter().enumerate() {
        let name = s.name.as_str();
        if name.is_empty() || names.contains(&name) {
            return Err(CaseError {
                file: file.into(),
                field: format!("evacuation_site[{k}].name"),
                message: format!("the site name '{name}' is empty or used twice"),
                fix: Some("give every site its own name".into()),
            });
        }
        names.push(name);
        let fix_shape = "give polygon = [[x, y], ...] with at least 3 distinct vertices in model \
                         coordinates (m), in order around the outline";
        if s.polygon.len() < 3 {
            return Err(site_err(
                file,
                k,
                name,
                format!(
                    "has {} vertices, a polygon needs at least 3",
                    s.polygon.len()
                ),
                fix_shape,
            ));
        }
        let mut ring: Vec<[f64; 2]> = Vec::with_capacity(s.polygon.len());
        for (v, xy) in s.polygon.iter().enumerate() {
            if xy.len() != 2 || xy.iter().any(|x| !x.is_finite()) {
                return Err(site_err(
                    file,
                    k,
                    name,
                    format!("vertex {v} is {xy:?}, expected two finite numbers [x, y]"),
                    fix_shape,
                ));
            }
            ring.push([xy[0], xy[1]]);
        }
        if ring.first() == ring.last() {
            ring.pop(); // a closed ring: drop the repeated first vertex
        }
        if ring.len() < 3 || area2(&ring).abs() < 1e-12 {
            return Err(site_err(
                file,
                k,
                name,
                "has no area (its vertices are repeated or on one line)".into(),
                fix_shape,
            ));
        }
        if let Some((i, j)) = self_intersection(&ring) {
            return Err(site_err(
                file,
                k,
                name,
                format!("is not a valid polygon: edge {i} crosses edge {j}"),
                "give a simple, non-self-intersecting outline",
            ));
        }
        if let Some(v) = ring
            .iter()
            .position(|p| p[0] < bx[0] || p[0] > bx[2] || p[1] < bx[1] || p[1] > bx[3])
        {
            return Err(site_err(
                file,
                k,
                name,
                format!(
                    "vertex {v} {:?} is outside the model's land grid x {:.1}..{:.1}, \
                     y {:.1}..{:.1} (model coordinates, m)",
                    ring[v], bx[0], bx[2], bx[1], bx[3]
                ),
                "give the outline in model coordinates (easting/northing minus model.json \
                 origin)",
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bow_tie_is_self_intersecting_and_square_is_not() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert_eq!(self_intersection(&sq), None);
        let bow = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(self_intersection(&bow).is_some());
        assert!((area2(&sq) - 2.0).abs() < 1e-12);
    }
}
