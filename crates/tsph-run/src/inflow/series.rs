//! The time series of an inlet: the water level eta(t) and the normal velocity u(t), from a
//! hydrograph file or constants, u given or derived from eta by the linear long-wave relation
//! (docs/boundaries.md, "Case file" and "Incident wave from eta alone").
//!
//! Long-wave inlets (`velocity = "long_wave"`): a progressive long wave of elevation
//! eta' = eta - level above still water of depth h carries the discharge h u = c eta' with the
//! long-wave speed c = sqrt(g h) (mass conservation across the moving front; the shallow-water
//! limit of linear wave theory, Dean & Dalrymple 1991, Water Wave Mechanics for Engineers and
//! Scientists), so
//!
//!   u(t) = (eta(t) - level) sqrt(g / h),   h = level - floor,
//!
//! level the still-water level (`[still_water] level`), floor the inlet's floor (its `min` z,
//! else the tank bottom). u is linear in eta, so deriving it per row and interpolating u
//! linearly is the same as deriving it from the interpolated eta.
//!
//! Hydrographs are linearly interpolated in time. Outside the table the end values hold
//! ([`Series::at`]); the checks refuse a table that does not cover [0, end_time] unless the
//! inlet is a long-wave inlet, whose last eta (and so its last u) holds after the table's end;
//! an absorbing long-wave inlet takes the incident elevation as 0 after it ([`Series::end`],
//! crate::inflow::absorb).

use crate::case::{HydrographFormat, Inlet};
use std::path::Path;

/// A hydrograph interval longer than this many times the median interval is a gap.
pub const MAX_GAP_FACTOR: f64 = 10.0;

/// eta(t) and u(t) of an inlet.
#[derive(Clone, Debug, PartialEq)]
pub enum Series {
    Constant {
        eta: f64,
        u: f64,
    },
    Table {
        t: Vec<f64>,
        eta: Vec<f64>,
        u: Vec<f64>,
    },
}

impl Series {
    /// (eta (m), u (m/s)) at time t: linear interpolation, the end values outside the table.
    pub fn at(&self, time: f64) -> (f64, f64) {
        match self {
            Series::Constant { eta, u } => (*eta, *u),
            Series::Table { t, eta, u } => {
                let n = t.len();
                if time <= t[0] {
                    return (eta[0], u[0]);
                }
                if time >= t[n - 1] {
                    return (eta[n - 1], u[n - 1]);
                }
                let k = t.partition_point(|&x| x <= time).clamp(1, n - 1);
                let w = (time - t[k - 1]) / (t[k] - t[k - 1]);
                (
                    eta[k - 1] + w * (eta[k] - eta[k - 1]),
                    u[k - 1] + w * (u[k] - u[k - 1]),
                )
            }
        }
    }

    /// The last time of the table (s); infinite for constants.
    pub fn end(&self) -> f64 {
        match self {
            Series::Constant { .. } => f64::INFINITY,
            Series::Table { t, .. } => t[t.len() - 1],
        }
    }
}

/// The long-wave rule of an inlet: still-water level (m), still-water depth h at the face (m),
/// gravity |g| (m/s^2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LongWave {
    pub level: f64,
    pub depth: f64,
    pub g: f64,
}

impl LongWave {
    /// u = (eta - level) sqrt(g / h) (m/s), the module's relation.
    pub fn velocity(&self, eta: f64) -> f64 {
        (eta - self.level) * (self.g / self.depth).sqrt()
    }
}

/// A refusal of an inlet's series: the inlet key at fault ("" for the inlet as a whole), the
/// message and the fix.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesError {
    pub key: &'static str,
    pub message: String,
    pub fix: String,
}

fn refuse(key: &'static str, message: impl Into<String>, fix: impl Into<String>) -> SeriesError {
    SeriesError {
        key,
        message: message.into(),
        fix: fix.into(),
    }
}

