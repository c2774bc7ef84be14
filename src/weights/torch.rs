//! PyTorch state-dict importer (`.pth` / `.pt`), as torchvision and timm publish VGG16/VGG19:
//! the zip format of `torch.save` since PyTorch 1.6 (`<name>/data.pkl` plus one file
//! `<name>/data/<key>` per storage) and the legacy sequential format of older checkpoints such as
//! torchvision's `vgg19-dcbb9e9d.pth` (magic, protocol, sys-info pickles, the object pickle,
//! the storage keys pickle, then each storage as a u64 element count and its bytes).
//!
//! The pickle is read by our restricted unpickler ([`super::pickle`]): nothing in the file is
//! executed. Weights are OIHW cross-correlation, exactly the native layout.

use super::pickle::{self, StorageDtype, TensorRef, Value};
use super::statedict;
use super::{Imported, Preprocessing};
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

/// `torch.serialization.MAGIC_NUMBER` (0x1950a86a20f9469cfc6c) as pickled (LONG1, little-endian).
const LEGACY_MAGIC: [u8; 10] = [0x6c, 0xfc, 0x9c, 0x46, 0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19];

pub(crate) fn read(path: &Path) -> Result<Imported> {
    let file = std::fs::File::open(path).map_err(|e| Error::input(path, format!("cannot open: {e}")))?;
    // SAFETY: read-only map for the duration of the import; see native::read.
    let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;
    let bad = |msg: String| Error::input(path, msg);
    let (obj, storages) = if map.starts_with(b"PK\x03\x04") {
        read_zip(path, &map)?
    } else if map.first() == Some(&0x80) {
        read_legacy(path, &map)?
    } else {
        return Err(bad("not a PyTorch checkpoint (neither the zip nor the legacy pickle format)".into()));
    };

    // The state dict: the top-level dict, or a checkpoint's `state_dict` / `model` entry.
    let top = match obj {
        Value::Dict(d) => d,
        _ => return Err(bad("the checkpoint is not a state dict (a dict of tensors)".into())),
    };
    let nested = top.iter().find_map(|(k, v)| match (k.as_str(), v) {
        (Some("state_dict" | "model" | "state_dict_ema"), Value::Dict(d)) if d.iter().any(|(_, v)| matches!(v, Value::Tensor(_))) => Some(d.clone()),
        _ => None,
    });
    let dict = nested.unwrap_or(top);
    let mut tensors: HashMap<String, TensorRef> = HashMap::new();
    let mut keys = Vec::new();
    for (k, v) in dict {
        if let (Some(k), Value::Tensor(t)) = (k.as_str(), v) {
            keys.push((k.to_string(), t.size.len()));
            tensors.insert(k.to_string(), t);
        }
    }
    let layout = statedict::conv_blocks(path, &keys)?;
    super::stack::arch_of(path, &layout.iter().map(|b| b.len()).collect::<Vec<_>>())?;
    let values = |name: &str| -> Result<(Vec<usize>, Vec<f32>)> {
        let t = &tensors[name];
        let data = storages.get(&t.key).ok_or_else(|| bad(format!("tensor {name}: storage {:?} is missing from the file", t.key)))?;
        Ok((t.size.clone(), gather(t, data).map_err(|m| bad(format!("tensor {name}: {m}")))?))
    };
    let blocks = statedict::read_blocks(&layout, values)?;
    Ok(Imported {
        blocks,
        format: "pytorch",
        preprocessing: Preprocessing::TorchRgb,
        preprocessing_reason: "PyTorch checkpoint (torchvision/timm weights use torch-rgb; override with --preprocessing)".into(),
    })
}

/// Storage key → its bytes.
type Storages<'a> = HashMap<String, std::borrow::Cow<'a, [u8]>>;

