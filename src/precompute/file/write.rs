//! Writing the precompute file: the sections in their order, laid out at 64-byte offsets, the
//! header and section table filled in through [`super::layout`]'s structs, both hashes, one
//! atomic write.

use super::layout::{align, put_str, DType, Elem, RawEntry, RawHeader, ALIGN, ENTRY_BYTES, FORMAT_VERSION, HEADER_BYTES, HEADER_HASH, MAGIC};
use bytemuck::Zeroable;
use crate::precompute::{Computed, LevelStats, Params, TangentRule};
use crate::error::Result;
use crate::tables::{CORNERS, TAPS};
use std::io::SeekFrom;
use std::path::{Path, PathBuf};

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
        "deeper_samples": crate::precompute::deeper::SAMPLES,
        "stats_fields": LevelStats::FIELDS,
        "stats": c.stats.iter().map(|s| s.to_array()).collect::<Vec<_>>(),
        "border_rule": match c.border_rule { crate::precompute::texels::BorderRule::Continue => "continue", crate::precompute::texels::BorderRule::Clamp => "clamp" },
        "border_texels": c.border.border,
        "border_stopped": c.border.stopped,
        "gutter_rings": crate::precompute::gutter::RINGS,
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
    // glam's vectors are plain #[repr(C)] f64s (x, y[, z]): their slices are the sections' bytes.
    v.push(borrowed("mesh_positions", &[m.positions.len(), 3], bytemuck::cast_slice::<glam::DVec3, f64>(&m.positions)));
    v.push(borrowed("mesh_triangles", &[m.triangles.len(), 3], bytemuck::cast_slice::<[u32; 3], u32>(&m.triangles)));
    v.push(borrowed("mesh_uvs", &[m.uvs.len(), 2], bytemuck::cast_slice::<glam::DVec2, f64>(&m.uvs)));
    v.push(borrowed("mesh_uv_triangles", &[m.uv_triangles.len(), 3], bytemuck::cast_slice::<[u32; 3], u32>(&m.uv_triangles)));
    v.push(borrowed("mesh_face_chart", &[m.triangles.len()], &c.face_chart));
    v.push(borrowed("texel_pixel", &[n, 2], bytemuck::cast_slice::<[u32; 2], u32>(&t.texel_pixel)));
    v.push(owned("texel_triangle", &[n], c.texel_point.iter().map(|p| p.face).collect::<Vec<u32>>()));
    v.push(owned("texel_barycentric", &[n, 3], c.texel_point.iter().flat_map(|p| p.bary).collect::<Vec<f64>>()));
    v.push(borrowed("texel_position", &[n, 3], bytemuck::cast_slice::<glam::DVec3, f64>(&c.texel_position)));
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

/// Where every section goes: the sections in file order, their payload offsets, the end of the
/// section table, the start of the payload and the file's length.
struct Plan<'a> {
    secs: Vec<Out<'a>>,
    offsets: Vec<usize>,
    table_end: usize,
    payload_start: usize,
    file_bytes: usize,
}

fn plan<'a>(key: &str, upstream: &str, params: &Params, c: &'a Computed) -> Plan<'a> {
    let secs = sections(key, upstream, params, c);
    let table_end = HEADER_BYTES + secs.len() * ENTRY_BYTES;
    let payload_start = align(table_end);
    let mut offsets = Vec::with_capacity(secs.len());
    let mut at = payload_start;
    for s in &secs {
        offsets.push(at);
        at = align(at + s.bytes().len());
    }
    Plan { secs, offsets, table_end, payload_start, file_bytes: at }
}

impl Plan<'_> {
    /// The payload in file order as (padding before the section, the section's bytes), then
    /// the padding after the last one: exactly the bytes after the header, the ones the
    /// payload hash covers.
    fn pieces(&self) -> Vec<(&[u8], &[u8])> {
        static ZEROS: [u8; ALIGN] = [0; ALIGN];
        let mut out = Vec::with_capacity(self.secs.len() + 1);
        let mut pos = self.payload_start;
        for (s, &off) in self.secs.iter().zip(&self.offsets) {
            out.push((&ZEROS[..off - pos], s.bytes()));
            pos = off + s.bytes().len();
        }
        out.push((&ZEROS[..self.file_bytes - pos], &[][..]));
        out
    }

    /// Header and section table, padded to the payload, with both hashes filled in.
    fn head(&self, key: &str, upstream: &str, params: &Params, payload_hash: [u8; 32]) -> Vec<u8> {
        let mut header = RawHeader {
            magic: *MAGIC,
            version: FORMAT_VERSION,
            header_bytes: self.table_end as u32,
            sections: self.secs.len() as u32,
            tangents: params.tangents.code(),
            width: params.width,
            height: params.height,
            levels: params.levels as u32,
            file_bytes: self.file_bytes as u64,
            payload_hash,
            ..RawHeader::zeroed()
        };
        put_str(&mut header.key, key);
        put_str(&mut header.upstream, upstream);
        let mut head = Vec::with_capacity(self.payload_start);
        head.extend_from_slice(bytemuck::bytes_of(&header));
        for (s, &off) in self.secs.iter().zip(&self.offsets) {
            let mut e = RawEntry { dtype: s.dtype as u32, rank: s.shape.len() as u32, offset: off as u64, nbytes: s.bytes().len() as u64, ..RawEntry::zeroed() };
            put_str(&mut e.name, &s.name);
            e.shape[..s.shape.len()].copy_from_slice(&s.shape);
            head.extend_from_slice(bytemuck::bytes_of(&e));
        }
        head.resize(self.payload_start, 0);
        // The header hash is taken with its own field zeroed (as it is in `header` now).
        let header_hash = *blake3::hash(&head[..self.table_end]).as_bytes();
        head[HEADER_HASH].copy_from_slice(&header_hash);
        head
    }
}

