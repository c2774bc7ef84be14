//! `synth --engine auto|cpu|gpu`: which engine runs the surface network.
//!
//! `auto` takes the GPU engine only on a hardware adapter (a CPU rasterizer such as lavapipe
//! is slower than the native CPU engine) and falls back to the CPU engine, saying why on
//! stderr, when the GPU engine cannot be built there. `gpu` takes any adapter, lavapipe
//! included, and is an input error (exit 2) when there is none or the texture does not fit.

use crate::engine::gpu::{AdapterPolicy, GpuContext, GpuEngine};
use crate::engine::Network;
use crate::error::{Error, Result};
use crate::tables::SurfaceTables;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum EngineChoice {
    /// The GPU engine on a hardware adapter, else the CPU engine.
    #[default]
    Auto,
    /// The native CPU engine.
    Cpu,
    /// The GPU engine on any adapter (hardware preferred, lavapipe accepted).
    Gpu,
}

/// The GPU engine the choice asks for, or None for the CPU engine.
pub fn gpu_engine(choice: EngineChoice, net: &Network, tables: &SurfaceTables) -> Result<Option<GpuEngine>> {
    match choice {
        EngineChoice::Cpu => Ok(None),
        EngineChoice::Gpu => {
            let ctx = GpuContext::new(AdapterPolicy::Any)?.ok_or_else(|| {
                Error::input(
                    "--engine",
                    "gpu: no usable GPU adapter (wgpu found no Vulkan, Metal or DX12 device; on Debian/Ubuntu the CPU \
                     driver lavapipe comes with: apt-get install mesa-vulkan-drivers)",
                )
            })?;
            Ok(Some(GpuEngine::new(&ctx, net, tables)?))
        }
        EngineChoice::Auto => {
            let ctx = match GpuContext::new(AdapterPolicy::HardwareOnly) {
                Ok(Some(ctx)) => ctx,
                Ok(None) => return Ok(None),
                Err(e) => {
                    eprintln!("synth: no GPU device ({e}); using the CPU engine");
                    return Ok(None);
                }
            };
            match GpuEngine::new(&ctx, net, tables) {
                Ok(g) => Ok(Some(g)),
                Err(e) => {
                    eprintln!("synth: GPU engine unavailable on {} ({e}); using the CPU engine", ctx.adapter_name());
                    Ok(None)
                }
            }
        }
    }
}
