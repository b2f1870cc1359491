//! Particle snapshots as VTK XML unstructured grids (`.vtu`), one `VTK_VERTEX` cell per particle.
//!
//! Layout (see `docs/formats.md`, `run` output): VTK file version 1.0, `header_type="UInt64"`,
//! little endian, every `DataArray` `format="binary"`, i.e. inline base64 of an 8-byte byte count
//! followed by the raw little-endian values (uncompressed, header and data in one base64 stream).
//!
//! Hand-written rather than using a crate: the Rust VTK crates (`vtkio`) are unmaintained / alpha,
//! and the subset needed here is small. The writer streams each array through a base64 encoder,
//! so a snapshot costs no extra copy of the particle arrays.

use crate::atomic::write_atomic_with;
use crate::{invalid_data, xml};
use base64::engine::general_purpose::STANDARD;
use base64::Engine;
use std::collections::HashMap;
use std::io::{self, Write};
use std::path::Path;
use tsph_core::particles::Particles;

/// VTK cell type code of a single point.
const VTK_VERTEX: u8 = 1;

/// The point arrays of a snapshot in the order [`write_snapshot`] writes them: (name, VTK type,
/// components). The parallel index (`pvtu.rs`) declares the same list.
pub const POINT_ARRAYS: [(&str, &str, usize); 7] = [
    ("velocity", "Float64", 3),
    ("pressure", "Float64", 1),
    ("density", "Float64", 1),
    ("free_surface", "UInt8", 1),
    ("kind", "UInt8", 1),
    ("body", "Int32", 1),
    ("id", "UInt64", 1),
];

/// Write the owned particles `0..parts.n_owned` of `parts` to `path` (atomically), with field data
/// `TIME` (simulated seconds) and `STEP`.
pub fn write_snapshot(path: &Path, parts: &Particles, time: f64, step: u64) -> io::Result<()> {
    let n = parts.n_owned;
    let step = i64::try_from(step)
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "step exceeds Int64"))?;
    write_atomic_with(path, |w| {
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
        )?;
        writeln!(w, "  <UnstructuredGrid>")?;
        writeln!(w, "    <FieldData>")?;
        field(w, "Float64", "TIME", 8, |e| {
            e.write_all(&time.to_le_bytes())
        })?;
        field(w, "Int64", "STEP", 8, |e| e.write_all(&step.to_le_bytes()))?;
        writeln!(w, "    </FieldData>")?;
        writeln!(w, r#"    <Piece NumberOfPoints="{n}" NumberOfCells="{n}">"#)?;

        writeln!(w, "      <Points>")?;
        array(w, "Float64", "Points", 3, n, |e| {
            parts.pos[..n].iter().try_for_each(|x| vec3(e, x))
        })?;
        writeln!(w, "      </Points>")?;

        writeln!(w, "      <Cells>")?;
        array(w, "Int64", "connectivity", 1, n, |e| {
            (0..n as i64).try_for_each(|i| e.write_all(&i.to_le_bytes()))
        })?;
        array(w, "Int64", "offsets", 1, n, |e| {
            (1..=n as i64).try_for_each(|i| e.write_all(&i.to_le_bytes()))
        })?;
        array(w, "UInt8", "types", 1, n, |e| {
            (0..n).try_for_each(|_| e.write_all(&[VTK_VERTEX]))
        })?;
        writeln!(w, "      </Cells>")?;

        writeln!(
            w,
            r#"      <PointData Scalars="pressure" Vectors="velocity">"#
        )?;
        array(w, "Float64", "velocity", 3, n, |e| {
            parts.vel[..n].iter().try_for_each(|u| vec3(e, u))
        })?;
        array(w, "Float64", "pressure", 1, n, |e| {
            parts.p[..n]
                .iter()
                .try_for_each(|v| e.write_all(&v.to_le_bytes()))
        })?;
        array(w, "Float64", "density", 1, n, |e| {
            parts.rho[..n]
                .iter()
                .try_for_each(|v| e.write_all(&v.to_le_bytes()))
        })?;
        array(w, "UInt8", "free_surface", 1, n, |e| {
            parts.surface[..n]
                .iter()
                .try_for_each(|&s| e.write_all(&[s as u8]))
        })?;
        array(w, "UInt8", "kind", 1, n, |e| {
            parts.kind[..n]
                .iter()
                .try_for_each(|&k| e.write_all(&[k as u8]))
        })?;
        array(w, "Int32", "body", 1, n, |e| {
            parts.body[..n]
                .iter()
                .try_for_each(|v| e.write_all(&v.to_le_bytes()))
        })?;
        array(w, "UInt64", "id", 1, n, |e| {
            parts.id[..n]
                .iter()
                .try_for_each(|v| e.write_all(&v.to_le_bytes()))
        })?;
        writeln!(w, "      </PointData>")?;
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </UnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    })
}

