//! The native weights file: safetensors holding the conv stack only.
//!
//! Tensors `block{B}_conv{C}.weight` (F32, `[out, in, 3, 3]`, OIHW cross-correlation, exactly
//! PyTorch's layout) and `block{B}_conv{C}.bias` (F32, `[out]`), B = 1..5, C = 1..n(B), stored
//! in network order. Metadata (`__metadata__`, all strings): `format` = `surftex-vgg`,
//! `format_version` = `1`, `architecture` (`vgg16`|`vgg19`), `preprocessing`
//! (`caffe-bgr`|`torch-rgb`), `source`, `license`, `tensors_blake3` (BLAKE3 of the data
//! section, verified on load). See `docs/weights.md`.

use super::{stack, Arch, Preprocessing, Vgg, Widths};
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

pub const FORMAT: &str = "surftex-vgg";
pub const FORMAT_VERSION: &str = "1";
/// Metadata key of the BLAKE3 (hex) of the data section (all bytes after the header). Files
/// written before it existed have none: they are read, with a note that they are unverified.
pub const DATA_HASH_KEY: &str = "tensors_blake3";

/// Write `vgg` to `dst` atomically. The bytes are a function of `vgg` alone (fixed header key
/// order, network-order data), so a pinned hash catches any drift. We write the header ourselves
/// because `safetensors::serialize` emits its metadata from a `HashMap`, whose order changes from
/// run to run; the result is read back with the `safetensors` crate in the tests.
pub fn write(dst: &Path, vgg: &Vgg) -> Result<PathBuf> {
    let mut header = String::from("{\"__metadata__\":{");
    // The integrity hash of the data section (every tensor's bytes in file order), checked on
    // every load: a bit flip in the weights is refused instead of silently changing the result.
    let mut data_hash = blake3::Hasher::new();
    for layer in vgg.layers() {
        data_hash.update(bytemuck::cast_slice(&to_le(&layer.weight)));
        data_hash.update(bytemuck::cast_slice(&to_le(&layer.bias)));
    }
    let data_hash = data_hash.finalize().to_hex().to_string();
    let meta = [
        ("architecture", vgg.arch.name()),
        ("format", FORMAT),
        ("format_version", FORMAT_VERSION),
        ("license", vgg.license.as_str()),
        ("preprocessing", vgg.preprocessing.name()),
        ("source", vgg.source.as_str()),
        (DATA_HASH_KEY, data_hash.as_str()),
    ];
    for (i, (k, v)) in meta.iter().enumerate() {
        if i > 0 {
            header.push(',');
        }
        header.push_str(&serde_json::to_string(k).expect("string"));
        header.push(':');
        header.push_str(&serde_json::to_string(v).expect("string"));
    }
    header.push('}');
    let mut offset = 0usize;
    for layer in vgg.layers() {
        for (suffix, shape, len) in [
            ("weight", vec![layer.out_channels, layer.in_channels, 3, 3], layer.weight.len()),
            ("bias", vec![layer.out_channels], layer.bias.len()),
        ] {
            let end = offset + 4 * len;
            header.push_str(&format!(
                ",\"{}.{suffix}\":{{\"dtype\":\"F32\",\"shape\":{},\"data_offsets\":[{offset},{end}]}}",
                layer.name,
                serde_json::to_string(&shape).expect("shape"),
            ));
            offset = end;
        }
    }
    header.push('}');
    // The data that follows must start 8-byte aligned; safetensors pads with spaces.
    while header.len() % 8 != 0 {
        header.push(' ');
    }
    crate::atomic::write_with(dst, |w| {
        w.write_all(&(header.len() as u64).to_le_bytes())?;
        w.write_all(header.as_bytes())?;
        for layer in vgg.layers() {
            w.write_all(bytemuck::cast_slice(&to_le(&layer.weight)))?;
            w.write_all(bytemuck::cast_slice(&to_le(&layer.bias)))?;
        }
        Ok(())
    })
}

