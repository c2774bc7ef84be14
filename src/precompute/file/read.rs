//! Reading the precompute file: map it, decode the header and section table through
//! [`super::layout`]'s structs and check every byte of the framing (reserved fields, unused
//! shape dimensions, name padding, zero gaps, bounds, overlaps), then view the sections as
//! typed slices with no copy.

use super::layout::{align, DType, Elem, Header, RawEntry, RawHeader, SectionInfo, ALIGN, ENTRY_BYTES, FORMAT_VERSION, HEADER_BYTES, HEADER_HASH, MAGIC, MAX_RANK};
use crate::precompute::{LevelStats, TangentRule};
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::tables::{Level, Pooling, SurfaceTables, TAPS};
use glam::{DVec2, DVec3};
use memmap2::Mmap;
use std::path::{Path, PathBuf};

/// Ranges of one level's sections, resolved at open.
#[derive(Clone, Debug)]
struct LevelSecs {
    count: usize,
    corners: usize,
    tap_index: usize,
    tap_weight: Option<usize>,
    back_offsets: usize,
    back_slots: usize,
}

/// A precompute file, memory-mapped.
pub struct Precompute {
    path: PathBuf,
    map: Mmap,
    header: Header,
    sections: Vec<SectionInfo>,
    levels: Vec<LevelSecs>,
    poolings: Vec<[usize; 3]>,
    texel_pixel: usize,
}

fn bad(path: &Path, msg: impl Into<String>) -> Error {
    Error::input(path, format!("corrupt precompute file: {} (delete it to recompute)", msg.into()))
}

/// A NUL-padded text field: the bytes before the first NUL, as UTF-8, with only NULs after it
/// (None otherwise). Zero padding makes the field's bytes a function of the text alone.
fn text(field: &[u8]) -> Option<String> {
    let end = field.iter().position(|&c| c == 0).unwrap_or(field.len());
    if field[end..].iter().any(|&c| c != 0) {
        return None;
    }
    std::str::from_utf8(&field[..end]).ok().map(str::to_string)
}

/// The bytes no section holds are zero, and no two sections share a byte: the gap between
/// the section table and the payload (which neither hash covers), the padding between
/// sections in offset order, and the tail, which ends at the first multiple of 64 after the
/// last section (the file size). Sections of zero bytes hold nothing and overlap nothing.
fn check_gaps(b: &[u8], header_bytes: usize, sections: &[SectionInfo]) -> std::result::Result<(), String> {
    let zero = |r: std::ops::Range<usize>, what: &str| match b[r.clone()].iter().position(|&c| c != 0) {
        Some(k) => Err(format!("non-zero byte at {} in the {what}", r.start + k)),
        None => Ok(()),
    };
    let payload = align(header_bytes);
    zero(header_bytes..payload, "gap between the section table and the payload")?;
    let mut order: Vec<&SectionInfo> = sections.iter().filter(|s| s.nbytes > 0).collect();
    order.sort_by_key(|s| (s.offset, s.nbytes));
    let mut end = payload;
    let mut last: Option<&SectionInfo> = None;
    for s in order {
        let start = s.offset as usize;
        if start < end {
            let prev = last.map_or("the section table", |p| p.name.as_str());
            return Err(format!("sections {prev} and {} overlap", s.name));
        }
        zero(end..start, "padding between sections")?;
        end = start + s.nbytes as usize;
        last = Some(s);
    }
    if align(end) != b.len() {
        return Err(format!("file is {} bytes, the padded end of the last section is {}", b.len(), align(end)));
    }
    zero(end..b.len(), "padding after the last section")
}

impl Precompute {
    /// Map a file and check everything: header, section table, payload hash and the tables'
    /// consistency. What synth calls.
    pub fn open(path: &Path) -> Result<Precompute> {
        Self::open_with(path, &crate::limits::Limits::from_env()?)
    }

    /// [`Precompute::open`] with explicit limits. After the hash, every invariant the engines
    /// and the writers rely on is checked in one linear pass (see [`crate::precompute::invariants`]).
    pub fn open_with(path: &Path, limits: &crate::limits::Limits) -> Result<Precompute> {
        let p = Self::open_unverified(path)?;
        p.verify_hash()?;
        p.check_invariants(limits)?;
        p.release_pages();
        Ok(p)
    }