fn vec3(e: &mut dyn Write, v: &tsph_core::Vec3) -> io::Result<()> {
    e.write_all(&v.x.to_le_bytes())?;
    e.write_all(&v.y.to_le_bytes())?;
    e.write_all(&v.z.to_le_bytes())
}

/// Bytes per value of a VTK type name.
fn type_size(ty: &str) -> usize {
    match ty {
        "UInt8" | "Int8" => 1,
        "Int32" | "UInt32" | "Float32" => 4,
        _ => 8,
    }
}

/// A point or cell array of `n` tuples of `ncomp` components.
fn array<F>(
    w: &mut dyn Write,
    ty: &str,
    name: &str,
    ncomp: usize,
    n: usize,
    body: F,
) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    write!(
        w,
        r#"        <DataArray type="{ty}" Name="{name}" NumberOfComponents="{ncomp}" format="binary">"#
    )?;
    encoded(w, (n * ncomp * type_size(ty)) as u64, body)?;
    writeln!(w, "</DataArray>")
}

/// A one-tuple field-data array of `nbytes` bytes.
fn field<F>(w: &mut dyn Write, ty: &str, name: &str, nbytes: u64, body: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    write!(
        w,
        r#"      <DataArray type="{ty}" Name="{name}" NumberOfTuples="1" format="binary">"#
    )?;
    encoded(w, nbytes, body)?;
    writeln!(w, "</DataArray>")
}

/// Base64 of the UInt64 byte count followed by what `body` writes (which must be `nbytes` bytes).
fn encoded<F>(w: &mut dyn Write, nbytes: u64, body: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let mut enc = base64::write::EncoderWriter::new(w, &STANDARD);
    enc.write_all(&nbytes.to_le_bytes())?;
    let mut counted = Counted {
        inner: &mut enc,
        count: 0,
    };
    body(&mut counted)?;
    let written = counted.count;
    enc.finish()?;
    if written != nbytes {
        return Err(io::Error::other(format!(
            "VTU writer bug: array declared {nbytes} bytes, wrote {written}"
        )));
    }
    Ok(())
}

/// Counts the bytes passed through, to check the declared array size.
struct Counted<'a, W: Write> {
    inner: &'a mut W,
    count: u64,
}

impl<W: Write> Write for Counted<'_, W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let k = self.inner.write(buf)?;
        self.count += k as u64;
        Ok(k)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// The arrays of one snapshot, as read back by [`read_snapshot_arrays`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SnapshotData {
    pub points: Vec<[f64; 3]>,
    pub velocity: Vec<[f64; 3]>,
    pub pressure: Vec<f64>,
    pub density: Vec<f64>,
    pub free_surface: Vec<u8>,
    pub kind: Vec<u8>,
    pub body: Vec<i32>,
    pub id: Vec<u64>,
    /// Field data `TIME` (s).
    pub time: f64,
    /// Field data `STEP`.
    pub step: u64,
}