fn to_le(v: &[f32]) -> std::borrow::Cow<'_, [f32]> {
    if cfg!(target_endian = "little") {
        std::borrow::Cow::Borrowed(v)
    } else {
        std::borrow::Cow::Owned(v.iter().map(|x| f32::from_bits(x.to_bits().to_le())).collect())
    }
}

/// Read a native weights file (mapped), derive its layout from the tensor names, check it.
pub fn read(path: &Path, widths: Widths) -> Result<Vgg> {
    let file = std::fs::File::open(path).map_err(|e| Error::input(path, format!("cannot open: {e}")))?;
    // SAFETY: the map is read-only and lives only during this call; a concurrent writer would
    // have to replace the file in place, which surftex never does (all writes are atomic renames).
    // `populate` pre-faults the whole map in one go: every byte is read once anyway.
    let map = unsafe { memmap2::MmapOptions::new().populate().map(&file) }.map_err(|e| Error::io(path, e))?;
    let st = safetensors::SafeTensors::deserialize(&map)
        .map_err(|e| Error::input(path, format!("not a valid safetensors file: {e}")))?;
    let (_, header) = safetensors::SafeTensors::read_metadata(&map)
        .map_err(|e| Error::input(path, format!("not a valid safetensors file: {e}")))?;
    let empty = HashMap::new();
    let meta = header.metadata().as_ref().unwrap_or(&empty);
    let get = |k: &str| meta.get(k).map(String::as_str);
    if get("format") != Some(FORMAT) {
        return Err(Error::input(
            path,
            "safetensors file without surftex weights metadata (format=surftex-vgg); to convert \
             timm/other weights use `inspect FILE --import-to OUT.safetensors`",
        ));
    }
    if get("format_version") != Some(FORMAT_VERSION) {
        return Err(Error::input(
            path,
            format!("surftex weights format version {:?}, this build reads {FORMAT_VERSION}", get("format_version").unwrap_or("?")),
        ));
    }
    verify_data_hash(path, &map, get(DATA_HASH_KEY))?;
    let arch_meta = get("architecture").and_then(Arch::parse).ok_or_else(|| {
        Error::input(path, format!("metadata architecture {:?} is not vgg16 or vgg19", get("architecture").unwrap_or("(missing)")))
    })?;
    let preprocessing = get("preprocessing").and_then(Preprocessing::parse).ok_or_else(|| {
        Error::input(
            path,
            format!("metadata preprocessing {:?} is not caffe-bgr or torch-rgb", get("preprocessing").unwrap_or("(missing)")),
        )
    })?;

    // Layout from the names: blockB_convC.{weight,bias}, B and C contiguous from 1.
    let mut found: Vec<(usize, usize)> = Vec::new();
    for name in st.names() {
        let Some((b, c, part)) = parse_name(name) else {
            return Err(Error::input(
                path,
                format!("unexpected tensor {name:?} (surftex weights hold only blockB_convC.weight / .bias)"),
            ));
        };
        if part == "weight" {
            found.push((b, c));
        } else if st.tensor(&format!("block{b}_conv{c}.weight")).is_err() {
            return Err(Error::input(path, format!("tensor {name:?} has no matching weight")));
        }
    }
    found.sort_unstable();
    let mut blocks: Vec<Vec<stack::RawConv>> = Vec::new();
    for (b, c) in found {
        if b != blocks.len() && b != blocks.len() + 1 || b == 0 {
            return Err(Error::input(path, format!("conv block numbers are not 1, 2, … in order (found block{b} after block{})", blocks.len())));
        }
        if b == blocks.len() + 1 {
            blocks.push(Vec::new());
        }
        let block = blocks.last_mut().expect("pushed");
        if c != block.len() + 1 {
            return Err(Error::input(path, format!("block{b} convs are not numbered 1, 2, … (found conv{c} after conv{})", block.len())));
        }
        let wname = format!("block{b}_conv{c}.weight");
        let bname = format!("block{b}_conv{c}.bias");
        let w = st.tensor(&wname).expect("listed");
        let bias = st.tensor(&bname).map_err(|_| Error::input(path, format!("{wname} has no {bname}")))?;
        for (n, t) in [(&wname, &w), (&bname, &bias)] {
            if t.dtype() != safetensors::Dtype::F32 {
                return Err(Error::input(path, format!("tensor {n} is {:?}, surftex weights are F32", t.dtype())));
            }
        }
        if bias.shape().len() != 1 {
            return Err(Error::input(path, format!("tensor {bname} has shape {:?}, a bias is 1-D", bias.shape())));
        }
        block.push(stack::RawConv {
            source_name: wname.clone(),
            dims: w.shape().to_vec(),
            weight: f32s(w.data()),
            bias: f32s(bias.data()),
        });
    }
    let (arch, blocks) = stack::assemble(path, blocks, widths)?;
    if arch != arch_meta {
        return Err(Error::input(
            path,
            format!("metadata says {} but the tensors form a {} conv stack", arch_meta.name(), arch.name()),
        ));
    }
    Ok(Vgg {
        arch,
        preprocessing,
        blocks,
        source: get("source").unwrap_or("").to_string(),
        license: get("license").unwrap_or("").to_string(),
    })
}

