//! Restart files.
//!
//! Layout (all integers little endian):
//!
//! | bytes | content |
//! | --- | --- |
//! | 8 | magic `TSPHCKPT` |
//! | 4 | format version (`u32`, [`VERSION`]) |
//! | 8 | payload length `L` (`u64`) |
//! | L | payload: the state, bincode 1 (fixed-width little-endian integers, raw `f64` bits) |
//! | 4 | CRC-32 (IEEE) of the payload (`u32`) |
//!
//! [`save`] streams the payload (no in-memory copy of the state) and writes atomically. [`load`]
//! checks magic, version, length and CRC in a first pass before decoding, so a damaged file is
//! reported as such rather than as a decoding error.

use crate::atomic::write_atomic_with;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fs::File;
use std::io::{self, BufReader, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// First bytes of every checkpoint.
pub const MAGIC: &[u8; 8] = b"TSPHCKPT";
/// The format version this build writes and reads. Version 6 is the payload of tsph-run's
/// checkpoint: its `RunState` (the particles with their pressure rate, the output tables, the
/// hazard state with the building-load patches and windows, the inlet and outlet counters with
/// the particles withdrawn per inlet, the maximum run-up on a bed) and the kept multigrid
/// hierarchy; on a rank of several (one file per rank) the rank's `RunState` with its owned
/// particles, its kept hierarchy and its decomposition (`tsph_core::ranks::DecompositionState`).
/// [`load`] refuses a file of any other version ([`CheckpointError::WrongVersion`]).
pub const VERSION: u32 = 6;
/// Bytes before the payload: magic, version, length.
const HEADER: u64 = 8 + 4 + 8;
/// Bytes after the payload: the CRC.
const TRAILER: u64 = 4;

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("checkpoint {path}: {source}")]
    Io { path: PathBuf, source: io::Error },
    #[error("checkpoint {path}: not a tsunamisph checkpoint (bad magic bytes)")]
    BadMagic { path: PathBuf },
    #[error("checkpoint {path}: format version {found}, this build reads version {expected}")]
    WrongVersion {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    #[error("checkpoint {path}: truncated: {found} bytes, expected {expected}")]
    Truncated {
        path: PathBuf,
        found: u64,
        expected: u64,
    },
    #[error("checkpoint {path}: corrupt: {reason}")]
    Corrupt { path: PathBuf, reason: String },
    #[error("checkpoint {path}: cannot encode state: {source}")]
    Encode {
        path: PathBuf,
        source: bincode::Error,
    },
    #[error("checkpoint {path}: payload does not decode as the expected state (written by another build?): {source}")]
    Decode {
        path: PathBuf,
        source: bincode::Error,
    },
}

/// Write `state` to `path` atomically.
pub fn save<T: Serialize + ?Sized>(path: &Path, state: &T) -> Result<(), CheckpointError> {
    let encode = |source| CheckpointError::Encode {
        path: path.to_path_buf(),
        source,
    };
    let len = bincode::serialized_size(state).map_err(encode)?;
    let mut encode_error = None;
    let written = write_atomic_with(path, |w| {
        w.write_all(MAGIC)?;
        w.write_all(&VERSION.to_le_bytes())?;
        w.write_all(&len.to_le_bytes())?;
        let mut crc = CrcWriter {
            inner: w,
            hasher: crc32fast::Hasher::new(),
            count: 0,
        };
        if let Err(e) = bincode::serialize_into(&mut crc, state) {
            encode_error = Some(e);
            return Err(io::Error::other("encoding failed"));
        }
        if crc.count != len {
            return Err(io::Error::other(format!(
                "payload is {} bytes, serialized_size said {len}",
                crc.count
            )));
        }
        let sum = crc.hasher.finalize();
        w.write_all(&sum.to_le_bytes())
    });
    match (written, encode_error) {
        (_, Some(e)) => Err(encode(e)),
        (Err(source), None) => Err(CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        }),
        (Ok(()), None) => Ok(()),
    }
}

/// Read a checkpoint written by [`save`], verifying magic, version, length and CRC.
pub fn load<T: DeserializeOwned>(path: &Path) -> Result<T, CheckpointError> {
    let p = || path.to_path_buf();
    let io_err = |source| CheckpointError::Io { path: p(), source };
    let file = File::open(path).map_err(io_err)?;
    let size = file.metadata().map_err(io_err)?.len();
    let mut r = BufReader::with_capacity(1 << 20, file);

    // Header.
    let mut head = [0u8; HEADER as usize];
    let got = read_up_to(&mut r, &mut head).map_err(io_err)?;
    let magic_len = got.min(MAGIC.len());
    if head[..magic_len] != MAGIC[..magic_len] {
        return Err(CheckpointError::BadMagic { path: p() });
    }
    if (got as u64) < HEADER {
        return Err(CheckpointError::Truncated {
            path: p(),
            found: size,
            expected: HEADER + TRAILER,
        });
    }
    let version = u32::from_le_bytes(head[8..12].try_into().unwrap());
    if version != VERSION {
        return Err(CheckpointError::WrongVersion {
            path: p(),
            found: version,
            expected: VERSION,
        });
    }
    let len = u64::from_le_bytes(head[12..20].try_into().unwrap());
    let expected = len
        .checked_add(HEADER + TRAILER)
        .ok_or_else(|| CheckpointError::Corrupt {
            path: p(),
            reason: format!("impossible payload length {len}"),
        })?;
    if size < expected {
        return Err(CheckpointError::Truncated {
            path: p(),
            found: size,
            expected,
        });
    }
    if size > expected {
        return Err(CheckpointError::Corrupt {
            path: p(),
            reason: format!(
                "{} bytes after the end of the payload and CRC",
                size - expected
            ),
        });
    }

    // Pass 1: CRC of the payload, without holding it in memory.
    let mut hasher = crc32fast::Hasher::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut left = len;
    while left > 0 {
        let k = left.min(buf.len() as u64) as usize;
        r.read_exact(&mut buf[..k]).map_err(io_err)?;
        hasher.update(&buf[..k]);
        left -= k as u64;
    }
    let mut stored = [0u8; 4];
    r.read_exact(&mut stored).map_err(io_err)?;
    let stored = u32::from_le_bytes(stored);
    let computed = hasher.finalize();
    if stored != computed {
        return Err(CheckpointError::Corrupt {
            path: p(),
            reason: format!("payload CRC-32 is {computed:08x}, file says {stored:08x}"),
        });
    }

    // Pass 2: decode.
    r.seek(SeekFrom::Start(HEADER)).map_err(io_err)?;
    bincode::deserialize_from(r.take(len))
        .map_err(|source| CheckpointError::Decode { path: p(), source })
}

