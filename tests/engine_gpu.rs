//! The GPU engine against the CPU engine (the reference), on lavapipe in CI: Grams of every
//! chosen layer, the loss and the texel gradient on the teapot at 64² and a 32² flat grid
//! with the real VGG16 weights, bit-identical repeats, and 50 optimization steps.
//!
//! Without any Vulkan adapter these tests skip locally but FAIL under CI (CI=true).

mod engine_util;
mod synth_util;

use engine_util::random_image;
use surftex::engine::gpu::{AdapterPolicy, GpuContext};
use surftex::engine::{CpuEngine, Domain, Engine, GpuEngine, Gram, LayerSet, Network, Objective};
use surftex::mesh::Mesh;
use surftex::precompute::{self, Params, TangentRule};
use surftex::synth::checkpoint::Checkpoint;
use surftex::tables::SurfaceTablesOwned;

/// Any adapter (lavapipe in CI), or None (a skip) where there is none and CI is unset.
fn context() -> Option<GpuContext> {
    let ctx = GpuContext::new(AdapterPolicy::Any).unwrap();
    if ctx.is_none() {
        assert!(std::env::var_os("CI").is_none(), "CI without a Vulkan adapter: run `make vulkan`");
        eprintln!("SKIPPED: no Vulkan adapter (run `make vulkan`)");
    }
    ctx
}

fn vgg16() -> Option<Network> {
    let w = synth_util::default_weights()?;
    let vgg = surftex::weights::Vgg::load(&w).unwrap();
    Some(Network::new(&vgg, &LayerSet::All, "test").unwrap())
}

fn tables_of(mesh: &Mesh, res: u32) -> SurfaceTablesOwned {
    let params = Params { width: res, height: res, levels: 6, tangents: TangentRule::Paper };
    precompute::compute(mesh, &params).unwrap().tables
}

fn teapot_tables(res: u32) -> SurfaceTablesOwned {
    let un = surftex::unwrap::unwrap_mesh(&synth_util::teapot(), &surftex::unwrap::UnwrapOptions { resolution: res, ..Default::default() })
        .unwrap();
    tables_of(&un.mesh, res)
}

/// ‖a − b‖ / ‖b‖ (Frobenius).
fn rel(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let d: f64 = a.iter().zip(b).map(|(x, y)| (*x as f64 - *y as f64).powi(2)).sum();
    let n: f64 = b.iter().map(|y| (*y as f64).powi(2)).sum();
    (d / n.max(1e-300)).sqrt()
}

/// Grams, loss and gradient of both engines on `tables`; asserts relative 1e-4 and prints
/// the measured figures (docs/gpu.md quotes them).
fn agree(name: &str, ctx: &GpuContext, net: &Network, tables: &SurfaceTablesOwned) {
    let t = tables.view();
    let n = t.levels[0].count;
    let x = random_image(n, 11);
    let mut cpu = CpuEngine::new(net, Domain::Surface(t.clone())).unwrap();
    let mut gpu = GpuEngine::new(ctx, net, &t).unwrap();
    // Targets: the CPU Grams of another image (as synth's come from the CPU 2D network).
    let targets: Vec<Gram> = cpu.grams(&random_image(n, 12)).unwrap();
    let gc = cpu.grams(&x).unwrap();
    let gg = gpu.grams(&x).unwrap();
    let mut worst_gram = 0.0f64;
    for (l, (a, b)) in gg.iter().zip(&gc).enumerate() {
        let r = rel(&a.data, &b.data);
        assert!(r <= 1e-4, "{name}: Gram of {} differs by {r:e}", net.chosen_names()[l]);
        worst_gram = worst_gram.max(r);
    }
    let (mut dc, mut dg) = (vec![0.0f32; n * 3], vec![0.0f32; n * 3]);
    let lc = cpu.loss_grad(&x, &Objective::style(&targets), &mut dc).unwrap();
    let lg = gpu.loss_grad(&x, &Objective::style(&targets), &mut dg).unwrap();
    let rl = (lg.total - lc.total).abs() / lc.total;
    let rg = rel(&dg, &dc);
    eprintln!(
        "{name}: {n} texels, {} layers: worst Gram rel {worst_gram:.2e}, loss rel {rl:.2e} ({:.6e} vs {:.6e}), gradient rel {rg:.2e}",
        gg.len(),
        lg.total,
        lc.total
    );
    assert!(rl <= 1e-4, "{name}: loss {} vs CPU {}", lg.total, lc.total);
    assert!(rg <= 1e-4, "{name}: texel gradient differs by {rg:e}");
    for (a, b) in lg.per_layer.iter().zip(&lc.per_layer) {
        assert!((a - b).abs() <= 1e-4 * lc.total, "{name}: per-layer loss {a} vs {b}");
    }
}

