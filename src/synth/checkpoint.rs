//! The optimization state that `--resume` continues from, as safetensors: the texels, Adam's
//! moments, the loss history, and in the metadata the step count and a fingerprint of
//! everything the run depends on (a checkpoint of another run is refused, not mixed in).

use super::adam::Adam;
use crate::error::{Error, Result};
use safetensors::{tensor::TensorView, Dtype, SafeTensors};
use std::collections::HashMap;
use std::path::Path;

pub const FORMAT: &str = "surftex-synth-checkpoint-1";

#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Steps done.
    pub step: usize,
    pub texels: Vec<f32>,
    pub adam: Adam,
    pub losses: Vec<f64>,
    /// (style, content) parts of each step's loss, for style transfer; empty otherwise.
    pub loss_parts: Vec<[f64; 2]>,
    /// Hash of the inputs and settings that must match to resume.
    pub fingerprint: String,
    /// The scale (0 = coarsest) of a coarse-to-fine run the texels belong to; 0 for a
    /// single-scale run. At a scale's last step the texels are still that scale's: the
    /// transfer to the next one is redone on resume (it is deterministic).
    pub scale: usize,
}

fn f32_bytes(v: &[f32]) -> &[u8] {
    bytemuck::cast_slice(v)
}

impl Checkpoint {
    /// A fresh start at step 0 of scale 0 from `texels`.
    pub fn fresh(texels: Vec<f32>, fingerprint: String) -> Checkpoint {
        let n = texels.len();
        Checkpoint { step: 0, texels, adam: Adam::new(n), losses: Vec::new(), loss_parts: Vec::new(), fingerprint, scale: 0 }
    }

    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let n = self.texels.len();
        let losses: Vec<u8> = self.losses.iter().flat_map(|v| v.to_le_bytes()).collect();
        let parts: Vec<u8> = self.loss_parts.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        let mut views = vec![
            ("texels", TensorView::new(Dtype::F32, vec![n], f32_bytes(&self.texels))),
            ("adam_m", TensorView::new(Dtype::F32, vec![n], f32_bytes(&self.adam.m))),
            ("adam_v", TensorView::new(Dtype::F32, vec![n], f32_bytes(&self.adam.v))),
            ("losses", TensorView::new(Dtype::F64, vec![self.losses.len()], &losses)),
        ];
        if !self.loss_parts.is_empty() {
            views.push(("loss_parts", TensorView::new(Dtype::F64, vec![self.loss_parts.len(), 2], &parts)));
        }
        let views: Vec<(&str, TensorView)> = views
            .into_iter()
            .map(|(k, v)| v.map(|v| (k, v)))
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| Error::Internal(format!("checkpoint: {e}")))?;
        let mut meta = HashMap::new();
        meta.insert("format".to_string(), FORMAT.to_string());
        meta.insert("step".to_string(), self.step.to_string());
        meta.insert("adam_t".to_string(), self.adam.t.to_string());
        meta.insert("fingerprint".to_string(), self.fingerprint.clone());
        meta.insert("scale".to_string(), self.scale.to_string());
        let bytes = safetensors::serialize(views, Some(meta)).map_err(|e| Error::Internal(format!("checkpoint: {e}")))?;
        Ok(sorted_metadata(bytes))
    }

    pub fn read(path: &Path) -> Result<Checkpoint> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let bad = |m: String| Error::input(path, format!("not a usable synth checkpoint: {m}"));
        let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| bad(e.to_string()))?;
        let meta = header.metadata().clone().unwrap_or_default();
        if meta.get("format").map(String::as_str) != Some(FORMAT) {
            return Err(bad(format!("format is not {FORMAT}")));
        }
        let num = |k: &str| -> Result<u64> {
            meta.get(k).and_then(|v| v.parse().ok()).ok_or_else(|| bad(format!("missing {k}")))
        };
        let st = SafeTensors::deserialize(&bytes).map_err(|e| bad(e.to_string()))?;
        let f32s = |k: &str| -> Result<Vec<f32>> {
            let t = st.tensor(k).map_err(|e| bad(e.to_string()))?;
            if t.dtype() != Dtype::F32 {
                return Err(bad(format!("{k} is not f32")));
            }
            Ok(t.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
        };
        let texels = f32s("texels")?;
        let (m, v) = (f32s("adam_m")?, f32s("adam_v")?);
        let lt = st.tensor("losses").map_err(|e| bad(e.to_string()))?;
        if lt.dtype() != Dtype::F64 {
            return Err(bad("losses is not f64".into()));
        }
        let losses: Vec<f64> = lt.data().chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
        let loss_parts: Vec<[f64; 2]> = match st.tensor("loss_parts") {
            Ok(t) if t.dtype() == Dtype::F64 => {
                t.data().chunks_exact(16).map(|c| [0, 8].map(|o| f64::from_le_bytes(c[o..o + 8].try_into().unwrap()))).collect()
            }
            Ok(_) => return Err(bad("loss_parts is not f64".into())),
            Err(_) => Vec::new(),
        };
        let step = num("step")? as usize;
        if !loss_parts.is_empty() && loss_parts.len() != step {
            return Err(bad("inconsistent sizes".into()));
        }
        if m.len() != texels.len() || v.len() != texels.len() || losses.len() != step {
            return Err(bad("inconsistent sizes".into()));
        }
        let mut adam = Adam::new(texels.len());
        adam.m = m;
        adam.v = v;
        adam.t = num("adam_t")?;
        let fingerprint = meta.get("fingerprint").cloned().ok_or_else(|| bad("missing fingerprint".into()))?;
        // Checkpoints from before coarse-to-fine runs have no scale: they are single-scale.
        let scale = if meta.contains_key("scale") { num("scale")? as usize } else { 0 };
        Ok(Checkpoint { step, texels, adam, losses, loss_parts, fingerprint, scale })
    }
}

