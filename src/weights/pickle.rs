//! A restricted unpickler for PyTorch checkpoints: it builds plain values (dicts, lists,
//! tuples, scalars) and tensor *references* (storage key, dtype, offset, size, stride), and
//! never runs anything. Written here because the pickle crates on crates.io (`serde-pickle`)
//! refuse the `GLOBAL` / `REDUCE` / `BINPERSID` opcodes every `torch.save` file uses, and the one
//! thing we need from those opcodes is the tensor reference: an unknown global is kept as an
//! inert name, never resolved.
//!
//! Covers pickle protocols 2–5 as `torch.save` writes them (zip format since PyTorch 1.6, and the
//! legacy sequential format torchvision's older checkpoints use).

use std::collections::HashMap;

/// A storage dtype (from the storage class name, e.g. `torch.FloatStorage`, or the dtype global).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum StorageDtype {
    F32,
    F16,
    BF16,
    F64,
    Other,
}

impl StorageDtype {
    pub fn size(self) -> usize {
        match self {
            StorageDtype::F32 => 4,
            StorageDtype::F16 | StorageDtype::BF16 => 2,
            StorageDtype::F64 => 8,
            StorageDtype::Other => 1,
        }
    }
    fn from_name(name: &str) -> StorageDtype {
        match name {
            "FloatStorage" | "float32" | "float" => StorageDtype::F32,
            "HalfStorage" | "float16" | "half" => StorageDtype::F16,
            "BFloat16Storage" | "bfloat16" => StorageDtype::BF16,
            "DoubleStorage" | "float64" | "double" => StorageDtype::F64,
            _ => StorageDtype::Other,
        }
    }
}

/// A tensor as the pickle describes it: a view into a storage stored elsewhere in the file.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct TensorRef {
    /// The storage's key (a file `data/<key>` in the zip format).
    pub key: String,
    pub dtype: StorageDtype,
    /// The storage dtype's class name, for error messages.
    pub dtype_name: String,
    pub offset: usize,
    pub size: Vec<usize>,
    pub stride: Vec<usize>,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Value {
    None,
    Bool(bool),
    Int(i64),
    /// An integer too long for i64 (LONG1 / LONG4), little-endian two's complement bytes.
    BigInt(Vec<u8>),
    Float(f64),
    Str(String),
    Bytes(Vec<u8>),
    List(Vec<Value>),
    Tuple(Vec<Value>),
    /// Insertion-ordered, as Python dicts are.
    Dict(Vec<(Value, Value)>),
    /// `module.name`, unresolved.
    Global(String),
    /// A call to an unknown global (REDUCE / NEWOBJ), kept inert.
    Object(String, Vec<Value>),
    /// A persistent id (`BINPERSID`), as torch writes for storages.
    PersistentId(Box<Value>),
    Tensor(TensorRef),
    /// Internal: the stack mark.
    Mark,
}

impl Value {
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }
    fn as_usize(&self) -> Option<usize> {
        match self {
            Value::Int(i) if *i >= 0 => Some(*i as usize),
            _ => None,
        }
    }
    fn as_usizes(&self) -> Option<Vec<usize>> {
        match self {
            Value::Tuple(v) | Value::List(v) => v.iter().map(Value::as_usize).collect(),
            _ => None,
        }
    }
}

/// Unpickle one pickle from the start of `data`; returns the value and the bytes consumed.
pub(crate) fn load(data: &[u8]) -> Result<(Value, usize), String> {
    Unpickler { data, pos: 0, stack: Vec::new(), memo: HashMap::new() }.run()
}

struct Unpickler<'a> {
    data: &'a [u8],
    pos: usize,
    stack: Vec<Value>,
    memo: HashMap<u32, Value>,
}

