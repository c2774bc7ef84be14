//! ONNX importer: the conv stack of a VGG ONNX model (the ONNX model zoo's VGG16/19, tf2onnx
//! exports of Keras' VGG16 such as the default weights' source).
//!
//! The conv layers are the graph's `Conv` nodes in graph order (ONNX requires topological
//! order), grouped into blocks by the `MaxPool`/`AveragePool` nodes between them; everything
//! after the fifth pooling (the classifier) is ignored. Names are never guessed. ONNX `Conv` is
//! cross-correlation with OIHW weights, exactly the native layout; tf2onnx has already turned
//! Keras' HWIO kernels into OIHW, so weights are taken as they are.

use super::stack::RawConv;
use super::{Imported, Preprocessing};
use crate::error::{Error, Result};
use prost::Message;
use std::collections::HashMap;
use std::path::Path;

// The subset of onnx.proto (proto2, IR version ≥ 3) this importer reads. Hand-declared: the
// messages are few and stable, and a build-time protoc is one more tool to install. Field
// numbers are onnx.proto's; fields not declared are skipped by prost.

#[derive(Clone, PartialEq, Message)]
pub struct ModelProto {
    #[prost(int64, tag = "1")]
    pub ir_version: i64,
    #[prost(string, tag = "2")]
    pub producer_name: String,
    #[prost(string, tag = "3")]
    pub producer_version: String,
    #[prost(message, optional, tag = "7")]
    pub graph: Option<GraphProto>,
    #[prost(message, repeated, tag = "8")]
    pub opset_import: Vec<OperatorSetIdProto>,
}

#[derive(Clone, PartialEq, Message)]
pub struct OperatorSetIdProto {
    #[prost(string, tag = "1")]
    pub domain: String,
    #[prost(int64, tag = "2")]
    pub version: i64,
}

#[derive(Clone, PartialEq, Message)]
pub struct GraphProto {
    #[prost(message, repeated, tag = "1")]
    pub node: Vec<NodeProto>,
    #[prost(string, tag = "2")]
    pub name: String,
    #[prost(message, repeated, tag = "5")]
    pub initializer: Vec<TensorProto>,
}

#[derive(Clone, PartialEq, Message)]
pub struct NodeProto {
    #[prost(string, repeated, tag = "1")]
    pub input: Vec<String>,
    #[prost(string, repeated, tag = "2")]
    pub output: Vec<String>,
    #[prost(string, tag = "3")]
    pub name: String,
    #[prost(string, tag = "4")]
    pub op_type: String,
    #[prost(message, repeated, tag = "5")]
    pub attribute: Vec<AttributeProto>,
    #[prost(string, tag = "7")]
    pub domain: String,
}

#[derive(Clone, PartialEq, Message)]
pub struct AttributeProto {
    #[prost(string, tag = "1")]
    pub name: String,
    #[prost(float, tag = "2")]
    pub f: f32,
    #[prost(int64, tag = "3")]
    pub i: i64,
    #[prost(bytes = "vec", tag = "4")]
    pub s: Vec<u8>,
    #[prost(message, optional, tag = "5")]
    pub t: Option<TensorProto>,
    #[prost(float, repeated, packed = "false", tag = "7")]
    pub floats: Vec<f32>,
    #[prost(int64, repeated, packed = "false", tag = "8")]
    pub ints: Vec<i64>,
}

#[derive(Clone, PartialEq, Message)]
pub struct TensorProto {
    #[prost(int64, repeated, packed = "false", tag = "1")]
    pub dims: Vec<i64>,
    #[prost(int32, tag = "2")]
    pub data_type: i32,
    #[prost(float, repeated, tag = "4")]
    pub float_data: Vec<f32>,
    #[prost(int32, repeated, tag = "5")]
    pub int32_data: Vec<i32>,
    #[prost(string, tag = "8")]
    pub name: String,
    #[prost(bytes = "vec", tag = "9")]
    pub raw_data: Vec<u8>,
    #[prost(double, repeated, tag = "10")]
    pub double_data: Vec<f64>,
    #[prost(message, repeated, tag = "13")]
    pub external_data: Vec<StringStringEntryProto>,
    #[prost(int32, tag = "14")]
    pub data_location: i32,
}