fn read_zip<'a>(path: &Path, map: &'a [u8]) -> Result<(Value, Storages<'a>)> {
    let bad = |msg: String| Error::input(path, msg);
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(map)).map_err(|e| bad(format!("not a readable zip: {e}")))?;
    let names: Vec<String> = zip.file_names().map(str::to_string).collect();
    let pkl = names
        .iter()
        .find(|n| n.ends_with("data.pkl") && n.matches('/').count() <= 1)
        .ok_or_else(|| bad("zip without data.pkl: not a torch.save checkpoint".into()))?
        .clone();
    let prefix = pkl.strip_suffix("data.pkl").expect("suffix").to_string();
    let read = |zip: &mut zip::ZipArchive<std::io::Cursor<&[u8]>>, name: &str| -> Result<Vec<u8>> {
        let f = zip.by_name(name).map_err(|e| bad(format!("zip entry {name}: {e}")))?;
        // The declared size is the file's word, not a fact: allocating on it let a 50 kB file
        // ask for 2 GB (found by fuzzing). An entry cannot expand past deflate's ~1032:1 of the
        // whole archive, and nothing past the declared size is read.
        let declared = f.size();
        let bound = (map.len() as u64).saturating_mul(1032);
        if declared > bound {
            return Err(bad(format!("zip entry {name} claims {declared} bytes, more than a {}-byte archive can hold", map.len())));
        }
        let mut v = Vec::with_capacity(declared as usize);
        f.take(declared).read_to_end(&mut v).map_err(|e| bad(format!("zip entry {name}: {e}")))?;
        Ok(v)
    };
    if names.iter().any(|n| *n == format!("{prefix}byteorder")) {
        let order = read(&mut zip, &format!("{prefix}byteorder"))?;
        if order.trim_ascii() != b"little" {
            return Err(bad(format!("byte order {:?}: only little-endian checkpoints are supported", String::from_utf8_lossy(&order))));
        }
    }
    let pickle_bytes = read(&mut zip, &pkl)?;
    let (obj, _) = pickle::load(&pickle_bytes).map_err(|e| bad(format!("{pkl}: {e}")))?;
    let mut storages = Storages::new();
    let data_prefix = format!("{prefix}data/");
    for n in &names {
        if let Some(key) = n.strip_prefix(&data_prefix) {
            // Storages are written uncompressed and 64-byte aligned: take them from the map
            // without copying where possible.
            let stored = {
                let f = zip.by_name(n).map_err(|e| bad(format!("zip entry {n}: {e}")))?;
                (f.compression() == zip::CompressionMethod::Stored).then(|| (f.data_start(), f.size()))
            };
            let bytes = match stored {
                Some((start, size)) => {
                    let (s, e) = (start as usize, start as usize + size as usize);
                    std::borrow::Cow::Borrowed(map.get(s..e).ok_or_else(|| bad(format!("zip entry {n} is truncated")))?)
                }
                None => std::borrow::Cow::Owned(read(&mut zip, n)?),
            };
            storages.insert(key.to_string(), bytes);
        }
    }
    Ok((obj, storages))
}