/// Read until `buf` is full or the end of the file; returns the bytes read.
fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Passes bytes through while computing their CRC-32 and count.
struct CrcWriter<'a> {
    inner: &'a mut dyn Write,
    hasher: crc32fast::Hasher,
    count: u64,
}

impl Write for CrcWriter<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let k = self.inner.write(buf)?;
        self.hasher.update(&buf[..k]);
        self.count += k as u64;
        Ok(k)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::Table;
    use serde::Deserialize;
    use tsph_core::particles::Particles;
    use tsph_core::Vec3;

    #[derive(Debug, Serialize, Deserialize)]
    struct State {
        time: f64,
        step: u64,
        parts: Particles,
        probes: Table,
    }

    fn state() -> State {
        let mut parts = Particles::default();
        parts.push_fluid(
            Vec3::new(0.1, 0.2, 1.0 / 3.0),
            Vec3::new(-0.0, 1e-300, 7.0),
            1000.0,
            8.0,
        );
        parts.push_wall(
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(1.0, 2.0, 2.5),
            Vec3::Z,
            2,
            1000.0,
            8.0,
        );
        parts.p = vec![f64::MIN_POSITIVE, 12345.678];
        let mut probes = Table::new(vec!["time".into(), "g1".into()]);
        probes.push_row(vec![0.0, f64::NAN]);
        probes.push_row(vec![0.1 + 0.2, 2.0f64.sqrt()]);
        State {
            time: 0.1 + 0.2,
            step: 17,
            parts,
            probes,
        }
    }

    /// Bit-exact comparison (also covers NaN and -0.0) through the encoding itself.
    fn same_bits(a: &State, b: &State) -> bool {
        bincode::serialize(a).unwrap() == bincode::serialize(b).unwrap()
    }

    fn saved() -> (tempfile::TempDir, PathBuf, Vec<u8>) {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("checkpoints/ckpt_000017.bin");
        save(&path, &state()).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        (d, path, bytes)
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let (_d, path, bytes) = saved();
        assert_eq!(&bytes[..8], MAGIC);
        let back: State = load(&path).unwrap();
        let s = state();
        assert!(same_bits(&back, &s));
        assert_eq!(back.parts.pos, s.parts.pos);
        assert_eq!(back.time.to_bits(), s.time.to_bits());
        assert!(back.probes.rows[0][1].is_nan());
    }

    #[test]
    fn flipped_byte_is_corrupt() {
        let (_d, path, mut bytes) = saved();
        let mid = HEADER as usize + (bytes.len() - HEADER as usize) / 2;
        bytes[mid] ^= 0x40;
        std::fs::write(&path, &bytes).unwrap();
        let e = load::<State>(&path).unwrap_err();
        assert!(matches!(e, CheckpointError::Corrupt { .. }), "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains("ckpt_000017.bin") && msg.contains("CRC"),
            "{msg}"
        );
    }

    #[test]
    fn truncated_file_is_truncated() {
        let (_d, path, bytes) = saved();
        for keep in [bytes.len() - 1, bytes.len() / 2, 12, 3] {
            std::fs::write(&path, &bytes[..keep]).unwrap();
            let e = load::<State>(&path).unwrap_err();
            assert!(
                matches!(e, CheckpointError::Truncated { .. }),
                "{keep}: {e}"
            );
            assert!(e.to_string().contains("truncated"));
        }
    }

    #[test]
    fn wrong_version_and_magic_and_trailing_bytes() {
        let (_d, path, bytes) = saved();
        let mut b = bytes.clone();
        b[8..12].copy_from_slice(&(VERSION + 1).to_le_bytes());
        std::fs::write(&path, &b).unwrap();
        let e = load::<State>(&path).unwrap_err();
        assert!(
            matches!(
                e,
                CheckpointError::WrongVersion { found, expected, .. }
                    if found == VERSION + 1 && expected == VERSION
            ),
            "{e}"
        );

        let mut b = bytes.clone();
        b[0] = b'X';
        std::fs::write(&path, &b).unwrap();
        assert!(matches!(
            load::<State>(&path),
            Err(CheckpointError::BadMagic { .. })
        ));

        let mut b = bytes.clone();
        b.push(0);
        std::fs::write(&path, &b).unwrap();
        assert!(matches!(
            load::<State>(&path),
            Err(CheckpointError::Corrupt { .. })
        ));
    }

    #[test]
    fn wrong_type_is_decode_error_and_missing_file_is_io() {
        let (d, path, _) = saved();
        let e = load::<Vec<String>>(&path).unwrap_err();
        assert!(matches!(e, CheckpointError::Decode { .. }), "{e}");
        let e = load::<State>(&d.path().join("nope.bin")).unwrap_err();
        assert!(matches!(e, CheckpointError::Io { .. }), "{e}");
    }
}
