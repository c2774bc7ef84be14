//! The precompute file: a fixed 256-byte header, a section table, then each array as raw
//! little-endian POD data aligned to 64 bytes. Readers map it (memmap2) and view sections as
//! typed slices with no copy. The layout is documented in `docs/precompute-format.md` and
//! declared once in [`layout`]; [`write`](mod@write) produces it, [`read`] maps and checks it.
//!
//! Safety of the mapping: cache files are written atomically (temp file + rename) and never
//! modified in place, so the mapped bytes do not change under the reader. Every offset, size,
//! type and index is checked before a slice is handed out, so a corrupt or truncated file is an
//! error, never a panic or out-of-bounds read.

pub mod layout;
pub mod read;
pub mod write;

pub use layout::{DType, Elem, Header, RawEntry, RawHeader, SectionInfo, ALIGN, ENTRY_BYTES, FORMAT_VERSION, HEADER_BYTES, MAGIC};
pub use read::Precompute;
pub use write::{meta_json, reseal, to_bytes, write};
