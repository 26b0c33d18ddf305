//! The checkpoint container: a versioned binary format, written atomically, verified whole
//! before anything is loaded. No pickle, no serde: the layout is fixed and documented here
//! (and in `docs/checkpoints.md`), so that other tools can read it.
//!
//! ```text
//! offset  size  field
//!      0     8  magic  b"GRANGAS\0"
//!      8     8  kind   e.g. b"DSMC\0\0\0\0": which engine wrote it
//!     16     4  format version, u32 (this file: FORMAT_VERSION)
//!     20     4  reserved, 0
//!     24     8  payload length L, u64
//!     32     L  payload (the engine's fields, little-endian, see the engine)
//!   32+L     4  CRC-32 (IEEE) of bytes [0, 32 + L)
//! ```
//!
//! All numbers are little-endian; f64 are IEEE-754 bit patterns, so a loaded state is
//! bit-identical to the saved one. Writing goes to a temporary file in the same directory,
//! which is flushed, fsync'ed and renamed over the target: a reader sees the old checkpoint or
//! the new one, never a half-written file.

use crate::error::{Error, Result};
use crate::restitution::{End, LawTable, Method, Model};
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

/// The container's magic bytes.
pub const MAGIC: &[u8; 8] = b"GRANGAS\0";
/// Format version written and the only one read.
pub const FORMAT_VERSION: u32 = 1;
const HEADER: usize = 32;
const TRAILER: usize = 4;

