//! The precompute file: a fixed 256-byte header, a section table, then each array as raw
//! little-endian POD data aligned to 64 bytes. Readers map it (memmap2) and view sections as
//! typed slices with no copy. The layout is documented in `docs/precompute-format.md`.
//!
//! Safety of the mapping: cache files are written atomically (temp file + rename) and never
//! modified in place, so the mapped bytes do not change under the reader. Every offset, size,
//! type and index is checked before a slice is handed out, so a corrupt or truncated file is an
//! error, never a panic or out-of-bounds read.

use super::{Computed, LevelStats, Params, TangentRule};
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::tables::{Level, Pooling, SurfaceTables, CORNERS, TAPS};
use glam::{DVec2, DVec3};
use memmap2::Mmap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// First bytes of every precompute file.
pub const MAGIC: &[u8; 8] = b"SURFTEXP";
/// Bumped whenever the layout or the meaning of any section changes (it is part of the key).
pub const FORMAT_VERSION: u32 = 3;
pub const HEADER_BYTES: usize = 256;
pub const ENTRY_BYTES: usize = 96;
pub const ALIGN: usize = 64;
const NAME_BYTES: usize = 40;
const MAX_RANK: usize = 3;

/// Element type of a section.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DType {
    U8 = 0,
    U32 = 1,
    F32 = 2,
    F64 = 3,
    U64 = 4,
}

impl DType {
    pub fn size(self) -> usize {
        match self {
            DType::U8 => 1,
            DType::U32 | DType::F32 => 4,
            DType::F64 | DType::U64 => 8,
        }
    }
    fn from_code(c: u32) -> Option<DType> {
        Some(match c {
            0 => DType::U8,
            1 => DType::U32,
            2 => DType::F32,
            3 => DType::F64,
            4 => DType::U64,
            _ => return None,
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            DType::U8 => "u8",
            DType::U32 => "u32",
            DType::F32 => "f32",
            DType::F64 => "f64",
            DType::U64 => "u64",
        }
    }
    /// NumPy dtype string.
    pub fn numpy(self) -> &'static str {
        match self {
            DType::U8 => "|u1",
            DType::U32 => "<u4",
            DType::F32 => "<f4",
            DType::F64 => "<f8",
            DType::U64 => "<u8",
        }
    }
}

/// A type a section may be viewed as.
pub trait Elem: bytemuck::Pod {
    const DTYPE: DType;
}
impl Elem for u8 {
    const DTYPE: DType = DType::U8;
}
impl Elem for u32 {
    const DTYPE: DType = DType::U32;
}
impl Elem for f32 {
    const DTYPE: DType = DType::F32;
}
impl Elem for f64 {
    const DTYPE: DType = DType::F64;
}
impl Elem for u64 {
    const DTYPE: DType = DType::U64;
}

/// One row of the section table.
#[derive(Clone, Debug, PartialEq)]
pub struct SectionInfo {
    pub name: String,
    pub dtype: DType,
    pub shape: Vec<u64>,
    pub offset: u64,
    pub nbytes: u64,
}

/// The fixed header.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    pub version: u32,
    pub header_bytes: u32,
    pub sections: u32,
    pub tangents: TangentRule,
    pub width: u32,
    pub height: u32,
    pub levels: u32,
    pub file_bytes: u64,
    pub key: String,
    pub upstream: String,
    pub payload_hash: [u8; 32],
}

enum Data<'a> {
    Borrowed(&'a [u8]),
    U8(Vec<u8>),
    U32(Vec<u32>),
    U64(Vec<u64>),
    F32(Vec<f32>),
    F64(Vec<f64>),
}

struct Out<'a> {
    name: String,
    dtype: DType,
    shape: Vec<u64>,
    data: Data<'a>,
}

impl Out<'_> {
    fn bytes(&self) -> &[u8] {
        match &self.data {
            Data::Borrowed(b) => b,
            Data::U8(v) => v,
            Data::U32(v) => bytemuck::cast_slice(v),
            Data::U64(v) => bytemuck::cast_slice(v),
            Data::F32(v) => bytemuck::cast_slice(v),
            Data::F64(v) => bytemuck::cast_slice(v),
        }
    }
}

