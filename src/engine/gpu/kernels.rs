//! The compute pipelines of the GPU engine and how a pass is recorded.
//!
//! The matrix products share one tiled GEMM (`shaders/gemm_core.wgsl`); each op's file in
//! `shaders/` is its prefix: the bindings and how A and B elements are fetched (the surface
//! gathers for the convolutions) and where C goes. Pipelines use the layouts wgpu derives from
//! the shaders, and every bind group is made once, when the engine is built.
//!
//! Buffers larger than the adapter binds in one piece are split ([`Split`]): a logical buffer
//! is a list of parts of [`Split::part_elems`] elements each, and a shader reads and writes
//! it only through `ld_NAME(i)` / `st_NAME(i, v)` with the logical element index. Each storage
//! declaration line of a shader (`@group(0) @binding(N) var<storage, …> NAME: array<T>;`) is
//! rewritten, for the number of parts of the buffer a pass binds there, into one binding per
//! part (`N + 16·part`) and those two accessors. With one part the accessor is a plain index,
//! so the unsplit path is the code it always was; with several only the addressing differs,
//! never the arithmetic or its order, so split and unsplit results have the same bits.

use crate::error::{Error, Result};
use std::collections::HashMap;
use std::fmt::Write as _;

const GEMM_CORE: &str = include_str!("../../../shaders/gemm_core.wgsl");
const GEMM_NARROW: &str = include_str!("../../../shaders/gemm_narrow.wgsl");
/// Output tile of the GEMM core (BM = BN in gemm_core.wgsl).
pub const GEMM_TILE: u32 = 64;
/// Output tile of the narrow GEMM core (gemm_narrow.wgsl): rows × columns. Products with at
/// most `NARROW_TILE[1]` columns use it.
pub const NARROW_TILE: [u32; 2] = [128, 4];
/// Threads per workgroup of the point-wise passes.
pub const POINTWISE_GROUP: u32 = 256;
/// Rows per split-K chunk of a Gram matrix. Fixed (never derived from the hardware), so the
/// reduction order, and hence every bit of the Gram, is a function of the shapes only.
pub const GRAM_CHUNK: u32 = 4096;
/// Binding numbers of a split buffer's parts: `N + BINDING_STRIDE · part` (every shader's
/// logical bindings are below 16).
const BINDING_STRIDE: u32 = 16;
/// The most parts one logical buffer may be split into (bindings stay within the WebGPU
/// default of 1000 per bind group).
pub const MAX_PARTS: u64 = 48;

/// The ops; each is one shader file and entry point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Op {
    ConvForward,
    ConvBackward,
    /// The same product on the narrow GEMM core (at most 4 output channels).
    ConvBackwardNarrow,
    GramPartial,
    FeatureGrad,
    GramLoss,
    /// The same pass with its loss tree's first levels on subgroup shuffles (the same bits).
    GramLossSubgroup,
    Preprocess,
    PreprocessBackward,
    PoolForward,
    PoolBackward,
    ReluMask,
    Adam,
}

impl Op {
    /// (shader source, entry point, the GEMM core appended if any).
    fn source(self) -> (&'static str, &'static str, Option<&'static str>) {
        let pw = include_str!("../../../shaders/pointwise.wgsl");
        match self {
            Op::ConvForward => (include_str!("../../../shaders/conv_forward.wgsl"), "main", Some(GEMM_CORE)),
            Op::ConvBackward => (include_str!("../../../shaders/conv_backward.wgsl"), "main", Some(GEMM_CORE)),
            Op::ConvBackwardNarrow => (include_str!("../../../shaders/conv_backward.wgsl"), "main", Some(GEMM_NARROW)),
            Op::GramPartial => (include_str!("../../../shaders/gram_partial.wgsl"), "main", Some(GEMM_CORE)),
            Op::FeatureGrad => (include_str!("../../../shaders/feature_grad.wgsl"), "main", Some(GEMM_CORE)),
            Op::GramLoss => (include_str!("../../../shaders/gram_loss.wgsl"), "main", None),
            Op::GramLossSubgroup => (include_str!("../../../shaders/gram_loss_subgroup.wgsl"), "main", None),
            Op::Preprocess => (pw, "preprocess", None),
            Op::PreprocessBackward => (pw, "preprocess_backward", None),
            Op::PoolForward => (pw, "pool_forward", None),
            Op::PoolBackward => (pw, "pool_backward", None),
            Op::ReluMask => (pw, "relu_mask", None),
            Op::Adam => (pw, "adam", None),
        }
    }
}

/// A logical storage buffer on the device, in one part or several.
pub struct Split {
    pub parts: Vec<wgpu::Buffer>,
    /// Elements (4 bytes each) of every part but the last.
    pub part_elems: u64,
    /// Elements of the whole buffer.
    pub elems: u64,
}

