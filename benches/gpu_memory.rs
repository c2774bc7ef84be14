//! `make gpu-memory`: the GPU engine's device memory for a precompute, from its plan alone (no
//! GPU needed: every buffer is sized before anything is allocated, and the plan's sum is what
//! the engine allocates). Usage: `gpu_memory PRECOMPUTE WEIGHTS [LAYERS]` (LAYERS: comma-
//! separated names, default every conv and pool, synth's default). Prints one JSON line:
//! the plan's total, the transient tensors with a buffer each (no liveness sharing), and the
//! layout the engine had before the plan shared buffers (every activation and two gradient
//! buffers per level in their own buffers, every conv's weights packed twice), in MiB, and the
//! largest buffers.

use std::path::Path;
use surftex::engine::gpu::plan::Plan;
use surftex::engine::network::Stage;
use surftex::engine::{LayerSet, Network};
use surftex::precompute::Precompute;
use surftex::weights::Vgg;

const MIB: f64 = (1u64 << 20) as f64;

/// The bytes of the engine's layout before liveness sharing (its old `Plan::total_bytes`):
/// the same tables and per-layer buffers, but every stage's activation kept in its own
/// buffer, two gradient buffers per level sized by the largest stage there, the network
/// input, the texel gradient and both weight packings.
fn before_sharing(net: &Network, plan: &Plan) -> u64 {
    let depth = net.depth();
    let levels = net.levels_needed();
    let mut grad_slot = vec![0usize; depth];
    let level_of: Vec<usize> = (0..depth).map(|i| plan.stage_level(i)).collect();
    for i in (0..depth.saturating_sub(1)).rev() {
        grad_slot[i] = if level_of[i] == level_of[i + 1] { 1 - grad_slot[i + 1] } else { 0 };
    }
    let input_slot = if depth > 0 && level_of[0] == 0 { 1 - grad_slot[0] } else { 0 };
    let mut slots = vec![[0u64; 2]; levels];
    for i in 0..depth {
        let s = &mut slots[level_of[i]][grad_slot[i]];
        *s = (*s).max(plan.stage_floats(i) as u64 * 4);
    }
    let n0 = plan.tensors.iter().find(|t| t.0 == surftex::engine::gpu::plan::Tensor::Input).map_or(0, |t| t.1 as u64 * 4);
    slots[0][input_slot] = slots[0][input_slot].max(n0);
    let acts: u64 = (0..depth).map(|i| plan.stage_floats(i) as u64 * 4).sum();
    let grads: u64 = slots.iter().map(|s| s[0] + s[1]).sum();
    let weights_again: u64 =
        net.stages[..depth].iter().map(|s| if let Stage::Conv { conv, .. } = s { conv.forward.len() as u64 * 4 } else { 0 }).sum();
    let partials: u64 = plan.tensors.iter().filter(|t| matches!(t.0, surftex::engine::gpu::plan::Tensor::Partials(_))).map(|t| t.1 as u64 * 4).sum();
    let shared: u64 = plan.shared.iter().sum();
    // Now: shared buffers hold acts, grads, input, input gradient and partials; then: each apart.
    plan.total_bytes() - shared + acts + grads + n0 + partials + weights_again
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    if args.len() < 2 {
        eprintln!("usage: gpu_memory PRECOMPUTE WEIGHTS [LAYERS]");
        std::process::exit(2);
    }
    let pre = Precompute::open(Path::new(&args[0])).unwrap_or_else(|e| {
        eprintln!("gpu_memory: {e}");
        std::process::exit(2)
    });
    let vgg = Vgg::load(Path::new(&args[1])).unwrap_or_else(|e| {
        eprintln!("gpu_memory: {e}");
        std::process::exit(2)
    });
    let layers = match args.get(2) {
        Some(l) => LayerSet::Named(l.split(',').map(|s| s.trim().to_string()).collect()),
        None => LayerSet::All,
    };
    let net = Network::new(&vgg, &layers, "LAYERS").unwrap_or_else(|e| {
        eprintln!("gpu_memory: {e}");
        std::process::exit(2)
    });
    let tables = pre.tables();
    let plan = Plan::new(&net, &tables).unwrap_or_else(|e| {
        eprintln!("gpu_memory: {e}");
        std::process::exit(1)
    });
    let total = plan.total_bytes();
    let mut largest: Vec<&(String, u64)> = plan.buffers.iter().collect();
    largest.sort_by_key(|b| std::cmp::Reverse(b.1));
    let before = before_sharing(&net, &plan);
    println!(
        "{}",
        serde_json::json!({
            "texels": tables.levels[0].count,
            "layers": net.chosen.len(),
            "plan_mib": total as f64 / MIB,
            "buffers": plan.buffers.len(),
            "transient_unshared_mib": plan.unshared_bytes() as f64 / MIB,
            "transient_shared_mib": plan.shared.iter().sum::<u64>() as f64 / MIB,
            "before_sharing_mib": before as f64 / MIB,
            "ratio_to_before": total as f64 / before as f64,
            "largest": largest.iter().take(8).map(|b| serde_json::json!({"what": b.0, "mib": b.1 as f64 / MIB})).collect::<Vec<_>>(),
        })
    );
}
