//! The optimization state that `--resume` continues from, as safetensors: the texels, Adam's
//! moments or L-BFGS's state (its history, the gradient at the iterate, and inside a line
//! search the trial count and the next step), the loss history, and in the metadata the step count and a fingerprint of
//! everything the run depends on (a checkpoint of another run is refused, not mixed in).

use super::adam::Adam;
use super::lbfgs::Lbfgs;
use crate::error::{Error, Result};
use safetensors::{Dtype, SafeTensors};
use std::path::Path;

pub const FORMAT: &str = "surftex-synth-checkpoint-1";

#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// Steps done.
    pub step: usize,
    pub texels: Vec<f32>,
    /// Adam's moments (empty while the scale runs L-BFGS).
    pub adam: Adam,
    /// L-BFGS's state, while the scale runs L-BFGS (`--optimizer lbfgs`).
    pub lbfgs: Option<Lbfgs>,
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
        Checkpoint { step: 0, texels, adam: Adam::new(n), lbfgs: None, losses: Vec::new(), loss_parts: Vec::new(), fingerprint, scale: 0 }
    }

    /// The checkpoint as safetensors bytes (what [`Checkpoint::write`] writes).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let mut v = Vec::new();
        self.write_to(&mut v).map_err(|e| Error::Internal(format!("checkpoint: {e}")))?;
        Ok(v)
    }

    /// Write the checkpoint to `path` atomically, streaming the tensors from the state (no
    /// serialized copy in memory: at 2048² L-BFGS's history alone is 65 MB a pair).
    pub fn write(&self, path: &Path) -> Result<std::path::PathBuf> {
        crate::atomic::write_with(path, |w| self.write_to(w))
    }

    /// The safetensors layout, written by hand so that nothing is copied: an 8-byte header
    /// length, the header (compact JSON, keys sorted, so two identical states give the same
    /// bytes; padded with spaces to a multiple of 8), then the tensors' bytes in header order,
    /// the f64 ones first (8-byte aligned).
    fn write_to(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
        let n = self.texels.len();
        let losses: Vec<u8> = self.losses.iter().flat_map(|v| v.to_le_bytes()).collect();
        let parts: Vec<u8> = self.loss_parts.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        let mut tensors: Vec<(&str, &str, Vec<usize>, &[u8])> = vec![("losses", "F64", vec![self.losses.len()], &losses)];
        if !self.loss_parts.is_empty() {
            tensors.push(("loss_parts", "F64", vec![self.loss_parts.len(), 2], &parts));
        }
        tensors.push(("texels", "F32", vec![n], f32_bytes(&self.texels)));
        tensors.push(("adam_m", "F32", vec![self.adam.m.len()], f32_bytes(&self.adam.m)));
        tensors.push(("adam_v", "F32", vec![self.adam.v.len()], f32_bytes(&self.adam.v)));
        if let Some(l) = &self.lbfgs {
            tensors.push(("lbfgs_g", "F32", vec![l.g.len()], f32_bytes(&l.g)));
            tensors.push(("lbfgs_s", "F32", vec![l.pairs(), n], f32_bytes(&l.s)));
            tensors.push(("lbfgs_y", "F32", vec![l.pairs(), n], f32_bytes(&l.y)));
        }
        let mut meta = serde_json::Map::new();
        let mut put = |k: &str, v: String| {
            meta.insert(k.to_string(), serde_json::Value::String(v));
        };
        put("format", FORMAT.to_string());
        put("step", self.step.to_string());
        put("adam_t", self.adam.t.to_string());
        put("fingerprint", self.fingerprint.clone());
        put("scale", self.scale.to_string());
        if let Some(l) = &self.lbfgs {
            // f64s by their bits: exact, whatever the formatting.
            put("lbfgs_memory", l.memory.to_string());
            put("lbfgs_f", l.f.to_bits().to_string());
            put("lbfgs_trials", l.trials.to_string());
            put("lbfgs_alpha", l.alpha.to_bits().to_string());
        }
        let mut top = serde_json::Map::new();
        top.insert("__metadata__".to_string(), serde_json::Value::Object(meta));
        let mut at = 0usize;
        for (name, dtype, shape, bytes) in &tensors {
            top.insert(
                name.to_string(),
                serde_json::json!({ "dtype": dtype, "shape": shape, "data_offsets": [at, at + bytes.len()] }),
            );
            at += bytes.len();
        }
        let mut header = canonical(&serde_json::Value::Object(top)).into_bytes();
        header.resize(header.len().div_ceil(8) * 8, b' ');
        w.write_all(&(header.len() as u64).to_le_bytes())?;
        w.write_all(&header)?;
        for (_, _, _, bytes) in &tensors {
            w.write_all(bytes)?;
        }
        Ok(())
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
        let lbfgs = if meta.contains_key("lbfgs_memory") {
            let n = texels.len();
            let rows = |k: &str| -> Result<Vec<f32>> {
                let v = f32s(k)?;
                if n == 0 || v.len() % n != 0 {
                    return Err(bad(format!("{k} is not a list of texel vectors")));
                }
                Ok(v)
            };
            let l = Lbfgs {
                memory: num("lbfgs_memory")? as usize,
                n,
                s: rows("lbfgs_s")?,
                y: rows("lbfgs_y")?,
                g: f32s("lbfgs_g")?,
                f: f64::from_bits(num("lbfgs_f")?),
                trials: num("lbfgs_trials")? as u32,
                alpha: f64::from_bits(num("lbfgs_alpha")?),
            };
            if l.s.len() != l.y.len() || l.pairs() > l.memory || l.memory == 0 || (!l.g.is_empty() && l.g.len() != n) {
                return Err(bad("inconsistent L-BFGS state".into()));
            }
            Some(l)
        } else {
            None
        };
        let adam_n = if lbfgs.is_some() { 0 } else { texels.len() };
        if m.len() != adam_n || v.len() != adam_n || losses.len() != step {
            return Err(bad("inconsistent sizes".into()));
        }
        let mut adam = Adam::new(adam_n);
        adam.m = m;
        adam.v = v;
        adam.t = num("adam_t")?;
        let fingerprint = meta.get("fingerprint").cloned().ok_or_else(|| bad("missing fingerprint".into()))?;
        // Checkpoints from before coarse-to-fine runs have no scale: they are single-scale.
        let scale = if meta.contains_key("scale") { num("scale")? as usize } else { 0 };
        Ok(Checkpoint { step, texels, adam, lbfgs, losses, loss_parts, fingerprint, scale })
    }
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