/// Whether a safetensors file carries surftex weights metadata (`format` = `surftex-vgg`).
pub fn is_native(path: &Path) -> Result<bool> {
    let file = std::fs::File::open(path).map_err(|e| Error::input(path, format!("cannot open: {e}")))?;
    // SAFETY: see `read`.
    let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
    let (_, header) = safetensors::SafeTensors::read_metadata(&map)
        .map_err(|e| Error::input(path, format!("not a valid safetensors file: {e}")))?;
    Ok(header.metadata().as_ref().and_then(|m| m.get("format")).map(String::as_str) == Some(FORMAT))
}

/// `blockB_convC.weight` → (B, C, "weight").
fn parse_name(name: &str) -> Option<(usize, usize, &str)> {
    let rest = name.strip_prefix("block")?;
    let (b, rest) = rest.split_once("_conv")?;
    let (c, part) = rest.split_once('.')?;
    let digits = |s: &str| !s.is_empty() && s.len() <= 3 && s.bytes().all(|d| d.is_ascii_digit());
    if !digits(b) || !digits(c) || !(part == "weight" || part == "bias") {
        return None;
    }
    Some((b.parse().ok()?, c.parse().ok()?, part))
}

/// Little-endian f32 bytes (possibly unaligned) to values.
pub(crate) fn f32s(bytes: &[u8]) -> Vec<f32> {
    if cfg!(target_endian = "little") {
        // A plain copy (memcpy) whatever the alignment: the hot part of `Vgg::load`.
        bytemuck::pod_collect_to_vec(&bytes[..bytes.len() / 4 * 4])
    } else {
        bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
    }
}

/// Check the data section against the metadata's hash (see [`DATA_HASH_KEY`]).
fn verify_data_hash(path: &Path, bytes: &[u8], want: Option<&str>) -> Result<()> {
    // Files without the hash are accepted; `inspect` says they are unverified (a line on every
    // synth run's stderr would break its one-line error contract for no new information).
    let Some(want) = want else { return Ok(()) };
    let n = bytes.get(..8).map_or(0, |b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])) as usize);
    let data = bytes.get(8usize.saturating_add(n)..).unwrap_or(&[]);
    let mut h = blake3::Hasher::new();
    h.update_rayon(data);
    if h.finalize().to_hex().as_str() != want {
        return Err(Error::input(path, format!("damaged weights: the tensor data's BLAKE3 differs from the metadata's {DATA_HASH_KEY}")));
    }
    Ok(())
}

/// Whether a native file carries the data hash that [`read`] verifies (`inspect` reports it).
pub fn has_data_hash(path: &Path) -> Result<bool> {
    let file = std::fs::File::open(path).map_err(|e| Error::input(path, format!("cannot open: {e}")))?;
    // SAFETY: read-only map, only the header is read (see `read`).
    let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
    let (_, header) = safetensors::SafeTensors::read_metadata(&map)
        .map_err(|e| Error::input(path, format!("not a valid safetensors file: {e}")))?;
    Ok(header.metadata().as_ref().is_some_and(|m| m.contains_key(DATA_HASH_KEY)))
}