    /// Give back this process's resident pages of the mapping: the open-time hash touched every
    /// byte (2 GB at 2048²), but a reader reads only some sections again, and only those should
    /// count in its memory. The mapping is read-only and shared, so later reads fault the same
    /// bytes back in (from the page cache). Best effort: without `madvise` the pages just stay.
    pub fn release_pages(&self) {
        #[cfg(unix)]
        // SAFETY: MADV_DONTNEED on a read-only shared file mapping only drops page-table
        // entries; the contents seen afterwards are the file's, unchanged (cache files are
        // never modified in place, see `open_unverified`).
        let _ = unsafe { self.map.unchecked_advise(memmap2::UncheckedAdvice::DontNeed) };
    }

    /// The invariant checks of [`Precompute::open`] without the hash (what `open` adds after
    /// verifying it; public so that the benchmark can time it alone).
    pub fn check_invariants(&self, limits: &crate::limits::Limits) -> Result<()> {
        let path = &self.path;
        crate::precompute::invariants::check_dimensions(self, limits).map_err(|m| bad(path, m))?;
        self.tables().validate().map_err(|e| bad(path, e.to_string().trim_start_matches("internal error: ").to_string()))?;
        crate::precompute::invariants::check_sections(self).map_err(|m| bad(path, m))?;
        Ok(())
    }

    /// Map a file checking only the header, the section table (sizes, bounds, types) and the
    /// framing (reserved fields, unused dimensions, padding, gaps, overlaps):
    /// all views are in bounds, but the payload is not hashed and the tables not cross-checked.
    /// For a fast summary (`inspect`).
    pub fn open_unverified(path: &Path) -> Result<Precompute> {
        let f = std::fs::File::open(path).map_err(|e| Error::input(path, format!("cannot open: {e}")))?;
        let len = f.metadata().map_err(|e| Error::io(path, e))?.len() as usize;
        if len < HEADER_BYTES {
            return Err(bad(path, format!("truncated: {len} bytes, less than the {HEADER_BYTES}-byte header")));
        }
        // SAFETY: cache files are written once (atomic rename) and never modified in place;
        // all reads below are bounds-checked against the mapping's length.
        let map = unsafe { Mmap::map(&f) }.map_err(|e| Error::io(path, e))?;
        if cfg!(target_endian = "big") {
            return Err(Error::input(path, "precompute files are little-endian; this machine is big-endian"));
        }
        let b = &map[..];
        let raw: RawHeader = bytemuck::pod_read_unaligned(&b[..HEADER_BYTES]);
        if &raw.magic != MAGIC {
            return Err(Error::input(path, "not a surftex precompute file (bad magic)"));
        }
        let version = raw.version;
        if version != FORMAT_VERSION {
            return Err(Error::input(
                path,
                format!("precompute format version {version}, this build reads version {FORMAT_VERSION} (rerun precompute)"),
            ));
        }
        let header_bytes = raw.header_bytes as usize;
        let count = raw.sections as usize;
        if count > 100_000 || header_bytes != HEADER_BYTES + count * ENTRY_BYTES || align(header_bytes) > len {
            return Err(bad(path, "section table does not fit"));
        }
        let mut hh = b[..header_bytes].to_vec();
        hh[HEADER_HASH].fill(0);
        if blake3::hash(&hh).as_bytes() != &raw.header_hash {
            return Err(bad(path, "header checksum mismatch"));
        }
        let file_bytes = raw.file_bytes;
        if file_bytes != len as u64 {
            return Err(bad(path, format!("truncated or extended: {len} bytes, header says {file_bytes}")));
        }
        if raw.reserved0 != 0 || raw.reserved1 != [0; 16] {
            return Err(bad(path, "header reserved field not zero"));
        }
        let tangents = TangentRule::from_code(raw.tangents).ok_or_else(|| bad(path, "unknown tangent rule"))?;
        let header = Header {
            version,
            header_bytes: header_bytes as u32,
            sections: count as u32,
            tangents,
            width: raw.width,
            height: raw.height,
            levels: raw.levels,
            file_bytes,
            key: text(&raw.key).ok_or_else(|| bad(path, "key: not NUL-padded text"))?,
            upstream: text(&raw.upstream).ok_or_else(|| bad(path, "upstream key: not NUL-padded text"))?,
            payload_hash: raw.payload_hash,
        };
        let mut sections = Vec::with_capacity(count);
        for i in 0..count {
            let o = HEADER_BYTES + i * ENTRY_BYTES;
            let e: RawEntry = bytemuck::pod_read_unaligned(&b[o..o + ENTRY_BYTES]);
            let name = text(&e.name).ok_or_else(|| bad(path, format!("section {i}: name not NUL-padded text")))?;
            let dtype = DType::from_code(e.dtype).ok_or_else(|| bad(path, format!("section {name}: unknown type")))?;
            let rank = e.rank as usize;
            if rank == 0 || rank > MAX_RANK {
                return Err(bad(path, format!("section {name}: rank {rank}")));
            }
            if e.shape[rank..].iter().any(|&x| x != 0) {
                return Err(bad(path, format!("section {name}: unused shape dimension not zero")));
            }
            if e.reserved != 0 {
                return Err(bad(path, format!("section {name}: reserved field not zero")));
            }
            let shape = e.shape[..rank].to_vec();
            let (offset, nbytes) = (e.offset, e.nbytes);
            let elems = shape.iter().try_fold(1u64, |a, &x| a.checked_mul(x));
            let ok = elems.and_then(|e| e.checked_mul(dtype.size() as u64)) == Some(nbytes)
                && offset % ALIGN as u64 == 0
                && offset >= header_bytes as u64
                && offset.checked_add(nbytes).is_some_and(|end| end <= len as u64);
            if !ok {
                return Err(bad(path, format!("section {name}: bad shape, offset or size")));
            }
            sections.push(SectionInfo { name, dtype, shape, offset, nbytes });
        }
        check_gaps(b, header_bytes, &sections).map_err(|m| bad(path, m))?;
        let mut p = Precompute { path: path.to_path_buf(), map, header, sections, levels: Vec::new(), poolings: Vec::new(), texel_pixel: 0 };
        p.resolve()?;
        Ok(p)
    }

