//! A paddle's displacement X(t) as a table: times t_i, displacements X_i and slopes V_i, with
//! the cubic Hermite interpolant between rows (X and dX/dt continuous; Fritsch & Carlson 1980,
//! SIAM J. Numer. Anal. 17, the interpolant without their monotonicity limiter). Before the first
//! row X_0 holds, after the last row X_n (the paddle stops).
//!
//! A displacement file gives t and X; its slopes are the central differences
//! V_i = (X_{i+1} - X_{i-1}) / (t_{i+1} - t_{i-1}) (one-sided at the ends), the Catmull-Rom
//! choice: exact for a straight line, so a file of a constant speed gives that speed throughout.
//! The generated solitary-wave signal (goring.rs) gives the slopes of its equation.

use std::path::Path;
use tsph_core::moving_walls::Displacement;

/// X(t) of a paddle (m, into the tank).
#[derive(Clone, Debug, PartialEq)]
pub struct PaddlePath {
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    /// dX/dt at each row (m/s).
    pub v: Vec<f64>,
}

impl PaddlePath {
    /// The table of rows (t_i, X_i) with central-difference slopes (at least 2 rows, t strictly
    /// increasing: checked before, check.rs).
    pub fn from_samples(t: Vec<f64>, x: Vec<f64>) -> PaddlePath {
        let n = t.len();
        let v = (0..n)
            .map(|i| {
                let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
                (x[b] - x[a]) / (t[b] - t[a])
            })
            .collect();
        PaddlePath { t, x, v }
    }

    /// X at time `time` (m).
    pub fn displacement(&self, time: f64) -> f64 {
        let n = self.t.len();
        if time <= self.t[0] {
            return self.x[0];
        }
        if time >= self.t[n - 1] {
            return self.x[n - 1];
        }
        let k = self.t.partition_point(|&s| s <= time).clamp(1, n - 1);
        let (t0, t1) = (self.t[k - 1], self.t[k]);
        let h = t1 - t0;
        let s = (time - t0) / h;
        // Hermite basis on [0, 1].
        let h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s);
        let h10 = s * (1.0 - s) * (1.0 - s);
        let h01 = s * s * (3.0 - 2.0 * s);
        let h11 = s * s * (s - 1.0);
        h00 * self.x[k - 1] + h10 * h * self.v[k - 1] + h01 * self.x[k] + h11 * h * self.v[k]
    }

    /// The largest and smallest X of the table (m): the extremes of the Hermite pieces lie
    /// within a few percent of the rows' for smooth data; the checks use the rows and the
    /// interpolant sampled between them.
    pub fn range(&self) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for k in 0..self.t.len() {
            for s in [0.0, 0.25, 0.5, 0.75] {
                let t = match self.t.get(k + 1) {
                    Some(t1) => self.t[k] + s * (t1 - self.t[k]),
                    None => self.t[k],
                };
                let x = self.displacement(t);
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
        (lo, hi)
    }
}

impl Displacement for PaddlePath {
    fn at(&self, t: f64) -> f64 {
        self.displacement(t)
    }
}

/// (time, displacement) of a displacement CSV: a header naming `time` and `displacement`
/// (other columns ignored), `#` lines and blank lines skipped. Errors are (message, fix).
pub fn read_csv(path: &Path) -> Result<(Vec<f64>, Vec<f64>), (String, String)> {
    let shown = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| {
        (
            format!("cannot read {shown}: {e}"),
            "check the path (a relative path is relative to the case file)".to_string(),
        )
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let header_fix = "write a header `time,displacement` and one row per time (s, m)";
    let Some((_, header)) = lines.next() else {
        return Err((format!("{shown} is empty"), header_fix.into()));
    };
    let cols: Vec<String> = header.split(',').map(|c| c.trim().to_lowercase()).collect();
    let col = |name: &str| cols.iter().position(|c| c == name);
    let (Some(ct), Some(cx)) = (col("time"), col("displacement")) else {
        return Err((
            format!("{shown} needs the columns time, displacement; its header is `{header}`"),
            header_fix.into(),
        ));
    };
    let (mut t, mut x) = (Vec::new(), Vec::new());
    for (ln, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        for (k, name, out) in [(ct, "time", &mut t), (cx, "displacement", &mut x)] {
            let v = f
                .get(k)
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| v.is_finite());
            let Some(v) = v else {
                return Err((
                    format!(
                        "{shown} line {}: `{}` is not a finite number for {name}",
                        ln + 1,
                        f.get(k).unwrap_or(&"")
                    ),
                    "every row needs finite numbers for time and displacement".into(),
                ));
            };
            out.push(v);
        }
    }
    Ok((t, x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_line_is_kept_exactly_and_the_ends_hold() {
        let t = vec![0.0, 0.1, 0.3, 0.6];
        let x: Vec<f64> = t.iter().map(|t| 0.2 * t).collect();
        let p = PaddlePath::from_samples(t, x);
        for k in 0..=60 {
            let s = 0.01 * k as f64;
            assert!((p.displacement(s) - 0.2 * s).abs() < 1e-15, "{s}");
        }
        assert!(p.v.iter().all(|v| (v - 0.2).abs() < 1e-14));
        assert_eq!(p.displacement(-1.0), 0.0);
        assert!((p.displacement(5.0) - 0.12).abs() < 1e-15);
        assert_eq!(p.range(), (0.0, 0.2 * 0.6));
    }

    #[test]
    fn a_smooth_series_is_interpolated_to_fourth_order_with_exact_slopes() {
        // X = sin t with its exact slopes: error ~ h^4 / 384 max |X''''|.
        let t: Vec<f64> = (0..=20).map(|k| 0.1 * k as f64).collect();
        let p = PaddlePath {
            x: t.iter().map(|t| t.sin()).collect(),
            v: t.iter().map(|t| t.cos()).collect(),
            t,
        };
        let worst = (0..=200)
            .map(|k| 0.01 * k as f64)
            .map(|s| (p.displacement(s) - s.sin()).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 0.1f64.powi(4) / 384.0 && worst > 0.0, "{worst}");
    }
}
