//! The compute pipelines of the GPU engine and how a pass is recorded.
//!
//! The matrix products share one tiled GEMM (`shaders/gemm_core.wgsl`); each op's file in
//! `shaders/` is its prefix: the bindings and how A and B elements are fetched (the surface
//! gathers for the convolutions) and where C goes. Pipelines use the layouts wgpu derives from
//! the shaders, and every bind group is made once, when the engine is built.

use crate::error::{Error, Result};

const GEMM_CORE: &str = include_str!("../../../shaders/gemm_core.wgsl");
/// Output tile of the GEMM core (BM = BN in gemm_core.wgsl).
pub const GEMM_TILE: u32 = 64;
/// Threads per workgroup of the point-wise passes.
pub const POINTWISE_GROUP: u32 = 256;
/// Rows per split-K chunk of a Gram matrix. Fixed (never derived from the hardware), so the
/// reduction order, and hence every bit of the Gram, is a function of the shapes only.
pub const GRAM_CHUNK: u32 = 4096;

pub struct Kernels {
    pub conv_forward: wgpu::ComputePipeline,
    pub conv_backward: wgpu::ComputePipeline,
    pub gram_partial: wgpu::ComputePipeline,
    pub feature_grad: wgpu::ComputePipeline,
    pub gram_loss: wgpu::ComputePipeline,
    pub preprocess: wgpu::ComputePipeline,
    pub preprocess_backward: wgpu::ComputePipeline,
    pub pool_forward: wgpu::ComputePipeline,
    pub pool_backward: wgpu::ComputePipeline,
    pub relu_mask: wgpu::ComputePipeline,
    pub adam: wgpu::ComputePipeline,
}

fn pipeline(device: &wgpu::Device, label: &str, source: &str, entry: &str) -> wgpu::ComputePipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(label),
        layout: None,
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
}

impl Kernels {
    pub fn new(device: &wgpu::Device) -> Result<Kernels> {
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let gemm = |label: &str, prefix: &str| pipeline(device, label, &format!("{prefix}\n{GEMM_CORE}"), "main");
        let pw = include_str!("../../../shaders/pointwise.wgsl");
        let k = Kernels {
            conv_forward: gemm("conv_forward", include_str!("../../../shaders/conv_forward.wgsl")),
            conv_backward: gemm("conv_backward", include_str!("../../../shaders/conv_backward.wgsl")),
            gram_partial: gemm("gram_partial", include_str!("../../../shaders/gram_partial.wgsl")),
            feature_grad: gemm("feature_grad", include_str!("../../../shaders/feature_grad.wgsl")),
            gram_loss: pipeline(device, "gram_loss", include_str!("../../../shaders/gram_loss.wgsl"), "main"),
            preprocess: pipeline(device, "preprocess", pw, "preprocess"),
            preprocess_backward: pipeline(device, "preprocess_backward", pw, "preprocess_backward"),
            pool_forward: pipeline(device, "pool_forward", pw, "pool_forward"),
            pool_backward: pipeline(device, "pool_backward", pw, "pool_backward"),
            relu_mask: pipeline(device, "relu_mask", pw, "relu_mask"),
            adam: pipeline(device, "adam", pw, "adam"),
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Internal(format!("GPU engine shaders: {e}")));
        }
        Ok(k)
    }
}

/// One recorded dispatch: a pipeline, its bind group (made once) and its grid.
pub struct Pass {
    pub pipeline: wgpu::ComputePipeline,
    pub bind_group: wgpu::BindGroup,
    pub groups: [u32; 3],
}

impl Pass {
    /// A pass of `pipeline` over `buffers` (binding, buffer), in a grid of `groups`.
    pub fn new(device: &wgpu::Device, pipeline: &wgpu::ComputePipeline, buffers: &[(u32, &wgpu::Buffer)], groups: [u32; 3]) -> Pass {
        let layout = pipeline.get_bind_group_layout(0);
        let entries: Vec<wgpu::BindGroupEntry> =
            buffers.iter().map(|&(binding, b)| wgpu::BindGroupEntry { binding, resource: b.as_entire_binding() }).collect();
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor { label: None, layout: &layout, entries: &entries });
        Pass { pipeline: pipeline.clone(), bind_group, groups }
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