fn borrowed<'a, T: Elem>(name: impl Into<String>, shape: &[usize], v: &'a [T]) -> Out<'a> {
    Out { name: name.into(), dtype: T::DTYPE, shape: shape.iter().map(|&s| s as u64).collect(), data: Data::Borrowed(bytemuck::cast_slice(v)) }
}

/// Types that own their section's storage without a copy.
trait IntoData: Elem {
    fn data(v: Vec<Self>) -> Data<'static>;
}
impl IntoData for u8 {
    fn data(v: Vec<Self>) -> Data<'static> {
        Data::U8(v)
    }
}
impl IntoData for u32 {
    fn data(v: Vec<Self>) -> Data<'static> {
        Data::U32(v)
    }
}
impl IntoData for u64 {
    fn data(v: Vec<Self>) -> Data<'static> {
        Data::U64(v)
    }
}
impl IntoData for f32 {
    fn data(v: Vec<Self>) -> Data<'static> {
        Data::F32(v)
    }
}
impl IntoData for f64 {
    fn data(v: Vec<Self>) -> Data<'static> {
        Data::F64(v)
    }
}

fn owned<T: IntoData>(name: impl Into<String>, shape: &[usize], v: Vec<T>) -> Out<'static> {
    Out { name: name.into(), dtype: T::DTYPE, shape: shape.iter().map(|&s| s as u64).collect(), data: T::data(v) }
}

fn align(x: usize) -> usize {
    x.div_ceil(ALIGN) * ALIGN
}

/// Metadata (a JSON object in the `meta` section): what a human or a Python reader wants
/// without decoding the arrays.
pub fn meta_json(key: &str, upstream: &str, params: &Params, c: &Computed) -> serde_json::Value {
    serde_json::json!({
        "format_version": FORMAT_VERSION,
        "key": key,
        "upstream": upstream,
        "width": params.width,
        "height": params.height,
        "levels": params.levels,
        "tangents": params.tangents.spec(),
        "tangent_rule": params.tangents.name(),
        "tangent_direction": match params.tangents { TangentRule::Direction(d) => serde_json::json!(d), _ => serde_json::Value::Null },
        "tangent_curvature_weight": match params.tangents { TangentRule::Smooth { curvature_weight } => serde_json::json!(curvature_weight), _ => serde_json::Value::Null },
        "tangent_field": c.tangent_report,
        "tangent_w": [1.0, 0.0, 0.0],
        "tangent_w_alt": [0.0, 1.0, 0.0],
        "texel_size": c.texel_size,
        "tap_direction": "dx*T - dy*B, taps row-major over (dy, dx) in {-1,0,1}^2, centre 4",
        "failed_tap_replacement": "mirrored tap (8 - k) if it succeeded, else the centre",
        "deeper_samples": super::deeper::SAMPLES,
        "stats_fields": LevelStats::FIELDS,
        "stats": c.stats.iter().map(|s| s.to_array()).collect::<Vec<_>>(),
        "border_rule": match c.border_rule { super::texels::BorderRule::Continue => "continue", super::texels::BorderRule::Clamp => "clamp" },
        "border_texels": c.border.border,
        "border_stopped": c.border.stopped,
        "gutter_rings": super::gutter::RINGS,
        "gutter_pixels": c.gutter.pixel.len(),
    })
}