impl<'a> Unpickler<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len()).ok_or("pickle ends early")?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4")))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }
    fn pop(&mut self) -> Result<Value, String> {
        self.stack.pop().ok_or_else(|| "pickle stack underflow".to_string())
    }
    fn top(&mut self) -> Result<&mut Value, String> {
        self.stack.last_mut().ok_or_else(|| "pickle stack underflow".to_string())
    }
    /// Pop everything above the topmost mark (and the mark).
    fn pop_mark(&mut self) -> Result<Vec<Value>, String> {
        let m = self.stack.iter().rposition(|v| *v == Value::Mark).ok_or("pickle mark missing")?;
        let items = self.stack.split_off(m + 1);
        self.stack.pop();
        Ok(items)
    }
    fn string(&mut self, n: usize) -> Result<String, String> {
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| "pickle string is not UTF-8".to_string())
    }
    fn line(&mut self) -> Result<String, String> {
        let rest = &self.data[self.pos..];
        let n = rest.iter().position(|&b| b == b'\n').ok_or("pickle GLOBAL without newline")?;
        let s = self.string(n)?;
        self.pos += 1;
        Ok(s)
    }
    fn memo_put(&mut self, k: u32) -> Result<(), String> {
        let v = self.stack.last().cloned().ok_or("pickle memo of empty stack")?;
        self.memo.insert(k, v);
        Ok(())
    }
    fn memo_get(&mut self, k: u32) -> Result<(), String> {
        let v = self.memo.get(&k).cloned().ok_or_else(|| format!("pickle memo {k} missing"))?;
        self.stack.push(v);
        Ok(())
    }

    fn run(mut self) -> Result<(Value, usize), String> {
        loop {
            let op = self.u8()?;
            match op {
                0x80 => {
                    let p = self.u8()?;
                    if p > 5 {
                        return Err(format!("pickle protocol {p} is newer than 5"));
                    }
                }
                0x95 => {
                    self.u64()?; // FRAME: a length hint only
                }
                b'.' => {
                    let v = self.pop()?;
                    return Ok((v, self.pos));
                }
                b'(' => self.stack.push(Value::Mark),
                b'}' => self.stack.push(Value::Dict(Vec::new())),
                b']' => self.stack.push(Value::List(Vec::new())),
                b')' => self.stack.push(Value::Tuple(Vec::new())),
                b'N' => self.stack.push(Value::None),
                0x88 => self.stack.push(Value::Bool(true)),
                0x89 => self.stack.push(Value::Bool(false)),
                b'K' => {
                    let v = self.u8()? as i64;
                    self.stack.push(Value::Int(v))
                }
                b'M' => {
                    let b = self.take(2)?;
                    self.stack.push(Value::Int(u16::from_le_bytes([b[0], b[1]]) as i64))
                }
                b'J' => {
                    let v = self.u32()? as i32 as i64;
                    self.stack.push(Value::Int(v))
                }
                0x8a | 0x8b => {
                    let n = if op == 0x8a { self.u8()? as usize } else { self.u32()? as usize };
                    let b = self.take(n)?;
                    let v = if n == 0 {
                        Value::Int(0)
                    } else if n <= 8 {
                        let fill = if b[n - 1] & 0x80 != 0 { 0xff } else { 0 };
                        let mut buf = [fill; 8];
                        buf[..n].copy_from_slice(b);
                        Value::Int(i64::from_le_bytes(buf))
                    } else {
                        Value::BigInt(b.to_vec())
                    };
                    self.stack.push(v)
                }
                b'G' => {
                    let v = f64::from_be_bytes(self.take(8)?.try_into().expect("8"));
                    self.stack.push(Value::Float(v))
                }
                b'X' => {
                    let n = self.u32()? as usize;
                    let s = self.string(n)?;
                    self.stack.push(Value::Str(s))
                }
                0x8c => {
                    let n = self.u8()? as usize;
                    let s = self.string(n)?;
                    self.stack.push(Value::Str(s))
                }
                0x8d => {
                    let n = self.u64()? as usize;
                    let s = self.string(n)?;
                    self.stack.push(Value::Str(s))
                }
                b'T' | b'U' => {
                    // Python 2 str: bytes that torch only uses for ASCII keys.
                    let n = if op == b'T' { self.u32()? as usize } else { self.u8()? as usize };
                    let s = String::from_utf8_lossy(self.take(n)?).into_owned();
                    self.stack.push(Value::Str(s))
                }
                b'B' | b'C' | 0x8e => {
                    let n = match op {
                        b'B' => self.u32()? as usize,
                        b'C' => self.u8()? as usize,
                        _ => self.u64()? as usize,
                    };
                    let b = self.take(n)?.to_vec();
                    self.stack.push(Value::Bytes(b))
                }
                b'q' => {
                    let k = self.u8()? as u32;
                    self.memo_put(k)?
                }
                b'r' => {
                    let k = self.u32()?;
                    self.memo_put(k)?
                }
                0x94 => {
                    let k = self.memo.len() as u32;
                    self.memo_put(k)?
                }
                b'h' => {
                    let k = self.u8()? as u32;
                    self.memo_get(k)?
                }
                b'j' => {
                    let k = self.u32()?;
                    self.memo_get(k)?
                }
                b'0' => {
                    self.pop()?;
                }
                b'1' => {
                    self.pop_mark()?;
                }
                b'2' => {
                    let v = self.top()?.clone();
                    self.stack.push(v)
                }
                b't' => {
                    let items = self.pop_mark()?;
                    self.stack.push(Value::Tuple(items))
                }
                0x85..=0x87 => {
                    let n = (op - 0x84) as usize;
                    if self.stack.len() < n {
                        return Err("pickle stack underflow".into());
                    }
                    let items = self.stack.split_off(self.stack.len() - n);
                    self.stack.push(Value::Tuple(items))
                }
                b'l' => {
                    let items = self.pop_mark()?;
                    self.stack.push(Value::List(items))
                }
                b'd' => {
                    let items = self.pop_mark()?;
                    let d = pairs(items)?;
                    self.stack.push(Value::Dict(d))
                }
                b'a' => {
                    let v = self.pop()?;
                    match self.top()? {
                        Value::List(l) => l.push(v),
                        _ => return Err("pickle APPEND to a non-list".into()),
                    }
                }
                b'e' => {
                    let items = self.pop_mark()?;
                    match self.top()? {
                        Value::List(l) => l.extend(items),
                        _ => return Err("pickle APPENDS to a non-list".into()),
                    }
                }
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    match self.top()? {
                        Value::Dict(d) => d.push((k, v)),
                        _ => return Err("pickle SETITEM on a non-dict".into()),
                    }
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    let kv = pairs(items)?;
                    match self.top()? {
                        Value::Dict(d) => d.extend(kv),
                        _ => return Err("pickle SETITEMS on a non-dict".into()),
                    }
                }
                b'c' => {
                    let module = self.line()?;
                    let name = self.line()?;
                    self.stack.push(Value::Global(format!("{module}.{name}")))
                }
                0x93 => {
                    let name = self.pop()?;
                    let module = self.pop()?;
                    match (module, name) {
                        (Value::Str(m), Value::Str(n)) => self.stack.push(Value::Global(format!("{m}.{n}"))),
                        _ => return Err("pickle STACK_GLOBAL without strings".into()),
                    }
                }
                b'Q' => {
                    let pid = self.pop()?;
                    self.stack.push(Value::PersistentId(Box::new(pid)))
                }
                b'R' | 0x81 => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    let v = reduce(callable, args)?;
                    self.stack.push(v)
                }
                b'b' => {
                    // BUILD: set an object's state. Nothing we keep has state that matters
                    // (a state dict's `_metadata`), so it is dropped.
                    self.pop()?;
                }
                other => return Err(format!("unsupported pickle opcode 0x{other:02x} at byte {}", self.pos - 1)),
            }
        }
    }
}

