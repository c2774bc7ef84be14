//! `synth --engine auto|cpu|gpu`: which engine runs the surface network.
//!
//! `auto` takes the GPU engine only on a hardware adapter (a CPU rasterizer such as lavapipe
//! is slower than the native CPU engine) and falls back to the CPU engine, saying why on
//! the run's progress, when the GPU engine cannot be built there. `gpu` takes any adapter, lavapipe
//! included, and is an input error (exit 2) when there is none or the texture does not fit.

use crate::engine::gpu::{AdapterPolicy, GpuContext, GpuEngine};
use crate::engine::Network;
use crate::error::{Error, Result};
use crate::stage::Progress;
use crate::tables::SurfaceTables;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EngineChoice {
    /// The GPU engine on a hardware adapter, else the CPU engine.
    #[default]
    Auto,
    /// The native CPU engine.
    Cpu,
    /// The GPU engine on any adapter (hardware preferred, lavapipe accepted).
    Gpu,
}

/// The device the choice asks for, decided once per run (None: the CPU engine). `gpu` without
/// an adapter is an input error; `auto` without a hardware adapter is the CPU engine.
/// `gpu_memory_mb` lowers the device memory budget the engine's plan must fit (`--gpu-memory`).
pub fn context(choice: EngineChoice, gpu_memory_mb: Option<f64>, progress: &dyn Progress) -> Result<Option<GpuContext>> {
    let ctx = device(choice, progress)?;
    Ok(match gpu_memory_mb {
        Some(mb) => ctx.map(|c| c.with_memory_budget((mb * (1u64 << 20) as f64) as u64)),
        None => ctx,
    })
}

/// The context, if the largest scale's plan fits it (its limits and memory budget), checked
/// before anything is allocated or written: `gpu` refuses a texture that does not fit (exit 2,
/// what it needs and the budget), `auto` says why on the progress and keeps the CPU engine.
pub fn fitting(choice: EngineChoice, ctx: Option<GpuContext>, net: &Network, largest: &SurfaceTables, progress: &dyn Progress) -> Result<Option<GpuContext>> {
    let Some(ctx) = ctx else { return Ok(None) };
    match GpuEngine::plan_for(&ctx, net, largest) {
        Ok(_) => Ok(Some(ctx)),
        // A plan that cannot be made at all (an internal error) is not a reason to fall back.
        Err(e) if choice == EngineChoice::Auto && !matches!(e, Error::Internal(_)) => {
            progress.note(&format!("synth: GPU engine unavailable on {} ({e}); using the CPU engine", ctx.adapter_name()));
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

fn device(choice: EngineChoice, progress: &dyn Progress) -> Result<Option<GpuContext>> {
    match choice {
        EngineChoice::Cpu => Ok(None),
        EngineChoice::Gpu => Ok(Some(GpuContext::new(AdapterPolicy::Any)?.ok_or_else(|| {
            Error::input(
                "--engine",
                "gpu: no usable GPU adapter (wgpu found no Vulkan, Metal or DX12 device; on Debian/Ubuntu the CPU \
                 driver lavapipe comes with: apt-get install mesa-vulkan-drivers)",
            )
        })?)),
        EngineChoice::Auto => match GpuContext::new(AdapterPolicy::HardwareOnly) {
            Ok(ctx) => Ok(ctx),
            Err(e) => {
                progress.note(&format!("synth: no GPU device ({e}); using the CPU engine"));
                Ok(None)
            }
        },
    }
}

/// The GPU engine for one set of tables on `ctx`, or None for the CPU engine (no context, or
/// `auto` on a device where the GPU engine cannot be built, which it tells `progress`).
pub fn gpu_engine(choice: EngineChoice, ctx: Option<&GpuContext>, net: &Network, tables: &SurfaceTables, progress: &dyn Progress) -> Result<Option<GpuEngine>> {
    let Some(ctx) = ctx else { return Ok(None) };
    match GpuEngine::new(ctx, net, tables) {
        Ok(g) => Ok(Some(g)),
        Err(e) if choice == EngineChoice::Auto => {
            progress.note(&format!("synth: GPU engine unavailable on {} ({e}); using the CPU engine", ctx.adapter_name()));
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

/// The engine one scale of a run is optimized on.
pub enum Built<'a> {
    Cpu(crate::engine::CpuEngine<'a>),
    Gpu(GpuEngine),
}

impl Built<'_> {
    pub fn as_dyn(&mut self) -> &mut dyn crate::engine::Engine {
        match self {
            Built::Cpu(c) => c,
            Built::Gpu(g) => g,
        }
    }

    /// "cpu" or "gpu", as the JSON line names it.
    pub fn name(&self) -> &'static str {
        match self {
            Built::Cpu(_) => "cpu",
            Built::Gpu(_) => "gpu",
        }
    }
}