#[test]
fn teapot_64_agrees_with_the_cpu_engine() {
    let (Some(ctx), Some(net)) = (context(), vgg16()) else { return };
    agree("teapot 64²", &ctx, &net, &teapot_tables(64));
}

#[test]
fn flat_grid_32_agrees_with_the_cpu_engine() {
    let (Some(ctx), Some(net)) = (context(), vgg16()) else { return };
    agree("flat grid 32²", &ctx, &net, &tables_of(&precompute::shapes::grid(8, 1.0), 32));
}

/// A buffer larger than the adapter binds is split, not refused; a plan whose buffers would
/// need more parts than the engine binds is refused before anything is allocated, with an
/// input error saying how much it needs (no adapter needed: the limits are made up).
#[test]
fn oversized_plan_is_split_or_refused_with_the_memory_it_needs() {
    let net = Network::new(&engine_util::random_vgg([8, 16, 16, 32, 32], 5), &LayerSet::All, "test").unwrap();
    let tables = engine_util::random_tables(&[3000, 800, 200, 50, 12, 3], 6);
    let plan = surftex::engine::gpu::plan::Plan::new(&net, &tables.view()).unwrap();
    let mut limits = wgpu::Limits::default();
    plan.check(&limits, "test adapter").unwrap();
    let biggest = plan.buffers.iter().map(|b| b.1).max().unwrap();
    limits.max_storage_buffer_binding_size = biggest / 3;
    plan.check(&limits, "test adapter").expect("split into parts, not refused");
    limits.max_storage_buffer_binding_size = 256;
    let err = plan.check(&limits, "test adapter").unwrap_err();
    let msg = err.to_string();
    assert_eq!(err.exit_code(), 2, "{msg}");
    assert!(msg.starts_with("--engine: texture too large for adapter test adapter"), "{msg}");
    assert!(msg.contains("MiB in all"), "{msg}");
    assert!(plan.total_bytes() > 3000 * 3 * 4 * 4, "the estimate counts the texel buffers");
    // The memory budget: none known, or at least the estimate, passes; a byte less refuses,
    // saying what it needs and what the budget is (and where that budget came from).
    use surftex::engine::gpu::memory::{mib, BudgetSource, MemoryBudget};
    let total = plan.total_bytes();
    plan.check_budget(None, "test adapter").unwrap();
    plan.check_budget(Some(MemoryBudget { bytes: total, source: BudgetSource::Adapter }), "test adapter").unwrap();
    let err = plan.check_budget(Some(MemoryBudget { bytes: total - 1, source: BudgetSource::Adapter }), "test adapter").unwrap_err();
    let msg = err.to_string();
    assert_eq!(err.exit_code(), 2, "{msg}");
    assert!(msg.contains(&format!("needs about {} of device memory", mib(total))), "{msg}");
    assert!(msg.contains(&format!("the budget is {} (the adapter's device-local memory)", mib(total - 1))), "{msg}");
    // The transient tensors share buffers: less than one buffer each, never less than the
    // largest two that are live together (an activation and the gradient below it).
    assert!(plan.shared.iter().sum::<u64>() < plan.unshared_bytes(), "{:?}", plan.shared);
    // Tensors in one buffer are never live in the same pass, and each fits its buffer.
    for (a, ta) in plan.tensors.iter().enumerate() {
        assert!(ta.1 as u64 * 4 <= plan.shared[ta.2], "{:?} does not fit its buffer", ta.0);
        for (b, tb) in plan.tensors.iter().enumerate().skip(a + 1) {
            let (la, lb) = (plan.live[a], plan.live[b]);
            assert!(ta.2 != tb.2 || la.1 < lb.0 || lb.1 < la.0, "{:?} {la:?} and {:?} {lb:?} share a buffer while both live", ta.0, tb.0);
        }
    }
}