fn read_legacy<'a>(path: &Path, map: &'a [u8]) -> Result<(Value, Storages<'a>)> {
    let bad = |msg: String| Error::input(path, msg);
    let mut pos = 0;
    let mut next = |what: &str| -> Result<Value> {
        let (v, n) = pickle::load(&map[pos..]).map_err(|e| bad(format!("legacy checkpoint, {what}: {e}")))?;
        pos += n;
        Ok(v)
    };
    if next("magic number")? != Value::BigInt(LEGACY_MAGIC.to_vec()) {
        return Err(bad("a pickle, but not a PyTorch checkpoint (no torch magic number)".into()));
    }
    if next("protocol version")? != Value::Int(1001) {
        return Err(bad("unsupported legacy PyTorch checkpoint protocol version".into()));
    }
    if let Value::Dict(info) = next("sys info")? {
        if info.iter().any(|(k, v)| k.as_str() == Some("little_endian") && *v == Value::Bool(false)) {
            return Err(bad("big-endian checkpoint: only little-endian checkpoints are supported".into()));
        }
    }
    let obj = next("state dict")?;
    let keys = match next("storage keys")? {
        Value::List(k) => k,
        _ => return Err(bad("legacy checkpoint: storage keys are not a list".into())),
    };
    // Each storage's element size: from the tensors that use it.
    let mut elem: HashMap<String, usize> = HashMap::new();
    collect_tensor_dtypes(&obj, &mut elem);
    let mut storages = Storages::new();
    for k in keys {
        let key = match k {
            Value::Str(s) => s,
            Value::Int(i) => i.to_string(),
            _ => return Err(bad("legacy checkpoint: a storage key is not a string".into())),
        };
        let count = map.get(pos..pos + 8).ok_or_else(|| bad("legacy checkpoint is truncated".into()))?;
        let count = u64::from_le_bytes(count.try_into().expect("8")) as usize;
        pos += 8;
        let size = elem.get(&key).copied().unwrap_or(1);
        let len = count.checked_mul(size).ok_or_else(|| bad("legacy checkpoint: storage too large".into()))?;
        let bytes = map.get(pos..pos + len).ok_or_else(|| bad("legacy checkpoint is truncated".into()))?;
        pos += len;
        storages.insert(key, std::borrow::Cow::Borrowed(bytes));
    }
    Ok((obj, storages))
}

fn collect_tensor_dtypes(v: &Value, out: &mut HashMap<String, usize>) {
    match v {
        Value::Tensor(t) => {
            out.insert(t.key.clone(), t.dtype.size());
        }
        Value::Dict(d) => d.iter().for_each(|(k, v)| {
            collect_tensor_dtypes(k, out);
            collect_tensor_dtypes(v, out)
        }),
        Value::List(l) | Value::Tuple(l) | Value::Object(_, l) => l.iter().for_each(|v| collect_tensor_dtypes(v, out)),
        _ => {}
    }
}

/// A tensor's values (any strides) as contiguous f32.
fn gather(t: &TensorRef, data: &[u8]) -> std::result::Result<Vec<f32>, String> {
    let size = t.dtype.size();
    let read: fn(&[u8]) -> f32 = match t.dtype {
        StorageDtype::F32 => |b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        StorageDtype::F16 => |b| super::floats::f16_bits(u16::from_le_bytes([b[0], b[1]])),
        StorageDtype::BF16 => |b| super::floats::bf16_bits(u16::from_le_bytes([b[0], b[1]])),
        StorageDtype::F64 => |b| f64::from_le_bytes(b[..8].try_into().expect("8")) as f32,
        StorageDtype::Other => return Err(format!("storage type {} is not floating point", t.dtype_name)),
    };
    let numel: usize = t.size.iter().product();
    let elems = data.len() / size;
    if numel == 0 {
        return Ok(Vec::new());
    }
    let max = t.offset + t.size.iter().zip(&t.stride).map(|(&n, &s)| (n - 1) * s).sum::<usize>();
    if max >= elems {
        return Err(format!("view reaches element {max} of a storage of {elems}"));
    }
    let contiguous = {
        let mut expect = 1;
        t.size.iter().zip(&t.stride).rev().all(|(&n, &s)| {
            let ok = n == 1 || s == expect;
            expect *= n;
            ok
        })
    };
    if contiguous {
        return Ok(data[t.offset * size..(t.offset + numel) * size].chunks_exact(size).map(read).collect());
    }
    let mut out = Vec::with_capacity(numel);
    let mut idx = vec![0usize; t.size.len()];
    for _ in 0..numel {
        let at = t.offset + idx.iter().zip(&t.stride).map(|(i, s)| i * s).sum::<usize>();
        out.push(read(&data[at * size..(at + 1) * size]));
        for d in (0..idx.len()).rev() {
            idx[d] += 1;
            if idx[d] < t.size[d] {
                break;
            }
            idx[d] = 0;
        }
    }
    Ok(out)
}