fn sections<'a>(key: &str, upstream: &str, params: &Params, c: &'a Computed) -> Vec<Out<'a>> {
    let t = &c.tables;
    let n = t.texel_pixel.len();
    let l = t.levels.len();
    let mut v = Vec::new();
    let meta = serde_json::to_vec(&meta_json(key, upstream, params, c)).unwrap_or_default();
    v.push(owned("meta", &[meta.len()], meta));
    v.push(owned("stats", &[l, LevelStats::FIELDS.len()], c.stats.iter().flat_map(|s| s.to_array()).collect::<Vec<u64>>()));
    v.push(borrowed("texel_size", &[l], &c.texel_size));
    let m = &c.mesh;
    v.push(owned("mesh_positions", &[m.positions.len(), 3], m.positions.iter().flat_map(|p| p.to_array()).collect::<Vec<f64>>()));
    v.push(borrowed("mesh_triangles", &[m.triangles.len(), 3], bytemuck::cast_slice::<[u32; 3], u32>(&m.triangles)));
    v.push(owned("mesh_uvs", &[m.uvs.len(), 2], m.uvs.iter().flat_map(|p| p.to_array()).collect::<Vec<f64>>()));
    v.push(borrowed("mesh_uv_triangles", &[m.uv_triangles.len(), 3], bytemuck::cast_slice::<[u32; 3], u32>(&m.uv_triangles)));
    v.push(borrowed("mesh_face_chart", &[m.triangles.len()], &c.face_chart));
    v.push(borrowed("texel_pixel", &[n, 2], bytemuck::cast_slice::<[u32; 2], u32>(&t.texel_pixel)));
    v.push(owned("texel_triangle", &[n], c.texel_point.iter().map(|p| p.face).collect::<Vec<u32>>()));
    v.push(owned("texel_barycentric", &[n, 3], c.texel_point.iter().flat_map(|p| p.bary).collect::<Vec<f64>>()));
    v.push(owned("texel_position", &[n, 3], c.texel_position.iter().flat_map(|p| p.to_array()).collect::<Vec<f64>>()));
    v.push(owned("texel_frame", &[n, 3, 3], c.texel_frame.iter().flat_map(|f| f.iter().flat_map(|r| r.to_array().map(|x| x as f32))).collect::<Vec<f32>>()));
    v.push(borrowed("level0_landing", &[n, TAPS - 1, 3], bytemuck::cast_slice::<[f32; 3], f32>(&c.level0_landing)));
    let g = c.gutter.pixel.len();
    v.push(borrowed("gutter_pixel", &[g, 2], bytemuck::cast_slice::<[u32; 2], u32>(&c.gutter.pixel)));
    v.push(borrowed("gutter_tap_index", &[g, CORNERS], bytemuck::cast_slice::<[u32; CORNERS], u32>(&c.gutter.index)));
    v.push(borrowed("gutter_tap_weight", &[g, CORNERS], bytemuck::cast_slice::<[f32; CORNERS], f32>(&c.gutter.weight)));
    for (i, lv) in t.levels.iter().enumerate() {
        let shape = [lv.count, TAPS, lv.corners];
        v.push(borrowed(format!("level{i}_tap_index"), &shape, &lv.tap_index));
        if let Some(w) = &lv.tap_weight {
            v.push(borrowed(format!("level{i}_tap_weight"), &shape, w));
        }
        v.push(borrowed(format!("level{i}_back_offsets"), &[lv.back_offsets.len()], &lv.back_offsets));
        v.push(borrowed(format!("level{i}_back_slots"), &[lv.back_slots.len()], &lv.back_slots));
        let g = &c.graphs[i];
        v.push(borrowed(format!("level{i}_graph_offsets"), &[g.offsets.len()], &g.offsets));
        v.push(borrowed(format!("level{i}_graph_neighbours"), &[g.neighbours.len()], &g.neighbours));
        v.push(borrowed(format!("level{i}_representative"), &[c.representative[i].len()], &c.representative[i]));
    }
    for (i, p) in t.poolings.iter().enumerate() {
        v.push(borrowed(format!("pool{i}_offsets"), &[p.offsets.len()], &p.offsets));
        v.push(borrowed(format!("pool{i}_members"), &[p.members.len()], &p.members));
        v.push(borrowed(format!("pool{i}_group_of"), &[p.group_of.len()], &p.group_of));
    }
    v
}