/// The bits of everything a step computes on `gpu` for texels `x`: every Gram, the loss and
/// its per-layer terms, the texel gradient, and three Adam steps' texels and losses.
type StepBits = (Vec<Vec<u32>>, u64, Vec<u64>, Vec<u32>, Vec<f32>, Vec<f64>);
fn step_bits(gpu: &mut GpuEngine, x: &[f32], targets: &[Gram]) -> StepBits {
    let grams = gpu.grams(x).unwrap().iter().map(|g| g.data.iter().map(|v| v.to_bits()).collect()).collect();
    let mut g = vec![0.0f32; x.len()];
    let l = gpu.loss_grad(x, &Objective::style(targets), &mut g).unwrap();
    let mut st = Checkpoint::fresh(x.to_vec(), String::new());
    surftex::synth::gpu_loop::optimize(gpu, targets, &mut st, 3, 0.1, &[], 0, |_| Ok(())).unwrap();
    (grams, l.total.to_bits(), l.per_layer.iter().map(|v| v.to_bits()).collect(), g.iter().map(|v| v.to_bits()).collect(), st.texels, st.losses)
}

/// With the engine's binding limit lowered (12 KiB), the tables, activations, gradients and
/// texels of a 32² grid are split into several bindings each, and everything has the same
/// bits as on the unsplit engine: Grams, loss, gradient and three Adam steps.
#[test]
fn split_buffers_give_the_same_bits() {
    let Some(ctx) = context() else { return };
    let net = Network::new(&engine_util::random_vgg([8, 16, 16, 32, 32], 5), &LayerSet::All, "test").unwrap();
    let tables = tables_of(&precompute::shapes::grid(8, 1.0), 32);
    let t = tables.view();
    let n = t.levels[0].count;
    let limit = 12u64 << 10;
    let small = ctx.clone().with_binding_limit(limit);
    let plan = surftex::engine::gpu::plan::Plan::new(&net, &t).unwrap();
    let parts = |bytes: u64| bytes.div_ceil(surftex::engine::gpu::plan::Plan::part_elems(&small.limits) * 4);
    assert!(parts(plan.buffers.iter().map(|b| b.1).max().unwrap()) >= 10, "the tables split");
    assert!(parts(*plan.shared.iter().max().unwrap()) >= 3, "the activations split");
    eprintln!(
        "split: {} storage buffers per shader allowed, parts of {limit} bytes, the largest buffer in {} parts",
        small.limits.max_storage_buffers_per_shader_stage,
        parts(plan.buffers.iter().map(|b| b.1).max().unwrap())
    );
    let mut cpu = CpuEngine::new(&net, Domain::Surface(t.clone())).unwrap();
    let targets = cpu.grams(&random_image(n, 31)).unwrap();
    let x = random_image(n, 32);
    let bits = |gpu: &mut GpuEngine| step_bits(gpu, &x, &targets);
    let whole = bits(&mut GpuEngine::new(&ctx, &net, &t).unwrap());
    let split = bits(&mut GpuEngine::new(&small, &net, &t).unwrap());
    assert!(whole == split, "the split engine differs from the unsplit one");
}

/// The faster paths, selected by capability, against the plain f32 path (the reference) on
/// the same adapter: the subgroup loss tree gives the same bits by construction (the same
/// tree, its first levels on shuffles), so Grams, loss, gradient and three Adam steps must be
/// bit-identical, and the subgroup engine bit-identical to itself run after run.
#[test]
fn faster_paths_give_the_plain_paths_bits() {
    let Some(ctx) = context() else { return };
    let Some(w) = ctx.subgroup_width else {
        eprintln!("SKIPPED: {} has no subgroup path (Features::SUBGROUP)", ctx.adapter_name());
        return;
    };
    eprintln!("paths: {} on {}, subgroup sizes {}..{}", ctx.paths(), ctx.adapter_name(), ctx.info.subgroup_min_size, ctx.info.subgroup_max_size);
    assert!(w.is_power_of_two() && w <= ctx.info.subgroup_min_size);
    let net = Network::new(&engine_util::random_vgg([8, 16, 16, 32, 32], 5), &LayerSet::All, "test").unwrap();
    let tables = tables_of(&precompute::shapes::grid(8, 1.0), 32);
    let t = tables.view();
    let n = t.levels[0].count;
    let mut cpu = CpuEngine::new(&net, Domain::Surface(t.clone())).unwrap();
    let targets = cpu.grams(&random_image(n, 41)).unwrap();
    let x = random_image(n, 42);
    let bits = |gpu: &mut GpuEngine| step_bits(gpu, &x, &targets);
    let plain = ctx.clone().plain();
    assert_eq!(plain.paths(), "plain f32");
    let reference = bits(&mut GpuEngine::new(&plain, &net, &t).unwrap());
    let fast = bits(&mut GpuEngine::new(&ctx, &net, &t).unwrap());
    assert!(fast == reference, "the subgroup path differs from the plain f32 path");
    assert!(bits(&mut GpuEngine::new(&ctx, &net, &t).unwrap()) == fast, "the subgroup path is not repeatable");
}

