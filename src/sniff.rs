//! What a file is, from its first bytes: the one place that knows the magic numbers of the
//! formats surftex reads. `inspect` (which stage owns a file), the weights importer (which
//! reader), the mesh loader (GLB or text) and the GLB writer (is the texture PNG) ask here.
//! ONNX has no magic (a bare protobuf): the importer decides it from what is left.

use crate::error::{Error, Result};
use std::io::Read;
use std::path::Path;

/// How many leading bytes [`head`] reads: enough for every magic below.
pub const HEAD_BYTES: usize = 16;

/// A format recognised by its leading bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Magic {
    /// A surftex precompute (tables) file: `SURFTEXP`.
    Precompute,
    /// Binary glTF: `glTF`.
    Glb,
    /// safetensors: a little-endian u64 header length that fits in the file, then a JSON object.
    Safetensors,
    /// A zip archive (PyTorch ≥ 1.6 checkpoints).
    Zip,
    /// A bare pickle: PROTO opcode 0x80 and a protocol number 2..=5 (older PyTorch checkpoints).
    Pickle,
    /// HDF5 (Keras .h5).
    Hdf5,
    /// PNG.
    Png,
    Unknown,
}

/// The format of a file whose first bytes are `head` (at least [`HEAD_BYTES`] of them, or the
/// whole file when it is shorter) and whose length is `file_len`.
pub fn magic(head: &[u8], file_len: u64) -> Magic {
    if head.starts_with(crate::precompute::MAGIC) {
        return Magic::Precompute;
    }
    if head.starts_with(b"glTF") {
        return Magic::Glb;
    }
    // Before the pickle test: the 8-byte header length can begin with any byte, 0x80 (a pickle
    // PROTO opcode) included, so it is checked as a length: within the file, with the JSON
    // header right after it.
    if head.len() >= 9 && head[8] == b'{' {
        let header_len = u64::from_le_bytes(head[..8].try_into().unwrap_or([0; 8]));
        if header_len >= 2 && header_len.saturating_add(8) <= file_len {
            return Magic::Safetensors;
        }
    }
    if head.starts_with(b"PK\x03\x04") {
        return Magic::Zip;
    }
    if head.len() >= 2 && head[0] == 0x80 && (2..=5).contains(&head[1]) {
        return Magic::Pickle;
    }
    if head.starts_with(b"\x89HDF\r\n\x1a\n") {
        return Magic::Hdf5;
    }
    if head.starts_with(b"\x89PNG\r\n\x1a\n") {
        return Magic::Png;
    }
    Magic::Unknown
}

/// The first [`HEAD_BYTES`] bytes of a file (fewer when it is shorter) and its length. A file
/// that cannot be opened is an input error naming `path`.
pub fn head(path: &Path) -> Result<(Vec<u8>, u64)> {
    let f = std::fs::File::open(path).map_err(|e| Error::input(path, format!("cannot open: {e}")))?;
    let len = f.metadata().map(|m| m.len()).unwrap_or(0);
    let mut head = Vec::with_capacity(HEAD_BYTES);
    f.take(HEAD_BYTES as u64).read_to_end(&mut head).map_err(|e| Error::io(path, e))?;
    Ok((head, len))
}

/// The format of the file at `path` ([`head`], then [`magic`]).
pub fn file(path: &Path) -> Result<Magic> {
    let (h, len) = head(path)?;
    Ok(magic(&h, len))
}
