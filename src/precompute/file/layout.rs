//! The byte layout of the precompute file, declared once: the 256-byte header and the 96-byte
//! section-table entry as `#[repr(C)]` plain-data structs that both the writer and the reader
//! go through (`bytemuck::bytes_of` out, `bytemuck::pod_read_unaligned` in), the element
//! types, and the decoded forms the rest of the crate reads. `docs/precompute-format.md`
//! documents these tables field by field; `layout_matches_the_format_document` below pins
//! every offset it names.
//!
//! The structs hold native integers and the file is little-endian: the reader refuses to run
//! on a big-endian machine, and the payload is cast from native slices as well, so the writer
//! is little-endian-only in the same way.

use crate::precompute::TangentRule;
use bytemuck::{Pod, Zeroable};

/// First bytes of every precompute file.
pub const MAGIC: &[u8; 8] = b"SURFTEXP";
/// Bumped whenever the layout or the meaning of any section changes (it is part of the key).
pub const FORMAT_VERSION: u32 = 3;
pub const HEADER_BYTES: usize = 256;
pub const ENTRY_BYTES: usize = 96;
pub const ALIGN: usize = 64;
pub(super) const NAME_BYTES: usize = 40;
pub(super) const MAX_RANK: usize = 3;

/// The fixed header, as stored at offset 0.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct RawHeader {
    pub magic: [u8; 8],
    pub version: u32,
    /// End of the section table: `HEADER_BYTES + sections × ENTRY_BYTES`.
    pub header_bytes: u32,
    pub sections: u32,
    /// [`TangentRule::code`] (parameters are in `meta`).
    pub tangents: u32,
    pub width: u32,
    pub height: u32,
    pub levels: u32,
    pub reserved0: u32,
    pub file_bytes: u64,
    /// ASCII, NUL-padded.
    pub key: [u8; 64],
    pub upstream: [u8; 64],
    /// BLAKE3 of bytes [align64(header_bytes), file_bytes).
    pub payload_hash: [u8; 32],
    /// BLAKE3 of bytes [0, header_bytes) with this field zeroed.
    pub header_hash: [u8; 32],
    pub reserved1: [u8; 16],
}

/// One row of the section table, as stored from offset [`HEADER_BYTES`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct RawEntry {
    /// ASCII, NUL-padded.
    pub name: [u8; NAME_BYTES],
    /// [`DType`] code.
    pub dtype: u32,
    pub rank: u32,
    /// Unused dimensions (from `rank` on) are 0.
    pub shape: [u64; MAX_RANK],
    pub offset: u64,
    pub nbytes: u64,
    pub reserved: u64,
}

const _: () = assert!(std::mem::size_of::<RawHeader>() == HEADER_BYTES);
const _: () = assert!(std::mem::size_of::<RawEntry>() == ENTRY_BYTES);

/// Byte range of the header-hash field (zeroed while the header hash is computed).
pub(super) const HEADER_HASH: std::ops::Range<usize> = {
    let at = std::mem::offset_of!(RawHeader, header_hash);
    at..at + 32
};

/// `s` into a NUL-padded field (truncated to the field; the names surftex writes are short).
pub(super) fn put_str(buf: &mut [u8], s: &str) {
    let b = s.as_bytes();
    let k = b.len().min(buf.len());
    buf[..k].copy_from_slice(&b[..k]);
}

pub(super) fn align(x: usize) -> usize {
    x.div_ceil(ALIGN) * ALIGN
}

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
    pub(super) fn from_code(c: u32) -> Option<DType> {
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

/// One row of the section table, decoded.
#[derive(Clone, Debug, PartialEq)]
pub struct SectionInfo {
    pub name: String,
    pub dtype: DType,
    pub shape: Vec<u64>,
    pub offset: u64,
    pub nbytes: u64,
}

/// The fixed header, decoded.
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::offset_of;

    /// Every offset of the header and section-table tables in `docs/precompute-format.md`.
    #[test]
    fn layout_matches_the_format_document() {
        let header = [
            (offset_of!(RawHeader, magic), 0),
            (offset_of!(RawHeader, version), 8),
            (offset_of!(RawHeader, header_bytes), 12),
            (offset_of!(RawHeader, sections), 16),
            (offset_of!(RawHeader, tangents), 20),
            (offset_of!(RawHeader, width), 24),
            (offset_of!(RawHeader, height), 28),
            (offset_of!(RawHeader, levels), 32),
            (offset_of!(RawHeader, reserved0), 36),
            (offset_of!(RawHeader, file_bytes), 40),
            (offset_of!(RawHeader, key), 48),
            (offset_of!(RawHeader, upstream), 112),
            (offset_of!(RawHeader, payload_hash), 176),
            (offset_of!(RawHeader, header_hash), 208),
            (offset_of!(RawHeader, reserved1), 240),
        ];
        let entry = [
            (offset_of!(RawEntry, name), 0),
            (offset_of!(RawEntry, dtype), 40),
            (offset_of!(RawEntry, rank), 44),
            (offset_of!(RawEntry, shape), 48),
            (offset_of!(RawEntry, offset), 72),
            (offset_of!(RawEntry, nbytes), 80),
            (offset_of!(RawEntry, reserved), 88),
        ];
        for (got, want) in header.into_iter().chain(entry) {
            assert_eq!(got, want);
        }
        assert_eq!(HEADER_HASH, 208..240);
    }
}
