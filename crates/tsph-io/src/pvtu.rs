//! The parallel snapshot index (`.pvtu`, VTK `PUnstructuredGrid`): one `.vtu` piece per rank
//! ([`crate::vtu::write_snapshot`] of the rank's owned particles) and one small index that names
//! the pieces, which ParaView (and VTK's `vtkXMLPUnstructuredGridReader`, pyvista, meshio) opens
//! as one data set. The `.pvd` time series then lists the `.pvtu` files instead of `.vtu` files.
//!
//! Layout: the pieces of snapshot `snap_000012` go to the folder `snap_000012/` beside the index
//! `snap_000012.pvtu`, as `rank_0000.vtu`, `rank_0001.vtu`, ... ([`piece_name`]); the index
//! declares the point arrays of [`crate::vtu::POINT_ARRAYS`] and lists the pieces in rank order,
//! with paths relative to itself. GhostLevel 0: the pieces hold owned particles only, no halo.
//! Each rank writes its own piece; rank 0 writes the index once every piece is written
//! (the caller's barrier), so a reader that finds the index finds all the pieces.

use crate::atomic::write_atomic;
use crate::vtu::POINT_ARRAYS;
use crate::{invalid_data, xml};
use std::io;
use std::path::Path;

/// The piece of `rank` of the snapshot `stem` (e.g. "snap_000012"), relative to the index.
pub fn piece_name(stem: &str, rank: usize) -> String {
    format!("{stem}/rank_{rank:04}.vtu")
}

/// Write the index `path` naming `pieces` (paths relative to `path`'s folder), atomically.
pub fn write_pvtu(path: &Path, pieces: &[String]) -> io::Result<()> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n\
         <VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n  \
         <PUnstructuredGrid GhostLevel=\"0\">\n    \
         <PPointData Scalars=\"pressure\" Vectors=\"velocity\">\n",
    );
    for (name, ty, comps) in POINT_ARRAYS {
        s.push_str(&format!(
            "      <PDataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\"/>\n"
        ));
    }
    s.push_str(
        "    </PPointData>\n    <PPoints>\n      \
         <PDataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"/>\n    \
         </PPoints>\n",
    );
    for piece in pieces {
        s.push_str(&format!("    <Piece Source=\"{}\"/>\n", xml::escape(piece)));
    }
    s.push_str("  </PUnstructuredGrid>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

/// The pieces an index names (relative to its folder), in order.
pub fn read_pvtu(path: &Path) -> io::Result<Vec<String>> {
    let text = std::fs::read_to_string(path)?;
    let bad = |msg: String| invalid_data(path, msg);
    let head = xml::tags(&text, "VTKFile").map_err(bad)?;
    if head.first().and_then(|t| t.get("type")) != Some("PUnstructuredGrid") {
        return Err(bad("not a VTKFile of type PUnstructuredGrid".into()));
    }
    xml::tags(&text, "Piece")
        .map_err(bad)?
        .iter()
        .map(|t| {
            let src = t
                .get("Source")
                .ok_or_else(|| bad("a Piece without Source".into()))?;
            xml::unescape(src).map_err(bad)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vtu::{read_snapshot_arrays, write_snapshot};
    use tsph_core::particles::Particles;
    use tsph_core::Vec3;

    /// Fluid particles 0..n at distinct positions.
    fn particles(ids: std::ops::Range<u64>) -> Particles {
        let mut p = Particles::default();
        for k in ids {
            let x = Vec3::new(k as f64 * 0.1, 0.0, (k % 3) as f64);
            p.push_fluid(x, Vec3::new(0.0, 0.0, -(k as f64)), 1000.0, 1.0);
            let last = p.len() - 1;
            p.id[last] = k;
        }
        p.n_owned = p.len();
        p
    }

    #[test]
    fn pieces_of_two_ranks_read_back_as_one_set() {
        let d = tempfile::tempdir().unwrap();
        let index = d.path().join("snapshots/snap_000003.pvtu");
        let ranks = [particles(0..5), particles(5..12)];
        let names: Vec<String> = (0..ranks.len())
            .map(|r| piece_name("snap_000003", r))
            .collect();
        for (r, p) in ranks.iter().enumerate() {
            write_snapshot(&d.path().join("snapshots").join(&names[r]), p, 0.5, 3).unwrap();
        }
        write_pvtu(&index, &names).unwrap();
        assert_eq!(read_pvtu(&index).unwrap(), names);
        assert_eq!(names[1], "snap_000003/rank_0001.vtu");
        let mut ids = vec![];
        for n in read_pvtu(&index).unwrap() {
            let s = read_snapshot_arrays(&index.parent().unwrap().join(n)).unwrap();
            assert_eq!(s.time, 0.5);
            ids.extend(s.id);
        }
        assert_eq!(ids, (0..12).collect::<Vec<u64>>());
        let text = std::fs::read_to_string(&index).unwrap();
        for (name, ty, comps) in POINT_ARRAYS {
            let decl = format!("type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\"");
            assert!(text.contains(&decl), "{decl} missing from {text}");
        }
    }

    #[test]
    fn other_files_are_refused_with_their_name() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("x.pvtu");
        std::fs::write(
            &path,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\"></VTKFile>",
        )
        .unwrap();
        let e = read_pvtu(&path).unwrap_err();
        assert!(
            e.to_string().contains("x.pvtu") && e.to_string().contains("PUnstructuredGrid"),
            "{e}"
        );
    }
}