/// The same safetensors bytes with `__metadata__`'s keys in sorted order. `safetensors::serialize`
/// takes the metadata as a `HashMap` and writes it in that map's (per-process random) order, so
/// two identical runs gave different checkpoint bytes; the tensors' entries are already in a
/// fixed order. The header keeps its length (same keys and values), so offsets stay valid.
fn sorted_metadata(mut bytes: Vec<u8>) -> Vec<u8> {
    use std::collections::BTreeMap;
    let Some(n) = bytes.get(..8).map(|b| u64::from_le_bytes(b.try_into().unwrap()) as usize) else { return bytes };
    let Some(header) = bytes.get(8..8 + n) else { return bytes };
    let Ok(mut top) = serde_json::from_slice::<BTreeMap<String, serde_json::Value>>(header) else { return bytes };
    if let Some(serde_json::Value::Object(m)) = top.get("__metadata__") {
        let sorted: BTreeMap<String, serde_json::Value> = m.clone().into_iter().collect();
        top.insert("__metadata__".into(), serde_json::to_value(sorted).unwrap_or_default());
    }
    // Tensor entries and metadata, each written with sorted keys.
    let mut text = String::from("{");
    for (i, (k, v)) in top.iter().enumerate() {
        if i > 0 {
            text.push(',');
        }
        text.push_str(&serde_json::to_string(k).unwrap_or_default());
        text.push(':');
        text.push_str(&canonical(v));
    }
    text.push('}');
    if text.len() > n {
        return bytes;
    }
    let mut padded = text.into_bytes();
    padded.resize(n, b' ');
    bytes[8..8 + n].copy_from_slice(&padded);
    bytes
}

/// Compact JSON with object keys sorted, whatever serde_json's map order.
fn canonical(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Object(m) => {
            let sorted: std::collections::BTreeMap<&String, &serde_json::Value> = m.iter().collect();
            let parts: Vec<String> = sorted.iter().map(|(k, v)| format!("{}:{}", serde_json::to_string(k).unwrap_or_default(), canonical(v))).collect();
            format!("{{{}}}", parts.join(","))
        }
        serde_json::Value::Array(a) => format!("[{}]", a.iter().map(canonical).collect::<Vec<_>>().join(",")),
        other => other.to_string(),
    }
}