    /// Find the sections the tables need and check their types and shapes against each other.
    fn resolve(&mut self) -> Result<()> {
        let path = self.path.clone();
        let l = self.header.levels as usize;
        if l == 0 || l > 64 {
            return Err(bad(&path, format!("{l} levels")));
        }
        let need = |p: &Self, name: &str, dtype: DType, rank: usize| -> Result<usize> {
            let i = p.find(name).ok_or_else(|| bad(&path, format!("missing section {name}")))?;
            let s = &p.sections[i];
            if s.dtype != dtype || s.shape.len() != rank {
                return Err(bad(&path, format!("section {name}: wrong type or rank")));
            }
            Ok(i)
        };
        self.texel_pixel = need(self, "texel_pixel", DType::U32, 2)?;
        if self.sections[self.texel_pixel].shape[1] != 2 {
            return Err(bad(&path, "texel_pixel: wrong shape"));
        }
        for i in 0..l {
            let ti = need(self, &format!("level{i}_tap_index"), DType::U32, 3)?;
            let sh = self.sections[ti].shape.clone();
            if sh[1] != TAPS as u64 || sh[2] == 0 {
                return Err(bad(&path, format!("level{i}_tap_index: wrong shape")));
            }
            let tap_weight = match self.find(&format!("level{i}_tap_weight")) {
                Some(_) => {
                    let w = need(self, &format!("level{i}_tap_weight"), DType::F32, 3)?;
                    if self.sections[w].shape != sh {
                        return Err(bad(&path, format!("level{i}_tap_weight: wrong shape")));
                    }
                    Some(w)
                }
                None => None,
            };
            let lv = LevelSecs {
                count: sh[0] as usize,
                corners: sh[2] as usize,
                tap_index: ti,
                tap_weight,
                back_offsets: need(self, &format!("level{i}_back_offsets"), DType::U32, 1)?,
                back_slots: need(self, &format!("level{i}_back_slots"), DType::U32, 1)?,
            };
            self.levels.push(lv);
        }
        for i in 0..l - 1 {
            let o = need(self, &format!("pool{i}_offsets"), DType::U32, 1)?;
            let m = need(self, &format!("pool{i}_members"), DType::U32, 1)?;
            let g = need(self, &format!("pool{i}_group_of"), DType::U32, 1)?;
            self.poolings.push([o, m, g]);
        }
        for name in ["mesh_positions", "mesh_uvs"] {
            need(self, name, DType::F64, 2)?;
        }
        for name in ["mesh_triangles", "mesh_uv_triangles"] {
            need(self, name, DType::U32, 2)?;
        }
        let (pos, tri, uvs, uvt) = (
            self.info("mesh_positions").unwrap().shape.clone(),
            self.info("mesh_triangles").unwrap().shape.clone(),
            self.info("mesh_uvs").unwrap().shape.clone(),
            self.info("mesh_uv_triangles").unwrap().shape.clone(),
        );
        if pos[1] != 3 || tri[1] != 3 || uvs[1] != 2 || uvt[1] != 3 || uvt[0] != tri[0] {
            return Err(bad(&path, "mesh sections: wrong shapes"));
        }
        let (np, nu) = (pos[0], uvs[0]);
        if self.slice::<u32>(self.find("mesh_triangles").unwrap()).iter().any(|&i| i as u64 >= np)
            || self.slice::<u32>(self.find("mesh_uv_triangles").unwrap()).iter().any(|&i| i as u64 >= nu)
        {
            return Err(bad(&path, "mesh index out of range"));
        }
        Ok(())
    }