/// The series of an inlet (reads its hydrograph); `long_wave` is its rule when it has
/// `velocity = "long_wave"` (None: u is given).
pub fn series_of(inlet: &Inlet, long_wave: Option<LongWave>) -> Result<Series, SeriesError> {
    if inlet.format.is_some() && inlet.hydrograph.is_none() {
        return Err(refuse(
            "format",
            "describes the hydrograph file, and the inlet has no hydrograph",
            "drop format, or give hydrograph = \"<file>\"",
        ));
    }
    let format = inlet.format.unwrap_or_default();
    let read = |path: &str, with_u: bool| {
        let path = Path::new(path);
        match format {
            HydrographFormat::Csv => read_csv(path, with_u),
            HydrographFormat::TimeEta => read_time_eta(path).map(|(t, eta)| (t, eta, None)),
        }
        .map_err(|(m, f)| refuse("hydrograph", m, f))
    };
    let Some(lw) = long_wave else {
        if inlet.absorbing {
            return Err(refuse(
                "absorbing",
                "absorbs by the long-wave relation u = sqrt(g / h) (2 eta_I - eta_m), and the \
                 inlet's velocity is not derived from eta",
                "add velocity = \"long_wave\" (with [still_water]), or drop absorbing",
            ));
        }
        return match (&inlet.hydrograph, inlet.eta, inlet.u) {
            (Some(_), None, None) if format == HydrographFormat::TimeEta => Err(refuse(
                "format",
                "\"time_eta\" files hold no u, and the inlet's velocity is not derived",
                "add velocity = \"long_wave\" to derive u from eta, or give a CSV with the \
                 columns time, eta, u",
            )),
            (Some(path), None, None) => {
                let (t, eta, u) = read(path, true)?;
                let u = u.expect("read with the u column");
                Ok(Series::Table { t, eta, u })
            }
            (None, Some(eta), Some(u)) => Ok(Series::Constant { eta, u }),
            _ => Err(refuse(
                "",
                "give either `hydrograph` or both `eta` and `u`",
                "hydrograph = \"file.csv\" (columns time, eta, u), or eta = <m> and u = <m/s>, \
                 or velocity = \"long_wave\" with a hydrograph of eta or eta = <m>",
            )),
        };
    };
    if inlet.u.is_some() {
        return Err(refuse(
            "u",
            "is given, but velocity = \"long_wave\" derives u from eta",
            "drop u, or drop velocity to prescribe u",
        ));
    }
    match (&inlet.hydrograph, inlet.eta) {
        (Some(path), None) => {
            let (t, eta, _) = read(path, false)?;
            let u = eta.iter().map(|&e| lw.velocity(e)).collect();
            Ok(Series::Table { t, eta, u })
        }
        (None, Some(eta)) => Ok(Series::Constant {
            eta,
            u: lw.velocity(eta),
        }),
        _ => Err(refuse(
            "",
            "give either `hydrograph` or `eta` (velocity = \"long_wave\" derives u from it)",
            "hydrograph = \"<file>\" (time, eta), or eta = <m>",
        )),
    }
}

fn read_text(path: &Path) -> Result<String, (String, String)> {
    std::fs::read_to_string(path).map_err(|e| {
        (
            format!("cannot read the hydrograph {}: {e}", path.display()),
            "check the path (relative paths are relative to the case file)".to_string(),
        )
    })
}