/// Same inputs, same adapter: the same bits, from one engine twice and from a fresh engine;
/// and 50 Adam steps on the device follow the CPU loop's loss curve within 1 %. A narrow
/// VGG16-shaped network with random weights (every stage kind, all 18 layers) keeps 100 GPU
/// steps cheap on lavapipe.
#[test]
fn repeatable_and_fifty_steps_follow_the_cpu_curve() {
    let Some(ctx) = context() else { return };
    let net = Network::new(&engine_util::random_vgg([8, 16, 16, 32, 32], 5), &LayerSet::All, "test").unwrap();
    let tables = tables_of(&precompute::shapes::grid(8, 1.0), 32);
    let t = tables.view();
    let n = t.levels[0].count;
    let mut cpu = CpuEngine::new(&net, Domain::Surface(t.clone())).unwrap();
    let targets = cpu.grams(&random_image(n, 21)).unwrap();
    let x = surftex::synth::initial_texels(n, 0);

    let run = |gpu: &mut GpuEngine| {
        let mut g = vec![0.0f32; n * 3];
        let l = gpu.loss_grad(&x, &Objective::style(&targets), &mut g).unwrap();
        (l.total.to_bits(), g.iter().map(|v| v.to_bits()).collect::<Vec<u32>>())
    };
    let mut gpu = GpuEngine::new(&ctx, &net, &t).unwrap();
    let first = run(&mut gpu);
    assert_eq!(first, run(&mut gpu), "a second evaluation differs");
    assert_eq!(first, run(&mut GpuEngine::new(&ctx, &net, &t).unwrap()), "a fresh engine differs");

    let steps = 50;
    let fresh = || Checkpoint::fresh(x.clone(), String::new());
    let mut sc = fresh();
    surftex::synth::optimize(&mut cpu, &targets, &mut sc, steps, 0.1, &[], |_| Ok(())).unwrap();
    let curve = |gpu: &mut GpuEngine| {
        let mut sg = fresh();
        surftex::synth::gpu_loop::optimize(gpu, &targets, &mut sg, steps, 0.1, &[], 20, |_| Ok(())).unwrap();
        sg
    };
    let sg = curve(&mut gpu);
    let mut worst = 0.0f64;
    for (i, (a, b)) in sg.losses.iter().zip(&sc.losses).enumerate() {
        let r = (a - b).abs() / b;
        worst = worst.max(r);
        assert!(r <= 0.01, "step {i}: GPU loss {a} vs CPU {b}");
    }
    assert!(sg.losses[steps - 1] < 0.5 * sg.losses[0], "the loss must fall: {:?}", sg.losses);
    // Adam on the host with the GPU engine's gradients follows the on-device run bit for bit
    // (first 5 steps): the gap to the CPU curve comes from the gradients, not the update.
    let mut sh = fresh();
    surftex::synth::optimize(&mut gpu, &targets, &mut sh, 5, 0.1, &[], |_| Ok(())).unwrap();
    assert_eq!(sh.losses, sg.losses[..5], "on-device Adam differs from the host's");
    // The same CPU run from texels moved by one ulp (away from the clamp box's ends): a
    // one-time last-bit difference is not what grows to the GPU/CPU gap (docs/gpu.md).
    let nudged: Vec<f32> = x.iter().map(|&v| if v < 0.5 { f32::from_bits(v.to_bits() + 1) } else { f32::from_bits(v.to_bits() - 1) }).collect();
    let mut sn = Checkpoint::fresh(nudged, String::new());
    surftex::synth::optimize(&mut cpu, &targets, &mut sn, steps, 0.1, &[], |_| Ok(())).unwrap();
    let self_gap = sn.losses.iter().zip(&sc.losses).map(|(a, b)| (a - b).abs() / b).fold(0.0f64, f64::max);
    eprintln!(
        "{steps} steps: worst loss-curve rel {worst:.2e}; final GPU {:.6e} CPU {:.6e}; CPU vs CPU from texels 1 ulp apart: worst rel {self_gap:.2e}",
        sg.losses[steps - 1],
        sc.losses[steps - 1]
    );
    // The whole run repeats bit for bit (texels and Adam state).
    let again = curve(&mut gpu);
    assert_eq!(again.texels, sg.texels);
    assert_eq!(again.adam, sg.adam);
    assert_eq!(again.losses, sg.losses);
}
