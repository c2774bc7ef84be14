//! The GPU adapters wgpu finds, as the GPU engine sees them: one JSON line each (name, backend,
//! kind, driver, the memory budget the engine checks its plan against, the capabilities its
//! faster paths are chosen by), the one `synth --engine gpu` would take first
//! (`"chosen": true`) and whether `--engine auto` would take it. `make bench-gpu` runs it
//! before measuring (to refuse a CPU adapter at sizes it cannot finish, and to say why there
//! is no hardware adapter); it is also the first thing to run when `synth --engine gpu` says
//! there is none.
//!
//! ```sh
//! cargo run --release --example gpu_adapters
//! ```

use surftex::engine::gpu::{AdapterPolicy, GpuContext};

fn main() {
    // No adapter at all prints nothing (exit 0); an adapter refusing a device exits 2.
    let chosen = match GpuContext::new(AdapterPolicy::Any) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("gpu_adapters: {e}");
            std::process::exit(e.exit_code());
        }
    };
    {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if std::env::var_os("WGPU_BACKEND").is_none() {
            desc.backends = wgpu::Backends::PRIMARY; // as GpuContext::new
        }
        let instance = wgpu::Instance::new(desc);
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        for a in &adapters {
            let info = a.get_info();
            let f = a.features();
            let budget = surftex::engine::gpu::memory::adapter_budget(a);
            let line = serde_json::json!({
                "name": info.name,
                "backend": format!("{:?}", info.backend),
                "device_type": format!("{:?}", info.device_type),
                "cpu": info.device_type == wgpu::DeviceType::Cpu,
                "driver": info.driver,
                "driver_info": info.driver_info,
                "memory_mb": budget.map(|b| b.bytes >> 20),
                "subgroup": f.contains(wgpu::Features::SUBGROUP),
                "subgroup_size": [info.subgroup_min_size, info.subgroup_max_size],
                "shader_f16": f.contains(wgpu::Features::SHADER_F16),
                "cooperative_matrix": f.contains(wgpu::Features::EXPERIMENTAL_COOPERATIVE_MATRIX),
                "chosen": chosen.as_ref().is_some_and(|c| c.info == info),
                "auto": chosen.as_ref().is_some_and(|c| c.info == info) && info.device_type != wgpu::DeviceType::Cpu,
            });
            println!("{line}");
        }
    }
}