#[derive(Clone, PartialEq, Message)]
pub struct StringStringEntryProto {
    #[prost(string, tag = "1")]
    pub key: String,
    #[prost(string, tag = "2")]
    pub value: String,
}

// TensorProto.DataType values we convert to f32.
const FLOAT: i32 = 1;
const FLOAT16: i32 = 10;
const DOUBLE: i32 = 11;
const BFLOAT16: i32 = 16;
const EXTERNAL: i32 = 1;

/// Read the conv stack of an ONNX model.
pub(crate) fn read(path: &Path) -> Result<Imported> {
    let bytes = std::fs::read(path).map_err(|e| Error::input(path, format!("cannot read: {e}")))?;
    let model = ModelProto::decode(bytes.as_slice())
        .map_err(|e| Error::input(path, format!("not an ONNX model (protobuf decoding failed: {e})")))?;
    drop(bytes);
    let graph = model.graph.as_ref().ok_or_else(|| Error::input(path, "ONNX model without a graph"))?;
    let dir = path.parent().unwrap_or(Path::new("."));

    // Where a conv's weight can come from: initializers, Constant nodes, and Identity aliases.
    let mut tensors: HashMap<&str, &TensorProto> = graph.initializer.iter().map(|t| (t.name.as_str(), t)).collect();
    let mut alias: HashMap<&str, &str> = HashMap::new();
    for n in &graph.node {
        if n.op_type == "Constant" && n.output.len() == 1 {
            if let Some(t) = n.attribute.iter().find(|a| a.name == "value").and_then(|a| a.t.as_ref()) {
                tensors.insert(n.output[0].as_str(), t);
            }
        }
        if n.op_type == "Identity" && n.input.len() == 1 && n.output.len() == 1 {
            alias.insert(n.output[0].as_str(), n.input[0].as_str());
        }
    }
    let resolve = |name: &str| -> Option<&TensorProto> {
        let mut name = name;
        for _ in 0..16 {
            if let Some(t) = tensors.get(name) {
                return Some(*t);
            }
            name = alias.get(name)?;
        }
        None
    };

    // Structure first (so that a wrong layout is reported as such), values second.
    let mut groups: Vec<Vec<&NodeProto>> = Vec::new();
    let mut current: Vec<&NodeProto> = Vec::new();
    for n in &graph.node {
        if groups.len() == 5 {
            break; // the classifier follows
        }
        match n.op_type.as_str() {
            "Conv" => current.push(n),
            "MaxPool" | "AveragePool" if !current.is_empty() => groups.push(std::mem::take(&mut current)),
            "BatchNormalization" if !current.is_empty() => {
                return Err(Error::input(
                    path,
                    format!("node {:?} is a BatchNormalization inside the conv stack: batch-norm VGGs are not supported", n.name),
                ));
            }
            _ => {}
        }
    }
    if !current.is_empty() {
        groups.push(current);
    }
    if groups.is_empty() {
        return Err(Error::input(path, "ONNX graph has no Conv nodes"));
    }
    super::stack::arch_of(path, &groups.iter().map(|g| g.len()).collect::<Vec<_>>())?;
    let blocks = groups
        .iter()
        .map(|g| g.iter().map(|n| conv_layer(path, dir, n, &resolve)).collect::<Result<Vec<_>>>())
        .collect::<Result<Vec<_>>>()?;
    let producer = model.producer_name.to_ascii_lowercase();
    let (preprocessing, reason) = if producer.contains("tf2onnx") || producer.contains("keras") {
        (Preprocessing::CaffeBgr, format!("ONNX producer {:?} (Keras weights use caffe-bgr)", model.producer_name))
    } else {
        (
            Preprocessing::TorchRgb,
            format!("ONNX producer {:?} (not Keras: assumed torch-rgb, override with --preprocessing)", model.producer_name),
        )
    };
    Ok(Imported { blocks, format: "onnx", preprocessing, preprocessing_reason: reason })
}