fn pairs(items: Vec<Value>) -> Result<Vec<(Value, Value)>, String> {
    if !items.len().is_multiple_of(2) {
        return Err("pickle dict items are not pairs".into());
    }
    let mut it = items.into_iter();
    let mut out = Vec::new();
    while let (Some(k), Some(v)) = (it.next(), it.next()) {
        out.push((k, v));
    }
    Ok(out)
}

/// Apply a global to arguments, for the few globals a state dict is made of.
fn reduce(callable: Value, args: Value) -> Result<Value, String> {
    let Value::Global(name) = callable else {
        return Err("pickle REDUCE of a non-global".into());
    };
    let args = match args {
        Value::Tuple(a) => a,
        other => vec![other],
    };
    match name.as_str() {
        "collections.OrderedDict" | "builtins.dict" | "__builtin__.dict" => match args.into_iter().next() {
            None => Ok(Value::Dict(Vec::new())),
            Some(Value::List(items)) => items
                .into_iter()
                .map(|kv| match kv {
                    Value::Tuple(mut p) if p.len() == 2 => {
                        let v = p.pop().expect("2");
                        Ok((p.pop().expect("1"), v))
                    }
                    _ => Err("OrderedDict item is not a pair".to_string()),
                })
                .collect::<Result<_, _>>()
                .map(Value::Dict),
            Some(Value::Dict(d)) => Ok(Value::Dict(d)),
            Some(_) => Err("OrderedDict of an unexpected argument".into()),
        },
        // _rebuild_tensor_v2(storage, offset, size, stride, requires_grad, hooks[, metadata]);
        // _rebuild_tensor(storage, offset, size, stride) (checkpoints before PyTorch 0.4).
        "torch._utils._rebuild_tensor_v2" | "torch._utils._rebuild_tensor" => {
            if args.len() < 4 {
                return Err(format!("{name} with {} arguments", args.len()));
            }
            let (key, dtype, dtype_name) = storage_of(&args[0])?;
            let offset = args[1].as_usize().ok_or("tensor storage offset is not an integer")?;
            let size = args[2].as_usizes().ok_or("tensor size is not a tuple of integers")?;
            let stride = args[3].as_usizes().ok_or("tensor stride is not a tuple of integers")?;
            if size.len() != stride.len() {
                return Err("tensor size and stride differ in length".into());
            }
            Ok(Value::Tensor(TensorRef { key, dtype, dtype_name, offset, size, stride }))
        }
        // A Parameter around a tensor (whole-module pickles, some checkpoints).
        "torch._utils._rebuild_parameter" | "torch._utils._rebuild_parameter_with_state" => {
            args.into_iter().next().ok_or_else(|| "empty _rebuild_parameter".to_string())
        }
        _ => Ok(Value::Object(name, args)),
    }
}