/// Little-endian payload writer.
#[derive(Default)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    /// An empty payload.
    pub fn new() -> Writer {
        Writer::default()
    }
    /// Append a u8.
    pub fn u8(&mut self, x: u8) {
        self.buf.push(x);
    }
    /// Append a u64.
    pub fn u64(&mut self, x: u64) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    /// Append an f64 (its bit pattern).
    pub fn f64(&mut self, x: f64) {
        self.buf.extend_from_slice(&x.to_le_bytes());
    }
    /// Append a length-prefixed byte string.
    pub fn bytes(&mut self, x: &[u8]) {
        self.u64(x.len() as u64);
        self.buf.extend_from_slice(x);
    }
    /// Append f64s without a length (the caller wrote it).
    pub fn f64s(&mut self, xs: &[f64]) {
        self.buf.reserve(8 * xs.len());
        for &x in xs {
            self.f64(x);
        }
    }
    /// Append u32s without a length (the caller wrote it).
    pub fn u32s(&mut self, xs: &[u32]) {
        self.buf.reserve(4 * xs.len());
        for &x in xs {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    /// Append a restitution [`Model`]: kind u8 (0 constant, 1 viscoelastic, 2 table), its
    /// parameter f64 (ε, δ, or for a table its error bound), method u8 (series 0, Padé 1,
    /// exact 2; 0 otherwise), end u8 (force 0, overlap 1; 0 otherwise); a table then follows
    /// ([`LawTable::write`]).
    pub fn model(&mut self, m: &Model) {
        match *m {
            Model::Table(ref t) => {
                self.u8(2);
                self.f64(t.max_error());
                self.u8(0);
                self.u8(0);
                t.write(self);
            }
            Model::Constant { epsilon } => {
                self.u8(0);
                self.f64(epsilon);
                self.u8(0);
                self.u8(0);
            }
            Model::Viscoelastic { delta, method, end } => {
                self.u8(1);
                self.f64(delta);
                self.u8(match method {
                    Method::Series => 0,
                    Method::Pade => 1,
                    Method::Exact => 2,
                });
                self.u8(match end {
                    End::Force => 0,
                    End::Overlap => 1,
                });
            }
        }
    }
    /// Reserve room for `n` more bytes.
    pub fn reserve(&mut self, n: usize) {
        self.buf.reserve(n);
    }

    /// The payload written so far, without a container (e.g. a [`Model`] as bytes).
    pub fn into_payload(self) -> Vec<u8> {
        self.buf
    }

    /// Frame the payload as a checkpoint of `kind` and write it atomically to `path`.
    pub fn save(self, path: &Path, kind: &[u8; 8]) -> Result<()> {
        let mut file = Vec::with_capacity(HEADER + self.buf.len() + TRAILER);
        file.extend_from_slice(MAGIC);
        file.extend_from_slice(kind);
        file.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        file.extend_from_slice(&0u32.to_le_bytes());
        file.extend_from_slice(&(self.buf.len() as u64).to_le_bytes());
        file.extend_from_slice(&self.buf);
        let crc = crc32fast::hash(&file);
        file.extend_from_slice(&crc.to_le_bytes());
        write_atomic(path, &file)
    }
}

fn io_err(what: &str, path: &Path, e: std::io::Error) -> Error {
    Error::Io(format!("{what} {}: {e}", path.display()))
}

/// Write `data` to `path` atomically (temporary file in the same directory, fsync, rename).
pub fn write_atomic(path: &Path, data: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| Error::Io(format!("not a file path: {}", path.display())))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp-{}", std::process::id()));
    let tmp = dir.join(tmp_name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp).map_err(|e| io_err("cannot create", &tmp, e))?;
        f.write_all(data)
            .map_err(|e| io_err("cannot write", &tmp, e))?;
        f.sync_all().map_err(|e| io_err("cannot sync", &tmp, e))?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(|e| io_err("cannot rename onto", path, e))?;
        // Make the rename itself durable (best effort: not every file system allows it).
        if let Ok(d) = std::fs::File::open(&dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn too_long() -> Error {
    Error::Checkpoint("a length field exceeds the file (a format defect or a crafted file)".into())
}

/// A verified payload being read.
pub struct Reader {
    buf: Vec<u8>,
    pos: usize,
}

impl Reader {
    /// Read `path` and verify it whole: magic, `kind`, version, length and CRC. Nothing is
    /// returned from a file that fails any check.
    pub fn open(path: &Path, kind: &[u8; 8]) -> Result<Reader> {
        let data = std::fs::read(path).map_err(|e| io_err("cannot read", path, e))?;
        Reader::from_bytes(data, kind)
    }

    /// As [`Reader::open`], from bytes in memory.
    pub fn from_bytes(data: Vec<u8>, kind: &[u8; 8]) -> Result<Reader> {
        let bad = |m: String| Err(Error::Checkpoint(m));
        if data.len() < 8 || &data[..8] != MAGIC {
            return bad("not a granulargas checkpoint (wrong magic bytes)".into());
        }
        if data.len() < HEADER + TRAILER {
            return bad(format!(
                "truncated: {} bytes, header incomplete",
                data.len()
            ));
        }
        if &data[8..16] != kind {
            return bad(format!(
                "written by another engine ({:?}), expected {:?}",
                String::from_utf8_lossy(&data[8..16]).trim_end_matches('\0'),
                String::from_utf8_lossy(kind).trim_end_matches('\0'),
            ));
        }
        let version = u32::from_le_bytes(data[16..20].try_into().unwrap());
        if version != FORMAT_VERSION {
            return bad(format!(
                "format version {version}; this granulargas reads version {FORMAT_VERSION}"
            ));
        }
        let len = u64::from_le_bytes(data[24..32].try_into().unwrap());
        let expected = ((HEADER + TRAILER) as u64).saturating_add(len);
        if (data.len() as u64) < expected {
            return bad(format!(
                "truncated: {} bytes of {expected} (was the run killed while copying it?)",
                data.len()
            ));
        }
        if (data.len() as u64) > expected {
            return bad(format!(
                "{} bytes where the header says {expected}",
                data.len()
            ));
        }
        let body = HEADER + usize::try_from(len).map_err(|_| too_long())?;
        let stored = u32::from_le_bytes(data[body..body + 4].try_into().unwrap());
        if crc32fast::hash(&data[..body]) != stored {
            return bad("corrupted: the CRC-32 does not match the contents".into());
        }
        let mut buf = data;
        buf.truncate(body);
        Ok(Reader { buf, pos: HEADER })
    }

    /// A reader of bare payload bytes (no container, nothing verified): the bytes of
    /// [`Writer::into_payload`].
    pub fn from_payload(buf: Vec<u8>) -> Reader {
        Reader { buf, pos: 0 }
    }

    fn take(&mut self, n: usize) -> Result<&[u8]> {
        // checked: a length field of a crafted file may be anything up to 2^64 − 1
        if self
            .pos
            .checked_add(n)
            .map_or(true, |end| end > self.buf.len())
        {
            return Err(too_long());
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    /// Read a u8.
    pub fn u8(&mut self) -> Result<u8> {
        Ok(self.take(1)?[0])
    }
    /// Read a u64.
    pub fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    /// Read an f64.
    pub fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    /// Read a length-prefixed byte string.
    pub fn bytes(&mut self) -> Result<Vec<u8>> {
        let n = usize::try_from(self.u64()?).map_err(|_| too_long())?;
        Ok(self.take(n)?.to_vec())
    }
    /// Read `n` f64s.
    pub fn f64s(&mut self, n: usize) -> Result<Vec<f64>> {
        let raw = self.take(n.checked_mul(8).ok_or_else(too_long)?)?;
        Ok(raw
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect())
    }
    /// Read `n` u32s.
    pub fn u32s(&mut self, n: usize) -> Result<Vec<u32>> {
        let raw = self.take(n.checked_mul(4).ok_or_else(too_long)?)?;
        Ok(raw
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect())
    }
    /// Read a [`Model`] written by [`Writer::model`] (its parameter unchecked: the caller
    /// validates the configuration).
    pub fn model(&mut self) -> Result<Model> {
        let kind = self.u8()?;
        let param = self.f64()?;
        let method = self.u8()?;
        let end = self.u8()?;
        let bad = |m: &str| Error::Checkpoint(m.to_string());
        Ok(match kind {
            0 => Model::Constant { epsilon: param },
            1 => Model::Viscoelastic {
                delta: param,
                method: match method {
                    0 => Method::Series,
                    1 => Method::Pade,
                    2 => Method::Exact,
                    _ => return Err(bad("unknown restitution method code")),
                },
                end: match end {
                    0 => End::Force,
                    1 => End::Overlap,
                    _ => return Err(bad("unknown end-condition code")),
                },
            },
            2 => {
                let t = LawTable::read(self)?;
                if t.max_error().to_bits() != param.to_bits() || method != 0 || end != 0 {
                    return Err(bad("a restitution table's header does not match it"));
                }
                Model::Table(Arc::new(t))
            }
            _ => return Err(bad("unknown restitution model code")),
        })
    }
    /// Whether the whole payload has been read (an optional trailing field follows if not).
    pub fn at_end(&self) -> bool {
        self.pos == self.buf.len()
    }
    /// Fail unless the whole payload was read.
    pub fn finish(self) -> Result<()> {
        if self.pos == self.buf.len() {
            Ok(())
        } else {
            Err(Error::Checkpoint(format!(
                "{} unread payload bytes (a format defect)",
                self.buf.len() - self.pos
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(dir: &Path) -> std::path::PathBuf {
        let p = dir.join("x.ckpt");
        let mut w = Writer::new();
        w.u64(42);
        w.f64(-0.0);
        w.bytes(b"hello");
        w.save(&p, b"TEST\0\0\0\0").unwrap();
        p
    }

    #[test]
    fn round_trip_and_refusals() {
        let dir = std::env::temp_dir().join(format!("gg-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = sample(&dir);
        let mut r = Reader::open(&p, b"TEST\0\0\0\0").unwrap();
        assert_eq!(r.u64().unwrap(), 42);
        assert_eq!(r.f64().unwrap().to_bits(), (-0.0f64).to_bits());
        assert_eq!(r.bytes().unwrap(), b"hello");
        r.finish().unwrap();
        let data = std::fs::read(&p).unwrap();
        let refuse = |d: Vec<u8>, kind: &[u8; 8], what: &str| {
            let e = Reader::from_bytes(d, kind).err().expect("must be refused");
            assert!(e.to_string().contains(what), "{e} lacks {what:?}");
        };
        refuse(data.clone(), b"DSMC\0\0\0\0", "another engine");
        for cut in [0, 5, 20, 40, data.len() - 1] {
            refuse(
                data[..cut].to_vec(),
                b"TEST\0\0\0\0",
                if cut < 8 { "magic" } else { "truncated" },
            );
        }
        for i in [33, 40, data.len() - 2] {
            let mut d = data.clone();
            d[i] ^= 0x10;
            refuse(d, b"TEST\0\0\0\0", "corrupted");
        }
        let mut d = data.clone();
        d[16] = 9;
        refuse(d, b"TEST\0\0\0\0", "format version 9");
        let mut d = data.clone();
        d.push(0);
        refuse(d, b"TEST\0\0\0\0", "header says");
        refuse(b"\x80\x04\x95 pickle".to_vec(), b"TEST\0\0\0\0", "magic");
        // a crafted file with a valid CRC whose inner length is huge: an error, no panic
        let mut w = Writer::new();
        w.u64(u64::MAX);
        let crafted = dir.join("crafted.ckpt");
        w.save(&crafted, b"TEST\0\0\0\0").unwrap();
        let mut r = Reader::open(&crafted, b"TEST\0\0\0\0").unwrap();
        assert!(r.bytes().unwrap_err().to_string().contains("exceeds"));
        let mut r = Reader::open(&crafted, b"TEST\0\0\0\0").unwrap();
        assert!(r.f64s(usize::MAX / 4).is_err());
        std::fs::remove_file(&crafted).unwrap();
        let mut d = data.clone();
        d[24..32].copy_from_slice(&u64::MAX.to_le_bytes());
        refuse(d, b"TEST\0\0\0\0", "truncated");
        // no temporary file is left behind
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