impl Split {
    /// (part, element offset within it, elements) covering `[start, start + len)`.
    pub fn ranges(&self, start: u64, len: u64) -> Vec<(usize, u64, u64)> {
        let mut out = Vec::new();
        let (mut at, end) = (start, start + len);
        while at < end {
            let p = at / self.part_elems;
            let within = at - p * self.part_elems;
            let n = (self.part_elems - within).min(end - at);
            out.push((p as usize, within, n));
            at += n;
        }
        out
    }
}

/// One storage declaration of a shader, as parsed from its line.
struct Decl {
    binding: u32,
    access: &'static str,
    name: String,
    ty: String,
}

fn parse_decl(line: &str) -> Option<Decl> {
    let rest = line.trim().strip_prefix("@group(0) @binding(")?;
    let (n, rest) = rest.split_once(')')?;
    let rest = rest.trim().strip_prefix("var<storage, ")?;
    let (access, rest) = rest.split_once('>')?;
    let access = match access.trim() {
        "read" => "read",
        "read_write" => "read_write",
        _ => return None,
    };
    let (name, rest) = rest.split_once(':')?;
    let ty = rest.trim().strip_prefix("array<")?.split_once('>')?.0;
    Some(Decl { binding: n.parse().ok()?, access, name: name.trim().to_string(), ty: ty.to_string() })
}

/// `source` with every storage declaration expanded for `parts[binding]` parts (1 where
/// absent) of `part_elems` elements each.
fn expand(source: &str, parts: &HashMap<u32, u32>, part_elems: u64) -> String {
    let mut out = String::with_capacity(source.len() + 1024);
    for line in source.lines() {
        let Some(d) = parse_decl(line) else {
            out.push_str(line);
            out.push('\n');
            continue;
        };
        let k = parts.get(&d.binding).copied().unwrap_or(1).max(1);
        let (b, a, name, ty) = (d.binding, d.access, &d.name, &d.ty);
        for p in 0..k {
            let _ = writeln!(out, "@group(0) @binding({}) var<storage, {a}> {name}_p{p}: array<{ty}>;", b + BINDING_STRIDE * p);
        }
        // Part p holds elements [p·E, (p+1)·E); the last part the rest.
        let pick = |body: &dyn Fn(u32, &str) -> String| -> String {
            let mut s = String::new();
            for p in 0..k - 1 {
                let _ = write!(s, "if (i < {}u) {{ {} }} ", (p as u64 + 1) * part_elems, body(p, &format!("i - {}u", p as u64 * part_elems)));
            }
            let last = k - 1;
            let idx = if last == 0 { "i".to_string() } else { format!("i - {}u", last as u64 * part_elems) };
            s.push_str(&body(last, &idx));
            s
        };
        let _ = writeln!(out, "fn ld_{name}(i: u32) -> {ty} {{ {} }}", pick(&|p, idx| format!("return {name}_p{p}[{idx}];")));
        if a == "read_write" {
            let _ = writeln!(out, "fn st_{name}(i: u32, v: {ty}) {{ {} }}", pick(&|p, idx| format!("{name}_p{p}[{idx}] = v; return;")));
        }
    }
    out
}

/// The pipelines, made on first use for each layout of parts (one per op when nothing is
/// split) and kept.
pub struct Kernels {
    part_elems: u64,
    max_storage: u32,
    /// The subgroup width the subgroup ops are written for (0: none are made).
    subgroup_width: u32,
    cache: HashMap<(Op, Vec<(u32, u32)>), wgpu::ComputePipeline>,
}

impl Kernels {
    /// Kernels whose split buffers have `part_elems` elements per part, on an adapter that
    /// allows `max_storage` storage buffers per shader stage.
    pub fn new(part_elems: u64, max_storage: u32) -> Kernels {
        Kernels { part_elems, max_storage, subgroup_width: 0, cache: HashMap::new() }
    }

    /// Kernels whose subgroup ops use blocks of `width` lanes (a power of two no larger than
    /// the adapter's smallest subgroup size; see `GpuContext::subgroup_width`).
    pub fn with_subgroup_width(mut self, width: u32) -> Kernels {
        self.subgroup_width = width;
        self
    }

    fn pipeline(&mut self, device: &wgpu::Device, op: Op, key: Vec<(u32, u32)>) -> Result<wgpu::ComputePipeline> {
        if let Some(p) = self.cache.get(&(op, key.clone())) {
            return Ok(p.clone());
        }
        let (prefix, entry, gemm) = op.source();
        let parts: HashMap<u32, u32> = key.iter().copied().collect();
        let mut source = expand(prefix, &parts, self.part_elems);
        if op == Op::GramLossSubgroup {
            if !(2..=128).contains(&self.subgroup_width) || !self.subgroup_width.is_power_of_two() {
                return Err(Error::Internal(format!("subgroup width {} for {op:?}", self.subgroup_width)));
            }
            source = source.replace("const W: u32 = 8u;", &format!("const W: u32 = {}u;", self.subgroup_width));
        }
        if let Some(core) = gemm {
            source.push('\n');
            source.push_str(core);
        }
        let label = format!("{op:?}");
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some(&label), source: wgpu::ShaderSource::Wgsl(source.into()) });
        let p = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(&label),
            layout: None,
            module: &module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Internal(format!("GPU engine shader {label}: {e}")));
        }
        self.cache.insert((op, key), p.clone());
        Ok(p)
    }
}