/// Bytes hashed and then written at a time: small enough that the write reads them from the
/// cache the hash just pulled them into (one pass over the tables' memory instead of two), and
/// the buffered writer's capacity, so a full piece goes to the file without a copy into it.
/// It also bounds each `write(2)`: the previous writer handed the kernel a whole section per call
/// (the level-0 sections are 100–200 MB at 1024²), and a single-thread bunny 1024² run spent
/// 0.60–1.40 s of system time then (10 runs: this product and the one before issue 11, which
/// writes the same way) against 0.36–0.88 s with 1 MiB calls (19 runs), the difference in the
/// kernel's copy into the page cache (`copy_folio_from_iter_atomic`) on this ext4 machine.
const PIECE: usize = 1 << 20;

/// Write `c` to `dest` atomically. One pass over the sections: each piece is hashed and
/// written while it is in the cache; the header, whose payload hash covers everything after
/// it, is written last over the zeros reserved for it. The bytes are those of [`to_bytes`].
pub fn write(dest: &Path, key: &str, upstream: &str, params: &Params, c: &Computed) -> Result<PathBuf> {
    let plan = plan(key, upstream, params, c);
    crate::atomic::write_with_seek(dest, |w| {
        w.write_all(&vec![0u8; plan.payload_start])?;
        let mut hasher = blake3::Hasher::new();
        for (pad, bytes) in plan.pieces() {
            hasher.update(pad);
            w.write_all(pad)?;
            for piece in bytes.chunks(PIECE) {
                hasher.update_rayon(piece);
                w.write_all(piece)?;
            }
        }
        let head = plan.head(key, upstream, params, *hasher.finalize().as_bytes());
        w.seek(SeekFrom::Start(0))?;
        w.write_all(&head)
    })
}

/// The file [`write`] writes, in memory, built the plain way: hash the payload, then lay out
/// header, table and payload one after the other (the reference the streaming writer is
/// tested against; also for tools that want the bytes without a file).
pub fn to_bytes(key: &str, upstream: &str, params: &Params, c: &Computed) -> Vec<u8> {
    let plan = plan(key, upstream, params, c);
    let mut hasher = blake3::Hasher::new();
    for (pad, bytes) in plan.pieces() {
        hasher.update(pad);
        hasher.update_rayon(bytes);
    }
    let mut out = plan.head(key, upstream, params, *hasher.finalize().as_bytes());
    out.reserve(plan.file_bytes - out.len());
    for (pad, bytes) in plan.pieces() {
        out.extend_from_slice(pad);
        out.extend_from_slice(bytes);
    }
    out
}

/// Recompute both hashes of a precompute file's bytes in place (header checksum, payload
/// hash), as a tool that edits a file would. For tests and fuzzing: a resealed file passes the
/// framing checks, so only the invariant checks of [`super::Precompute::open`] stand between its
/// content and the engines. Bytes too short or with an impossible section table are left as
/// they are.
pub fn reseal(bytes: &mut [u8]) {
    if bytes.len() < HEADER_BYTES {
        return;
    }
    let mut header: RawHeader = bytemuck::pod_read_unaligned(&bytes[..HEADER_BYTES]);
    let header_bytes = header.header_bytes as usize;
    if header_bytes < HEADER_BYTES || align(header_bytes) > bytes.len() {
        return;
    }
    let mut h = blake3::Hasher::new();
    h.update(&bytes[align(header_bytes)..]);
    header.payload_hash = *h.finalize().as_bytes();
    header.header_hash = [0; 32];
    bytes[..HEADER_BYTES].copy_from_slice(bytemuck::bytes_of(&header));
    let header_hash = *blake3::hash(&bytes[..header_bytes]).as_bytes();
    bytes[HEADER_HASH].copy_from_slice(&header_hash);
}