/// Read a snapshot written by [`write_snapshot`] (inline base64 binary, UInt64 headers, little
/// endian, uncompressed; one `Piece`). Checks every array's type, component count and length.
pub fn read_snapshot_arrays(path: &Path) -> io::Result<SnapshotData> {
    let text = std::fs::read_to_string(path)?;
    let bad = |msg: String| invalid_data(path, msg);

    let head = xml::tags(&text, "VTKFile").map_err(bad)?;
    let head = head.first().ok_or_else(|| bad("no <VTKFile> tag".into()))?;
    for (key, want) in [
        ("type", "UnstructuredGrid"),
        ("byte_order", "LittleEndian"),
        ("header_type", "UInt64"),
    ] {
        if head.get(key) != Some(want) {
            return Err(bad(format!(
                "expected {key}=\"{want}\", found {:?}",
                head.get(key)
            )));
        }
    }
    if head.get("compressor").is_some() {
        return Err(bad("compressed VTU is not supported".into()));
    }
    let pieces = xml::tags(&text, "Piece").map_err(bad)?;
    if pieces.len() != 1 {
        return Err(bad(format!("expected one <Piece>, found {}", pieces.len())));
    }
    let n: usize = pieces[0]
        .get("NumberOfPoints")
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| bad("missing or bad NumberOfPoints".into()))?;

    let mut arrays: HashMap<String, (String, usize, Vec<u8>)> = HashMap::new();
    for tag in xml::tags(&text, "DataArray").map_err(bad)? {
        let name = tag.get("Name").unwrap_or_default().to_string();
        if tag.get("format") != Some("binary") {
            return Err(bad(format!(
                "array {name}: only format=\"binary\" is supported"
            )));
        }
        let ty = tag.get("type").unwrap_or_default().to_string();
        let ncomp = match tag.get("NumberOfComponents") {
            None => 1,
            Some(s) => s
                .parse()
                .map_err(|_| bad(format!("array {name}: bad NumberOfComponents {s:?}")))?,
        };
        let end = tag
            .rest
            .find("</DataArray>")
            .ok_or_else(|| bad(format!("array {name}: no </DataArray>")))?;
        let b64: String = tag.rest[..end]
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect();
        let raw = STANDARD
            .decode(b64)
            .map_err(|e| bad(format!("array {name}: bad base64: {e}")))?;
        if raw.len() < 8 {
            return Err(bad(format!("array {name}: shorter than its header")));
        }
        let declared = u64::from_le_bytes(raw[..8].try_into().unwrap());
        let data = raw[8..].to_vec();
        if declared != data.len() as u64 {
            return Err(bad(format!(
                "array {name}: header says {declared} bytes, data has {}",
                data.len()
            )));
        }
        arrays.insert(name, (ty, ncomp, data));
    }

    let get = |name: &str, ty: &str, ncomp: usize, tuples: usize| -> io::Result<&[u8]> {
        let (t, c, data) = arrays
            .get(name)
            .ok_or_else(|| bad(format!("missing array {name}")))?;
        if t != ty || *c != ncomp || data.len() != tuples * ncomp * type_size(ty) {
            return Err(bad(format!(
                "array {name}: expected {tuples} x {ncomp} {ty}, found {} bytes of {c} x {t}",
                data.len()
            )));
        }
        Ok(data)
    };
    let f64s = |name: &str, ncomp: usize, tuples: usize| -> io::Result<Vec<f64>> {
        Ok(get(name, "Float64", ncomp, tuples)?
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
            .collect())
    };
    let triples = |v: Vec<f64>| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();

    let step = i64::from_le_bytes(get("STEP", "Int64", 1, 1)?.try_into().unwrap());
    Ok(SnapshotData {
        points: triples(f64s("Points", 3, n)?),
        velocity: triples(f64s("velocity", 3, n)?),
        pressure: f64s("pressure", 1, n)?,
        density: f64s("density", 1, n)?,
        free_surface: get("free_surface", "UInt8", 1, n)?.to_vec(),
        kind: get("kind", "UInt8", 1, n)?.to_vec(),
        body: get("body", "Int32", 1, n)?
            .chunks_exact(4)
            .map(|b| i32::from_le_bytes(b.try_into().unwrap()))
            .collect(),
        id: get("id", "UInt64", 1, n)?
            .chunks_exact(8)
            .map(|b| u64::from_le_bytes(b.try_into().unwrap()))
            .collect(),
        time: f64s("TIME", 1, 1)?[0],
        step: u64::try_from(step).map_err(|_| bad(format!("negative STEP {step}")))?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use tsph_core::particles::{Kind, NO_BODY};
    use tsph_core::Vec3;

    /// Three fluid and two wall particles with distinct, awkward values; the last wall is a halo.
    pub(crate) fn sample() -> Particles {
        let mut p = Particles::default();
        p.push_fluid(
            Vec3::new(0.1, 0.0, 1.0 / 3.0),
            Vec3::new(1.5, 0.0, -2.25),
            1000.0,
            2.0,
        );
        p.push_fluid(
            Vec3::new(-7.0, 1e-300, 5e10),
            Vec3::new(0.0, -0.0, 1e-9),
            1001.5,
            2.0,
        );
        p.push_fluid(Vec3::new(2.0, 3.0, 4.0), Vec3::ZERO, 999.25, 2.0);
        p.push_wall(
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::ZERO,
            Vec3::Z,
            3,
            1000.0,
            2.0,
        );
        p.push_wall(
            Vec3::new(9.0, 9.0, 9.0),
            Vec3::ZERO,
            Vec3::Z,
            4,
            1000.0,
            2.0,
        );
        p.p = vec![101325.0, -3.5, 0.0, 1.0 / 7.0, 42.0];
        p.surface[1] = true;
        p.n_owned = 4;
        p
    }

    #[test]
    fn the_point_arrays_are_the_declared_list() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("snap.vtu");
        write_snapshot(&path, &sample(), 0.0, 0).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let body = &text[text.find("<PointData").unwrap()..text.find("</PointData>").unwrap()];
        let got: Vec<(String, String, usize)> = xml::tags(body, "DataArray")
            .unwrap()
            .iter()
            .map(|t| {
                let comps = t.get("NumberOfComponents").unwrap().parse().unwrap();
                (
                    t.get("Name").unwrap().into(),
                    t.get("type").unwrap().into(),
                    comps,
                )
            })
            .collect();
        let want: Vec<(String, String, usize)> = POINT_ARRAYS
            .iter()
            .map(|&(n, t, c)| (n.into(), t.into(), c))
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn round_trip_owned_particles() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("snapshots/snap_000007.vtu");
        let p = sample();
        write_snapshot(&path, &p, 0.1 + 0.2, 7).unwrap();
        let s = read_snapshot_arrays(&path).unwrap();
        let n = p.n_owned;
        assert_eq!(s.points.len(), n);
        for i in 0..n {
            assert_eq!(s.points[i], p.pos[i].to_array());
            assert_eq!(s.velocity[i], p.vel[i].to_array());
        }
        assert_eq!(s.points[1][1].to_bits(), 1e-300f64.to_bits());
        assert_eq!(s.pressure, p.p[..n]);
        assert_eq!(s.density, p.rho[..n]);
        assert_eq!(s.free_surface, vec![0, 1, 0, 0]);
        assert_eq!(s.kind, vec![Kind::Fluid as u8, 0, 0, Kind::Wall as u8]);
        assert_eq!(s.body, vec![NO_BODY, NO_BODY, NO_BODY, 3]);
        assert_eq!(s.id, vec![0, 1, 2, 3]);
        assert_eq!(s.time, 0.1 + 0.2);
        assert_eq!(s.step, 7);
        assert_eq!(
            std::fs::read_dir(path.parent().unwrap()).unwrap().count(),
            1
        );
    }

    #[test]
    fn empty_snapshot() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("empty.vtu");
        write_snapshot(&path, &Particles::default(), 0.0, 0).unwrap();
        let s = read_snapshot_arrays(&path).unwrap();
        assert!(s.points.is_empty() && s.kind.is_empty());
        assert_eq!((s.time, s.step), (0.0, 0));
    }

    #[test]
    fn structure_is_well_formed() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("s.vtu");
        write_snapshot(&path, &sample(), 1.0, 1).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("<?xml"));
        for tag in [
            "VTKFile",
            "UnstructuredGrid",
            "FieldData",
            "Piece",
            "Points",
            "Cells",
            "PointData",
        ] {
            assert_eq!(text.matches(&format!("<{tag}")).count(), 1, "{tag}");
            assert_eq!(text.matches(&format!("</{tag}>")).count(), 1, "{tag}");
        }
        assert_eq!(
            text.matches("<DataArray").count(),
            text.matches("</DataArray>").count()
        );
        assert_eq!(text.matches("<DataArray").count(), 13);
    }

    #[test]
    fn rejects_damaged_file() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("s.vtu");
        write_snapshot(&path, &sample(), 1.0, 1).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(
            &path,
            text.replace(r#"NumberOfPoints="4""#, r#"NumberOfPoints="5""#),
        )
        .unwrap();
        let e = read_snapshot_arrays(&path).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        assert!(e.to_string().contains("s.vtu"), "{e}");
    }
}