/// One recorded dispatch: a pipeline, its bind group (made once) and its grid.
pub struct Pass {
    pub pipeline: wgpu::ComputePipeline,
    pub bind_group: wgpu::BindGroup,
    pub groups: [u32; 3],
}

impl Pass {
    /// A pass of `op` with the uniform `params` at binding 0 and `buffers` (binding, buffer),
    /// in a grid of `groups`. An input error when the pass binds more storage buffers (parts
    /// counted) than the adapter allows in one shader.
    pub fn new(
        device: &wgpu::Device,
        k: &mut Kernels,
        op: Op,
        params: &wgpu::Buffer,
        buffers: &[(u32, &Split)],
        groups: [u32; 3],
    ) -> Result<Pass> {
        let key: Vec<(u32, u32)> = buffers.iter().filter(|(_, s)| s.parts.len() > 1).map(|&(b, s)| (b, s.parts.len() as u32)).collect();
        let bound: usize = buffers.iter().map(|(_, s)| s.parts.len()).sum();
        if bound > k.max_storage as usize {
            return Err(Error::input(
                "--engine",
                format!(
                    "the {op:?} pass needs {bound} storage buffers (its large buffers split to fit the adapter's binding size), \
                     the adapter allows {} per shader; use a lower resolution or --engine cpu",
                    k.max_storage
                ),
            ));
        }
        let pipeline = k.pipeline(device, op, key)?;
        let layout = pipeline.get_bind_group_layout(0);
        let mut entries = vec![wgpu::BindGroupEntry { binding: 0, resource: params.as_entire_binding() }];
        for &(binding, s) in buffers {
            for (p, b) in s.parts.iter().enumerate() {
                entries.push(wgpu::BindGroupEntry { binding: binding + BINDING_STRIDE * p as u32, resource: b.as_entire_binding() });
            }
        }
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor { label: None, layout: &layout, entries: &entries });
        Ok(Pass { pipeline, bind_group, groups })
    }

    pub fn record(&self, pass: &mut wgpu::ComputePass<'_>) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.dispatch_workgroups(self.groups[0], self.groups[1], self.groups[2]);
    }
}

/// `count` workgroups as a 2D grid within `max_dim` per dimension (the shaders number them
/// x + y · num_workgroups.x; the few past `count` in the last row exit at once).
pub fn grid(count: u64, max_dim: u32) -> Result<[u32; 2]> {
    let count = count.max(1);
    let x = count.min(max_dim as u64);
    let y = count.div_ceil(x);
    if y > max_dim as u64 {
        return Err(Error::Internal(format!("{count} workgroups exceed the adapter's {max_dim}² grid")));
    }
    Ok([x as u32, y as u32])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declarations_expand_into_parts_and_accessors() {
        let src = "@group(0) @binding(1) var<storage, read> x: array<f32>;\n@group(0) @binding(6) var<storage, read_write> y: array<u32>;\nfn f() {}\n";
        let one = expand(src, &HashMap::new(), 100);
        assert!(one.contains("@group(0) @binding(1) var<storage, read> x_p0: array<f32>;"), "{one}");
        assert!(one.contains("fn ld_x(i: u32) -> f32 { return x_p0[i]; }"), "{one}");
        assert!(!one.contains("st_x"), "{one}");
        assert!(one.contains("fn st_y(i: u32, v: u32) { y_p0[i] = v; return; }"), "{one}");
        let three = expand(src, &HashMap::from([(1, 3)]), 100);
        assert!(three.contains("@binding(17) var<storage, read> x_p1") && three.contains("@binding(33) var<storage, read> x_p2"), "{three}");
        assert!(
            three.contains("fn ld_x(i: u32) -> f32 { if (i < 100u) { return x_p0[i - 0u]; } if (i < 200u) { return x_p1[i - 100u]; } return x_p2[i - 200u]; }"),
            "{three}"
        );
        assert!(three.contains("fn f() {}"));
    }

    #[test]
    fn ranges_cover_the_parts() {
        let s = Split { parts: Vec::new(), part_elems: 10, elems: 25 };
        assert_eq!(s.ranges(0, 25), vec![(0, 0, 10), (1, 0, 10), (2, 0, 5)]);
        assert_eq!(s.ranges(7, 5), vec![(0, 7, 3), (1, 0, 2)]);
        assert_eq!(s.ranges(3, 0), vec![]);
    }
}