fn number(v: &str) -> Option<f64> {
    v.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// (time, eta, u) of a hydrograph CSV (format "csv": a header with `time`, `eta` and, when
/// `with_u`, `u`; other columns ignored; `#` lines and blank lines skipped). Without `with_u`
/// a `u` column is refused (the velocity is derived). Errors are (message, fix).
#[allow(clippy::type_complexity)]
pub fn read_csv(
    path: &Path,
    with_u: bool,
) -> Result<(Vec<f64>, Vec<f64>, Option<Vec<f64>>), (String, String)> {
    let text = read_text(path)?;
    let names = if with_u { "time, eta, u" } else { "time, eta" };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err((
            format!("the hydrograph {} is empty", path.display()),
            format!(
                "write a header `{}` and one row per time",
                names.replace(' ', "")
            ),
        ));
    };
    let cols: Vec<String> = header.split(',').map(|c| c.trim().to_lowercase()).collect();
    let col = |name: &str| cols.iter().position(|c| c == name);
    let (Some(ct), Some(ce)) = (col("time"), col("eta")) else {
        return Err((
            format!(
                "the hydrograph {} needs the columns {names}; its header is `{header}`",
                path.display()
            ),
            "name the columns time (s), eta (m), u (m/s) (no u with velocity = \"long_wave\")"
                .into(),
        ));
    };
    let cu = match (col("u"), with_u) {
        (Some(k), true) => Some(k),
        (None, false) => None,
        (None, true) => {
            return Err((
                format!(
                    "the hydrograph {} needs the columns {names}; its header is `{header}`",
                    path.display()
                ),
                "name the columns time (s), eta (m), u (m/s), or add velocity = \"long_wave\" \
                 to the inlet to derive u from eta"
                    .into(),
            ))
        }
        (Some(_), false) => {
            return Err((
                format!(
                    "the hydrograph {} has a u column, but velocity = \"long_wave\" derives u \
                     from eta",
                    path.display()
                ),
                "drop the u column, or drop velocity = \"long_wave\" to prescribe u".into(),
            ))
        }
    };
    let (mut t, mut eta, mut u) = (Vec::new(), Vec::new(), Vec::new());
    for (ln, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |k: usize, name: &str| -> Result<f64, (String, String)> {
            f.get(k).and_then(|v| number(v)).ok_or_else(|| {
                (
                    format!(
                        "hydrograph {} line {}: `{}` is not a finite number for {name}",
                        path.display(),
                        ln + 1,
                        f.get(k).unwrap_or(&"")
                    ),
                    format!("every row needs finite numbers for {names}"),
                )
            })
        };
        t.push(get(ct, "time")?);
        eta.push(get(ce, "eta")?);
        if let Some(cu) = cu {
            u.push(get(cu, "u")?);
        }
    }
    Ok((t, eta, cu.map(|_| u)))
}

/// (time, eta) of a hydrograph in the format "time_eta": two whitespace-separated columns,
/// time (s) and eta (m); blank lines, `#` lines and the lines before the first row whose first
/// field is not a number (a header) skipped. Errors are (message, fix).
pub fn read_time_eta(path: &Path) -> Result<(Vec<f64>, Vec<f64>), (String, String)> {
    let text = read_text(path)?;
    let (mut t, mut eta) = (Vec::new(), Vec::new());
    for (ln, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        if t.is_empty() && f[0].parse::<f64>().is_err() {
            continue; // a header line
        }
        let at = format!("hydrograph {} line {}", path.display(), ln + 1);
        if f.len() != 2 {
            return Err((
                format!(
                    "{at}: has {} fields; a \"time_eta\" file has two columns, time (s) and \
                     eta (m)",
                    f.len()
                ),
                "write one row `time eta` per line (a header only before the first row)".into(),
            ));
        }
        for (v, name, out) in [(f[0], "time", &mut t), (f[1], "eta", &mut eta)] {
            let x = number(v).ok_or_else(|| {
                (
                    format!("{at}: `{v}` is not a finite number for {name}"),
                    "every row needs finite numbers for time and eta".to_string(),
                )
            })?;
            out.push(x);
        }
    }
    if t.is_empty() {
        return Err((
            format!("the hydrograph {} has no rows", path.display()),
            "write one row `time eta` per line".into(),
        ));
    }
    Ok((t, eta))
}