fn conv_layer<'a>(
    path: &Path,
    dir: &Path,
    n: &NodeProto,
    resolve: &impl Fn(&str) -> Option<&'a TensorProto>,
) -> Result<RawConv> {
    let what = |msg: String| Error::input(path, format!("Conv node {:?}: {msg}", n.name));
    let attr = |k: &str| n.attribute.iter().find(|a| a.name == k);
    let ints = |k: &str| attr(k).map(|a| a.ints.clone());
    if let Some(g) = attr("group") {
        if g.i != 1 {
            return Err(what(format!("group = {}, a VGG conv has 1", g.i)));
        }
    }
    for k in ["strides", "dilations"] {
        if let Some(v) = ints(k) {
            if v.iter().any(|&s| s != 1) {
                return Err(what(format!("{k} = {v:?}, a VGG conv has 1")));
            }
        }
    }
    let auto_pad = attr("auto_pad").map(|a| String::from_utf8_lossy(&a.s).into_owned()).unwrap_or_default();
    let same = auto_pad == "SAME_UPPER" || auto_pad == "SAME_LOWER";
    let pads = ints("pads").unwrap_or_default();
    if !same && pads != [1, 1, 1, 1] {
        return Err(what(format!(
            "padding {:?} (auto_pad {:?}), a VGG conv pads 1 on every side",
            pads,
            if auto_pad.is_empty() { "NOTSET" } else { &auto_pad }
        )));
    }
    let (Some(wname), Some(bname)) = (n.input.get(1), n.input.get(2)) else {
        return Err(what("has no bias input (VGG convs have one)".into()));
    };
    let w = resolve(wname).ok_or_else(|| what(format!("weight {wname:?} is not an initializer or constant")))?;
    let b = resolve(bname).ok_or_else(|| what(format!("bias {bname:?} is not an initializer or constant")))?;
    let dims: Vec<usize> = w.dims.iter().map(|&d| d.max(0) as usize).collect();
    if let Some(k) = ints("kernel_shape") {
        if dims.len() != 4 || k.len() != 2 || k[0] as usize != dims[2] || k[1] as usize != dims[3] {
            return Err(what(format!("kernel_shape {k:?} does not match weight dims {dims:?}")));
        }
    }
    Ok(RawConv {
        source_name: n.name.clone(),
        dims,
        weight: values(path, dir, w)?,
        bias: values(path, dir, b)?,
    })
}

/// A tensor's values as f32, from raw_data, the typed fields or external data.
fn values(path: &Path, dir: &Path, t: &TensorProto) -> Result<Vec<f32>> {
    let count: usize = t.dims.iter().map(|&d| d.max(0) as usize).product();
    let bad = |msg: String| Error::input(path, format!("tensor {:?}: {msg}", t.name));
    let external;
    let raw: &[u8] = if t.data_location == EXTERNAL {
        let get = |k: &str| t.external_data.iter().find(|e| e.key == k).map(|e| e.value.as_str());
        let loc = get("location").ok_or_else(|| bad("external data without a location".into()))?;
        if Path::new(loc).is_absolute() || loc.split(['/', '\\']).any(|c| c == "..") {
            return Err(bad(format!("external data location {loc:?} is outside the model's directory")));
        }
        let file = dir.join(loc);
        let all = std::fs::read(&file).map_err(|e| Error::input(&file, format!("cannot read ONNX external data: {e}")))?;
        let off: usize = get("offset").map(|s| s.parse().unwrap_or(usize::MAX)).unwrap_or(0);
        let len: usize = get("length").map(|s| s.parse().unwrap_or(usize::MAX)).unwrap_or(all.len().saturating_sub(off));
        external = all
            .get(off..off.saturating_add(len))
            .ok_or_else(|| bad(format!("external data range {off}+{len} is outside {}", file.display())))?
            .to_vec();
        &external
    } else {
        &t.raw_data
    };
    let v: Vec<f32> = match t.data_type {
        FLOAT if !raw.is_empty() => super::native::f32s(raw),
        FLOAT => t.float_data.clone(),
        DOUBLE if !raw.is_empty() => raw.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8")) as f32).collect(),
        DOUBLE => t.double_data.iter().map(|&x| x as f32).collect(),
        FLOAT16 | BFLOAT16 => {
            let bits: Vec<u16> = if !raw.is_empty() {
                raw.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect()
            } else {
                t.int32_data.iter().map(|&x| x as u16).collect()
            };
            let widen = if t.data_type == FLOAT16 { super::floats::f16_bits } else { super::floats::bf16_bits };
            bits.into_iter().map(widen).collect()
        }
        other => return Err(bad(format!("data type {other} is not a floating-point type"))),
    };
    if v.len() != count {
        return Err(bad(format!("holds {} values for dims {:?}", v.len(), t.dims)));
    }
    Ok(v)
}