    fn find(&self, name: &str) -> Option<usize> {
        self.sections.iter().position(|s| s.name == name)
    }

    fn slice<T: Elem>(&self, i: usize) -> &[T] {
        let s = &self.sections[i];
        let bytes = &self.map[s.offset as usize..(s.offset + s.nbytes) as usize];
        // Offsets are 64-aligned in a page-aligned mapping and sizes checked at open, so this
        // cast cannot fail; an empty slice is returned rather than panicking if it ever did.
        bytemuck::try_cast_slice(bytes).unwrap_or(&[])
    }

    pub fn header(&self) -> &Header {
        &self.header
    }
    pub fn path(&self) -> &Path {
        &self.path
    }
    pub fn section_infos(&self) -> &[SectionInfo] {
        &self.sections
    }
    pub fn info(&self, name: &str) -> Option<&SectionInfo> {
        self.find(name).map(|i| &self.sections[i])
    }
    /// A section viewed as `T` (its stored type must be `T`).
    pub fn get<T: Elem>(&self, name: &str) -> Result<&[T]> {
        let i = self.find(name).ok_or_else(|| bad(&self.path, format!("missing section {name}")))?;
        if self.sections[i].dtype != T::DTYPE {
            return Err(bad(&self.path, format!("section {name} is {}, not {}", self.sections[i].dtype.name(), T::DTYPE.name())));
        }
        Ok(self.slice(i))
    }
    /// Raw bytes of a section.
    pub fn bytes(&self, name: &str) -> Option<&[u8]> {
        let s = self.info(name)?;
        Some(&self.map[s.offset as usize..(s.offset + s.nbytes) as usize])
    }

    /// Re-hash the payload and compare with the stored hash.
    pub fn verify_hash(&self) -> Result<()> {
        let start = align(self.header.header_bytes as usize);
        let mut h = blake3::Hasher::new();
        h.update_rayon(&self.map[start..]);
        if h.finalize().as_bytes() != &self.header.payload_hash {
            return Err(bad(&self.path, "payload hash mismatch"));
        }
        Ok(())
    }

    /// Zero-copy view of the tables.
    pub fn tables(&self) -> SurfaceTables<'_> {
        let levels = self
            .levels
            .iter()
            .map(|l| Level {
                count: l.count,
                corners: l.corners,
                tap_index: self.slice(l.tap_index),
                tap_weight: l.tap_weight.map(|w| self.slice(w)),
                back_offsets: self.slice(l.back_offsets),
                back_slots: self.slice(l.back_slots),
            })
            .collect();
        let poolings = self
            .poolings
            .iter()
            .map(|&[o, m, g]| Pooling { offsets: self.slice(o), members: self.slice(m), group_of: self.slice(g) })
            .collect();
        SurfaceTables {
            width: self.header.width,
            height: self.header.height,
            texel_pixel: bytemuck::try_cast_slice(self.slice::<u32>(self.texel_pixel)).unwrap_or(&[]),
            levels,
            poolings,
        }
    }

    /// The unwrapped mesh the tables were computed on, in the input's own coordinates, UVs
    /// included (for writing the textured GLB).
    pub fn mesh(&self) -> Mesh {
        let f64s = |n: &str| self.find(n).map(|i| self.slice::<f64>(i)).unwrap_or(&[]);
        let u32s = |n: &str| self.find(n).map(|i| self.slice::<u32>(i)).unwrap_or(&[]);
        Mesh {
            positions: f64s("mesh_positions").chunks_exact(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect(),
            triangles: u32s("mesh_triangles").chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            uvs: f64s("mesh_uvs").chunks_exact(2).map(|c| DVec2::new(c[0], c[1])).collect(),
            uv_triangles: u32s("mesh_uv_triangles").chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        }
    }

    pub fn key(&self) -> &str {
        &self.header.key
    }

    /// Per-level statistics (empty if the section is missing or malformed).
    pub fn stats(&self) -> Vec<LevelStats> {
        let k = LevelStats::FIELDS.len();
        match self.get::<u64>("stats") {
            Ok(s) if s.len() == k * self.header.levels as usize => s.chunks_exact(k).map(LevelStats::from_array).collect(),
            _ => Vec::new(),
        }
    }

    /// The `meta` JSON object.
    pub fn meta(&self) -> serde_json::Value {
        self.bytes("meta").and_then(|b| serde_json::from_slice(b).ok()).unwrap_or(serde_json::Value::Null)
    }
}
