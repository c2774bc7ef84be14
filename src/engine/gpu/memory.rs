//! How much device memory the GPU engine may use: the budget its plan is checked against
//! before anything is allocated.
//!
//! wgpu reports no memory sizes, so on Vulkan the adapter's memory heaps are read through
//! wgpu's own Vulkan instance (`as_hal`, ash): the largest device-local heap is what one
//! process can at most hold there (on a discrete card its VRAM, on an integrated GPU or a CPU
//! adapter the share of system memory the driver exposes). Other processes may be using part
//! of it, so a plan under the budget can still be refused by the allocator: the engine also
//! catches that (an out-of-memory error scope) and quotes the same estimate. Backends where
//! the heaps cannot be read (Metal, DX12, GL) have no budget: the error scope alone applies.
//! The caller can lower the budget (`GpuContext::with_memory_budget`, `synth --gpu-memory`).

/// Where a budget comes from (said in the refusal, so that a user knows what to change).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BudgetSource {
    /// The adapter's largest device-local memory heap.
    Adapter,
    /// Set by the caller (`synth --gpu-memory`).
    Given,
}

/// The device memory the engine may use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryBudget {
    pub bytes: u64,
    pub source: BudgetSource,
}

/// `bytes` in MiB as the refusals write it: one decimal below 100 MiB (small textures and
/// lowered budgets stay distinguishable), whole MiB above.
pub fn mib(bytes: u64) -> String {
    let m = bytes as f64 / (1u64 << 20) as f64;
    if m < 100.0 {
        format!("{m:.1} MiB")
    } else {
        format!("{m:.0} MiB")
    }
}

impl std::fmt::Display for MemoryBudget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.source {
            BudgetSource::Adapter => write!(f, "{} (the adapter's device-local memory)", mib(self.bytes)),
            BudgetSource::Given => write!(f, "{} (the limit given, --gpu-memory)", mib(self.bytes)),
        }
    }
}

/// The adapter's budget, where its backend lets it be read.
pub fn adapter_budget(adapter: &wgpu::Adapter) -> Option<MemoryBudget> {
    largest_device_local_heap(adapter).map(|bytes| MemoryBudget { bytes, source: BudgetSource::Adapter })
}

#[cfg(not(any(target_vendor = "apple", target_arch = "wasm32")))]
fn largest_device_local_heap(adapter: &wgpu::Adapter) -> Option<u64> {
    use ash::vk;
    // SAFETY: only reads the physical device's properties through wgpu's live instance; no
    // handle is kept or destroyed (as_hal's requirements).
    unsafe {
        let hal = adapter.as_hal::<wgpu::hal::api::Vulkan>()?;
        let props = hal.shared_instance().raw_instance().get_physical_device_memory_properties(hal.raw_physical_device());
        props.memory_heaps[..props.memory_heap_count as usize]
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .max()
    }
}

#[cfg(any(target_vendor = "apple", target_arch = "wasm32"))]
fn largest_device_local_heap(_adapter: &wgpu::Adapter) -> Option<u64> {
    None
}
