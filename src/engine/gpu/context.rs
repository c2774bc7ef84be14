//! The wgpu device the GPU engine runs on: which adapter, which limits.
//!
//! Adapters are ranked by kind (discrete, integrated, virtual, other, then CPU rasterizers such
//! as lavapipe and llvmpipe); `WGPU_ADAPTER_NAME` (a case-insensitive substring) and
//! `WGPU_BACKEND` narrow the candidates, as they do for `render`. The device is requested with
//! the adapter's own maximum limits, so that large buffers and dispatches get what the hardware
//! allows, and the engine then checks its plan against those limits (see `plan`).
//!
//! A context is cheap to share: engines for several scales (or a CPU fallback decision) can be
//! built on one context.

use super::memory::{self, BudgetSource, MemoryBudget};
use crate::error::{Error, Result};

/// What the smallest compute workgroup of the engine needs (the WebGPU defaults).
const NEED_INVOCATIONS: u32 = 256;
const NEED_WORKGROUP_BYTES: u32 = 8192;
const NEED_STORAGE_BUFFERS: u32 = 7;

/// Which adapters are acceptable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterPolicy {
    /// Hardware only: a CPU adapter (lavapipe, llvmpipe, WARP) is never taken.
    HardwareOnly,
    /// Any adapter, hardware preferred.
    Any,
}

/// A device and queue on one adapter, with the limits they were created with.
#[derive(Clone, Debug)]
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    /// The device memory the engine may use (`memory`): the adapter's where its backend
    /// reports it, or lower where the caller set it; `None` where neither is known.
    pub memory_budget: Option<MemoryBudget>,
    /// The faster paths' capabilities, from the adapter's features (never its name): the
    /// subgroup width the subgroup path is written for (`Features::SUBGROUP`, the adapter's
    /// smallest subgroup size when it is a power of two from 2 to 128), `None` for the plain
    /// f32 path (the reference).
    pub subgroup_width: Option<u32>,
}

/// The subgroup width an adapter's features and sizes allow, if any.
fn subgroup_width(features: wgpu::Features, info: &wgpu::AdapterInfo) -> Option<u32> {
    let w = info.subgroup_min_size;
    (features.contains(wgpu::Features::SUBGROUP) && w.is_power_of_two() && (2..=128).contains(&w)).then_some(w)
}

fn rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// Whether an adapter's limits allow the engine's kernels at all.
fn usable(l: &wgpu::Limits) -> bool {
    l.max_compute_invocations_per_workgroup >= NEED_INVOCATIONS
        && l.max_compute_workgroup_size_x >= 256
        && l.max_compute_workgroup_size_y >= 16
        && l.max_compute_workgroup_storage_size >= NEED_WORKGROUP_BYTES
        && l.max_storage_buffers_per_shader_stage >= NEED_STORAGE_BUFFERS
}

impl GpuContext {
    /// The best adapter the policy accepts, or `Ok(None)` when there is none; an error only
    /// when the chosen adapter refuses a device.
    pub fn new(policy: AdapterPolicy) -> Result<Option<GpuContext>> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if std::env::var_os("WGPU_BACKEND").is_none() {
            // Vulkan/Metal/DX12: compute on GL is not what this engine is for.
            desc.backends = wgpu::Backends::PRIMARY;
        }
        let instance = wgpu::Instance::new(desc);
        let want_name = std::env::var("WGPU_ADAPTER_NAME").ok().map(|s| s.to_lowercase());
        let mut adapters: Vec<wgpu::Adapter> = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
            .into_iter()
            .filter(|a| {
                let info = a.get_info();
                (policy == AdapterPolicy::Any || info.device_type != wgpu::DeviceType::Cpu)
                    && want_name.as_ref().is_none_or(|w| info.name.to_lowercase().contains(w))
                    && usable(&a.limits())
            })
            .collect();
        // Stable: ties keep wgpu's enumeration order, so the choice is the same every run.
        adapters.sort_by_key(|a| rank(a.get_info().device_type));
        let Some(adapter) = adapters.into_iter().next() else {
            return Ok(None);
        };
        let info = adapter.get_info();
        let limits = adapter.limits();
        let memory_budget = memory::adapter_budget(&adapter);
        let subgroup_width = subgroup_width(adapter.features(), &info);
        // Only what a faster path uses is requested; the device is otherwise the plain one.
        let required_features = if subgroup_width.is_some() { wgpu::Features::SUBGROUP } else { wgpu::Features::empty() };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("surftex synth"),
            required_features,
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| Error::input("--engine", format!("adapter {} refused a device: {e}", info.name)))?;
        Ok(Some(GpuContext { device, queue, info, limits, memory_budget, subgroup_width }))
    }

    /// This context with the engine's view of the binding limits lowered to `bytes` (the device
    /// keeps its own): `max_storage_buffer_binding_size` and `max_buffer_size` as an adapter
    /// with small bindings would report them, so that the split path of large buffers can be
    /// exercised (and compared bit for bit with the unsplit one) on any adapter.
    pub fn with_binding_limit(mut self, bytes: u64) -> GpuContext {
        let bytes = bytes.max(256);
        self.limits.max_storage_buffer_binding_size = self.limits.max_storage_buffer_binding_size.min(bytes);
        self.limits.max_buffer_size = self.limits.max_buffer_size.min(bytes);
        self
    }

    /// This context with the engine's memory budget lowered to `bytes` (`synth --gpu-memory`,
    /// or a test forcing the out-of-memory refusal): the adapter's own budget stays where it
    /// is lower, since the device cannot give more than it has.
    pub fn with_memory_budget(mut self, bytes: u64) -> GpuContext {
        if self.memory_budget.is_none_or(|b| bytes < b.bytes) {
            self.memory_budget = Some(MemoryBudget { bytes, source: BudgetSource::Given });
        }
        self
    }

    /// This context with every faster path off: the plain f32 path, the reference the faster
    /// paths are tested against (the device keeps its features).
    pub fn plain(mut self) -> GpuContext {
        self.subgroup_width = None;
        self
    }

    /// The faster paths this context's engines take, for logs: "plain f32" or what is on.
    pub fn paths(&self) -> String {
        match self.subgroup_width {
            Some(w) => format!("subgroup loss tree ({w} lanes)"),
            None => "plain f32".into(),
        }
    }

    /// "name (backend, kind)" for logs and the JSON line.
    pub fn adapter_name(&self) -> String {
        format!("{} ({:?}, {:?})", self.info.name, self.info.backend, self.info.device_type)
    }

    /// Whether this is a CPU rasterizer (lavapipe, llvmpipe, WARP).
    pub fn is_cpu(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }
}