fn put_str(buf: &mut [u8], s: &str) {
    let b = s.as_bytes();
    let k = b.len().min(buf.len());
    buf[..k].copy_from_slice(&b[..k]);
}

/// Write `c` to `dest` atomically.
pub fn write(dest: &Path, key: &str, upstream: &str, params: &Params, c: &Computed) -> Result<PathBuf> {
    let secs = sections(key, upstream, params, c);
    let table_end = HEADER_BYTES + secs.len() * ENTRY_BYTES;
    let payload_start = align(table_end);
    let mut offsets = Vec::with_capacity(secs.len());
    let mut at = payload_start;
    for s in &secs {
        offsets.push(at);
        at = align(at + s.bytes().len());
    }
    let file_bytes = at;
    // Payload hash over exactly the bytes written after the header (padding included).
    let zeros = [0u8; ALIGN];
    let mut hasher = blake3::Hasher::new();
    let mut pos = payload_start;
    for (s, &off) in secs.iter().zip(&offsets) {
        hasher.update(&zeros[..off - pos]);
        hasher.update_rayon(s.bytes());
        pos = off + s.bytes().len();
    }
    hasher.update(&zeros[..file_bytes - pos]);
    let payload_hash = *hasher.finalize().as_bytes();

    let mut head = vec![0u8; payload_start];
    head[0..8].copy_from_slice(MAGIC);
    head[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
    head[12..16].copy_from_slice(&(table_end as u32).to_le_bytes());
    head[16..20].copy_from_slice(&(secs.len() as u32).to_le_bytes());
    head[20..24].copy_from_slice(&params.tangents.code().to_le_bytes());
    head[24..28].copy_from_slice(&params.width.to_le_bytes());
    head[28..32].copy_from_slice(&params.height.to_le_bytes());
    head[32..36].copy_from_slice(&(params.levels as u32).to_le_bytes());
    head[40..48].copy_from_slice(&(file_bytes as u64).to_le_bytes());
    put_str(&mut head[48..112], key);
    put_str(&mut head[112..176], upstream);
    head[176..208].copy_from_slice(&payload_hash);
    for (i, (s, &off)) in secs.iter().zip(&offsets).enumerate() {
        let e = &mut head[HEADER_BYTES + i * ENTRY_BYTES..HEADER_BYTES + (i + 1) * ENTRY_BYTES];
        put_str(&mut e[..NAME_BYTES], &s.name);
        e[40..44].copy_from_slice(&(s.dtype as u32).to_le_bytes());
        e[44..48].copy_from_slice(&(s.shape.len() as u32).to_le_bytes());
        for (d, &x) in s.shape.iter().enumerate() {
            e[48 + 8 * d..56 + 8 * d].copy_from_slice(&x.to_le_bytes());
        }
        e[72..80].copy_from_slice(&(off as u64).to_le_bytes());
        e[80..88].copy_from_slice(&(s.bytes().len() as u64).to_le_bytes());
    }
    let header_hash = *blake3::hash(&head[..table_end]).as_bytes();
    head[208..240].copy_from_slice(&header_hash);

    crate::atomic::write_with(dest, |w: &mut dyn Write| {
        w.write_all(&head)?;
        let mut pos = payload_start;
        for (s, &off) in secs.iter().zip(&offsets) {
            w.write_all(&zeros[..off - pos])?;
            w.write_all(s.bytes())?;
            pos = off + s.bytes().len();
        }
        w.write_all(&zeros[..file_bytes - pos])
    })
}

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

impl Precompute {
    /// Map a file and check everything: header, section table, payload hash and the tables'
    /// consistency. What synth calls.
    pub fn open(path: &Path) -> Result<Precompute> {
        Self::open_with(path, &crate::limits::Limits::from_env()?)
    }

    /// [`Precompute::open`] with explicit limits. After the hash, every invariant the engines
    /// and the writers rely on is checked in one linear pass (see [`super::invariants`]).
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
        super::invariants::check_dimensions(self, limits).map_err(|m| bad(path, m))?;
        self.tables().validate().map_err(|e| bad(path, e.to_string().trim_start_matches("internal error: ").to_string()))?;
        super::invariants::check_sections(self).map_err(|m| bad(path, m))?;
        Ok(())
    }

    /// Map a file checking only the header and the section table (sizes, bounds, types): all
    /// views are in bounds, but the payload is not hashed and the tables not cross-checked.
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
        if &b[0..8] != MAGIC {
            return Err(Error::input(path, "not a surftex precompute file (bad magic)"));
        }
        let u32_at = |o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
        let u64_at = |o: usize| u64::from_le_bytes(b[o..o + 8].try_into().unwrap());
        let version = u32_at(8);
        if version != FORMAT_VERSION {
            return Err(Error::input(
                path,
                format!("precompute format version {version}, this build reads version {FORMAT_VERSION} (rerun precompute)"),
            ));
        }
        let header_bytes = u32_at(12) as usize;
        let count = u32_at(16) as usize;
        if count > 100_000 || header_bytes != HEADER_BYTES + count * ENTRY_BYTES || align(header_bytes) > len {
            return Err(bad(path, "section table does not fit"));
        }
        let mut hh = b[..header_bytes].to_vec();
        hh[208..240].fill(0);
        if blake3::hash(&hh).as_bytes() != &b[208..240] {
            return Err(bad(path, "header checksum mismatch"));
        }
        let file_bytes = u64_at(40);
        if file_bytes != len as u64 {
            return Err(bad(path, format!("truncated or extended: {len} bytes, header says {file_bytes}")));
        }
        let text = |r: std::ops::Range<usize>| -> Result<String> {
            let s = &b[r];
            let end = s.iter().position(|&c| c == 0).unwrap_or(s.len());
            std::str::from_utf8(&s[..end]).map(str::to_string).map_err(|_| bad(path, "non-text name"))
        };
        let tangents = TangentRule::from_code(u32_at(20)).ok_or_else(|| bad(path, "unknown tangent rule"))?;
        let header = Header {
            version,
            header_bytes: header_bytes as u32,
            sections: count as u32,
            tangents,
            width: u32_at(24),
            height: u32_at(28),
            levels: u32_at(32),
            file_bytes,
            key: text(48..112)?,
            upstream: text(112..176)?,
            payload_hash: b[176..208].try_into().unwrap(),
        };
        let mut sections = Vec::with_capacity(count);
        for i in 0..count {
            let o = HEADER_BYTES + i * ENTRY_BYTES;
            let name = text(o..o + NAME_BYTES)?;
            let dtype = DType::from_code(u32_at(o + 40)).ok_or_else(|| bad(path, format!("section {name}: unknown type")))?;
            let rank = u32_at(o + 44) as usize;
            if rank == 0 || rank > MAX_RANK {
                return Err(bad(path, format!("section {name}: rank {rank}")));
            }
            let shape: Vec<u64> = (0..rank).map(|d| u64_at(o + 48 + 8 * d)).collect();
            let offset = u64_at(o + 72);
            let nbytes = u64_at(o + 80);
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

/// Recompute both hashes of a precompute file's bytes in place (header checksum, payload
/// hash), as a tool that edits a file would. For tests and fuzzing: a resealed file passes the
/// framing checks, so only the invariant checks of [`Precompute::open`] stand between its
/// content and the engines. Bytes too short or with an impossible section table are left as
/// they are.
pub fn reseal(bytes: &mut [u8]) {
    if bytes.len() < HEADER_BYTES {
        return;
    }
    let header_bytes = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    if header_bytes < HEADER_BYTES || align(header_bytes) > bytes.len() {
        return;
    }
    let mut h = blake3::Hasher::new();
    h.update(&bytes[align(header_bytes)..]);
    let payload = *h.finalize().as_bytes();
    bytes[176..208].copy_from_slice(&payload);
    bytes[208..240].fill(0);
    let header_hash = *blake3::hash(&bytes[..header_bytes]).as_bytes();
    bytes[208..240].copy_from_slice(&header_hash);
}