/// Checks of a series for an inlet with floor z `floor` (m) in a run to `end_time` (s); a
/// `long_wave` inlet's table need not reach `end_time` (its last value holds) and its u may be
/// negative (withdrawal). Errors are (message, fix).
pub fn check_series(
    s: &Series,
    floor: f64,
    end_time: f64,
    long_wave: bool,
) -> Result<(), (String, String)> {
    let (t, eta, u) = match s {
        Series::Constant { eta, u } => (vec![0.0], vec![*eta], vec![*u]),
        Series::Table { t, eta, u } => (t.clone(), eta.clone(), u.clone()),
    };
    if let Series::Table { .. } = s {
        if t.len() < 2 {
            return Err((
                format!(
                    "the hydrograph has {} row(s), at least 2 are needed",
                    t.len()
                ),
                "give the series over the whole run (or use constant eta and u)".into(),
            ));
        }
        for k in 1..t.len() {
            if t[k] <= t[k - 1] {
                return Err((
                    format!(
                        "hydrograph times must increase strictly: row {} has time {} after {}",
                        k + 1,
                        t[k],
                        t[k - 1]
                    ),
                    "sort the rows by time and drop duplicate times".into(),
                ));
            }
        }
        let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        dts.sort_by(f64::total_cmp);
        let median = dts[dts.len() / 2];
        for k in 1..t.len() {
            if t[k] - t[k - 1] > MAX_GAP_FACTOR * median {
                return Err((
                    format!(
                        "hydrograph gap from t = {} s to {} s ({} s, more than {MAX_GAP_FACTOR} \
                         times the median interval {median} s)",
                        t[k - 1],
                        t[k],
                        t[k] - t[k - 1]
                    ),
                    "fill the gap with the missing rows (the series is interpolated linearly)"
                        .into(),
                ));
            }
        }
        if long_wave && t[0] > 0.0 {
            return Err((
                format!(
                    "the hydrograph starts at t = {} s, after the start of the run (t = 0)",
                    t[0]
                ),
                "give the series from t = 0 (after its last time the last eta holds, or with \
                 absorbing = true the incident elevation 0)"
                    .into(),
            ));
        }
        if !long_wave && (t[0] > 0.0 || t[t.len() - 1] < end_time) {
            return Err((
                format!(
                    "the hydrograph covers t = {} .. {} s, the run needs 0 .. {end_time} s",
                    t[0],
                    t[t.len() - 1]
                ),
                "extend the series (values are not extrapolated) or shorten end_time".into(),
            ));
        }
    }
    for k in 0..t.len() {
        if !eta[k].is_finite() || !u[k].is_finite() {
            return Err((
                "eta and u must be finite numbers".into(),
                "give numbers".into(),
            ));
        }
        if eta[k] < floor {
            return Err((
                format!(
                    "negative depth at t = {} s: eta = {} m is below the inlet floor z = {floor} m",
                    t[k], eta[k]
                ),
                "eta is the water-surface elevation z, not the depth; it must be >= the floor \
                 (the inlet's min z, default the tank bottom)"
                    .into(),
            ));
        }
        if !long_wave && u[k] < 0.0 {
            return Err((
                format!(
                    "u = {} m/s at t = {} s is negative: an inlet only injects",
                    u[k], t[k]
                ),
                "u is the velocity into the domain, >= 0; model outflow with an [[outlet]]".into(),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::{Face, InletVelocity};

    const LW: LongWave = LongWave {
        level: 0.1,
        depth: 0.1,
        g: 9.81,
    };

    fn inlet() -> Inlet {
        Inlet {
            name: "offshore".into(),
            face: Face::XMin,
            min: None,
            max: None,
            hydrograph: None,
            format: None,
            eta: None,
            u: None,
            velocity: Some(InletVelocity::LongWave),
            absorbing: false,
        }
    }

    fn file(tag: &str, text: &str) -> String {
        let p = std::env::temp_dir().join(format!("tsph-series-{tag}-{}", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    }

    #[test]
    fn a_constant_elevation_gives_the_long_wave_velocity() {
        // eta' = 0.02 m over h = 0.1 m: u = 0.02 sqrt(9.81 / 0.1) = 0.198091 m/s.
        let s = series_of(
            &Inlet {
                eta: Some(0.12),
                ..inlet()
            },
            Some(LW),
        )
        .unwrap();
        let (eta, u) = s.at(3.0);
        assert_eq!(eta, 0.12);
        assert!((u - 0.02 * (9.81f64 / 0.1).sqrt()).abs() < 1e-12, "{u}");
        assert!((u - 0.198091).abs() < 1e-6, "{u}");
        // Below the still level the velocity points out of the domain.
        let (_, u) = series_of(
            &Inlet {
                eta: Some(0.09),
                ..inlet()
            },
            Some(LW),
        )
        .unwrap()
        .at(0.0);
        assert!((u + 0.01 * (98.1f64).sqrt()).abs() < 1e-12, "{u}");
    }

    #[test]
    fn a_time_eta_file_is_read_and_its_last_value_holds() {
        let path = file(
            "nthmp",
            "time(s)\twater surface(m)\n0.0\t0.1\n5.0E-01  0.12\n\n1.0\t0.1\n",
        );
        let s = series_of(
            &Inlet {
                hydrograph: Some(path),
                format: Some(HydrographFormat::TimeEta),
                ..inlet()
            },
            Some(LW),
        )
        .unwrap();
        let c = (9.81f64 / 0.1).sqrt();
        let (eta, u) = s.at(0.25);
        assert!(
            (eta - 0.11).abs() < 1e-12 && (u - 0.01 * c).abs() < 1e-12,
            "{eta} {u}"
        );
        assert_eq!(s.at(0.5).1, LW.velocity(0.12));
        assert_eq!(s.at(7.0), (0.1, 0.0));
        assert_eq!(s.end(), 1.0);
        // A long-wave table need not reach the end of the run; its first time must be <= 0.
        check_series(&s, 0.0, 10.0, true).unwrap();
        assert!(check_series(&s, 0.0, 10.0, false).is_err());
    }

    #[test]
    fn inconsistent_inlets_are_refused_naming_the_key() {
        let csv_u = file("csv-u", "time,eta,u\n0,0.1,0\n1,0.1,0\n");
        let nthmp = file("plain", "time(s) water surface(m)\n0 0\n1 0\n");
        let bad_row = file("bad-row", "time eta\n0 0\n1 0 3\n");
        let cases: Vec<(Inlet, Option<LongWave>, &str, &str)> = vec![
            (
                Inlet {
                    eta: Some(0.1),
                    u: Some(0.5),
                    ..inlet()
                },
                Some(LW),
                "u",
                "derives u from eta",
            ),
            (
                Inlet {
                    hydrograph: Some(csv_u),
                    ..inlet()
                },
                Some(LW),
                "hydrograph",
                "has a u column",
            ),
            (
                Inlet {
                    hydrograph: Some(nthmp.clone()),
                    format: Some(HydrographFormat::TimeEta),
                    velocity: None,
                    ..inlet()
                },
                None,
                "format",
                "hold no u",
            ),
            (
                Inlet {
                    eta: Some(0.1),
                    format: Some(HydrographFormat::TimeEta),
                    ..inlet()
                },
                Some(LW),
                "format",
                "no hydrograph",
            ),
            (
                Inlet {
                    hydrograph: Some(nthmp),
                    eta: Some(0.1),
                    format: Some(HydrographFormat::TimeEta),
                    ..inlet()
                },
                Some(LW),
                "",
                "either `hydrograph` or `eta`",
            ),
            (
                Inlet {
                    eta: Some(0.1),
                    u: Some(0.5),
                    velocity: None,
                    absorbing: true,
                    ..inlet()
                },
                None,
                "absorbing",
                "not derived from eta",
            ),
            (
                Inlet {
                    hydrograph: Some(bad_row),
                    format: Some(HydrographFormat::TimeEta),
                    ..inlet()
                },
                Some(LW),
                "hydrograph",
                "line 3: has 3 fields",
            ),
        ];
        for (k, (inl, lw, key, text)) in cases.into_iter().enumerate() {
            let e = series_of(&inl, lw).expect_err(&format!("case {k} was accepted"));
            assert_eq!(e.key, key, "case {k}: {e:?}");
            assert!(e.message.contains(text), "case {k}: {e:?}");
        }
    }
}