/// `('storage', storage_type, key, location, numel[, view_metadata])` → (key, dtype, type name).
fn storage_of(v: &Value) -> Result<(String, StorageDtype, String), String> {
    let Value::PersistentId(pid) = v else {
        return Err("tensor storage is not a persistent id".into());
    };
    let Value::Tuple(t) = pid.as_ref() else {
        return Err("storage persistent id is not a tuple".into());
    };
    if t.len() < 5 || t[0].as_str() != Some("storage") {
        return Err("persistent id is not a storage".into());
    }
    let type_name = match &t[1] {
        Value::Global(g) => g.rsplit('.').next().unwrap_or("").to_string(),
        _ => return Err("storage type is not a global".into()),
    };
    let key = match &t[2] {
        Value::Str(s) => s.clone(),
        Value::Int(i) => i.to_string(),
        _ => return Err("storage key is not a string".into()),
    };
    Ok((key, StorageDtype::from_name(&type_name), type_name))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_python_pickles() {
        // pickle.dumps({'a': [1, -2, 3.5, None, True], 'b': ('x', b'yz', 2**70)}, protocol=2)
        let p: &[u8] = b"\x80\x02}q\x00(X\x01\x00\x00\x00aq\x01]q\x02(K\x01J\xfe\xff\xff\xffG@\x0c\x00\x00\x00\x00\x00\x00N\x88eX\x01\x00\x00\x00bq\x03X\x01\x00\x00\x00xq\x04c_codecs\nencode\nq\x05X\x02\x00\x00\x00yzq\x06X\x06\x00\x00\x00latin1q\x07\x86q\x08Rq\t\x8a\t\x00\x00\x00\x00\x00\x00\x00\x00@\x87q\nu.";
        let (v, n) = load(p).unwrap();
        assert_eq!(n, p.len());
        let Value::Dict(d) = v else { panic!() };
        assert_eq!(d[0].0, Value::Str("a".into()));
        assert_eq!(
            d[0].1,
            Value::List(vec![Value::Int(1), Value::Int(-2), Value::Float(3.5), Value::None, Value::Bool(true)])
        );
        let Value::Tuple(t) = &d[1].1 else { panic!() };
        assert_eq!(t[0], Value::Str("x".into()));
        assert!(matches!(&t[1], Value::Object(name, _) if name == "_codecs.encode"));
        assert_eq!(t[2], Value::BigInt(vec![0, 0, 0, 0, 0, 0, 0, 0, 0x40]));
    }

    #[test]
    fn refuses_truncated_and_unknown() {
        assert!(load(b"\x80\x02}q\x00(X\x05\x00\x00").is_err());
        assert!(load(b"\x80\x02\xff").is_err());
        assert!(load(b"").is_err());
    }
}
