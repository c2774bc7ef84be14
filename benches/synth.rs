//! `make bench-synth`'s measurements on our side (see benches/synth.sh for the whole run):
//!
//! - `speed PRECOMPUTE WEIGHTS [STEPS]`: median seconds per optimization step of the surface
//!   network on the precompute's texels, and of the same engine's dense 2D network on a square
//!   image with the same number of pixels (what PyTorch's baseline step runs).
//! - `quality PRECOMPUTE STYLE WEIGHTS [STEPS]`: final loss of a full synthesis on the surface
//!   and of plain 2D synthesis by the same engine on a square image of the same pixel count.
//!
//! Each prints one JSON line.

use std::path::Path;
use std::time::Instant;
use surftex::engine::{CpuEngine, Domain, Engine, Gram, LayerSet, Network};
use surftex::precompute::Precompute;
use surftex::synth::{checkpoint::Checkpoint, initial_texels, optimize, style_targets};
use surftex::weights::Vgg;

/// CPU seconds (user + system, all threads) of this process so far. On a shared machine the
/// wall time depends on the neighbours; CPU time much less, so both are reported.
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(|a, b| a.partial_cmp(b).unwrap());
    t[t.len() / 2]
}

/// Median (wall, CPU) seconds per step.
fn median_step(engine: &mut dyn Engine, targets: &[Gram], steps: usize) -> (f64, f64) {
    let n = engine.locations();
    let mut state = Checkpoint::fresh(initial_texels(n, 0), String::new());
    let (mut times, mut cpu) = (Vec::new(), Vec::new());
    let (mut last, mut last_cpu) = (Instant::now(), cpu_seconds());
    optimize(engine, targets, &mut state, steps + 1, 0.1, &[], |_| {
        times.push(last.elapsed().as_secs_f64());
        cpu.push(cpu_seconds() - last_cpu);
        last = Instant::now();
        last_cpu = cpu_seconds();
        Ok(())
    })
    .unwrap();
    // The first step warms caches and the allocator.
    (median(times[1..].to_vec()), median(cpu[1..].to_vec()))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let mode = args.first().map(String::as_str).unwrap_or("");
    match mode {
        "speed" => {
            let pre = Precompute::open(Path::new(&args[1])).unwrap();
            let vgg = Vgg::load(Path::new(&args[2])).unwrap();
            let steps: usize = args.get(3).map_or(5, |s| s.parse().unwrap());
            let net = Network::new(&vgg, &LayerSet::All, "bench").unwrap();
            let tables = pre.tables();
            let n = tables.levels[0].count;
            let side = (n as f64).sqrt().round() as usize;
            // Targets: Grams of a random image (their values do not change the cost).
            let mut dense = CpuEngine::new(&net, Domain::Grid { width: side, height: side }).unwrap();
            let targets = dense.grams(&initial_texels(side * side, 7).iter().map(|v| v * 5.0).collect::<Vec<_>>()).unwrap();
            let dense_s = median_step(&mut dense, &targets, steps);
            let mut surface = CpuEngine::new(&net, Domain::Surface(tables.clone())).unwrap();
            let surface_s = median_step(&mut surface, &targets, steps);
            println!(
                "{}",
                serde_json::json!({
                    "texels": n, "dense_side": side, "threads": rayon::current_num_threads(),
                    "surface_seconds_per_step": surface_s.0, "dense2d_seconds_per_step": dense_s.0,
                    "surface_cpu_seconds_per_step": surface_s.1, "dense2d_cpu_seconds_per_step": dense_s.1,
                })
            );
        }
        "quality" => {
            let pre = Precompute::open(Path::new(&args[1])).unwrap();
            let style = Path::new(&args[2]);
            let vgg = Vgg::load(Path::new(&args[3])).unwrap();
            let steps: usize = args.get(4).map_or(500, |s| s.parse().unwrap());
            let net = Network::new(&vgg, &LayerSet::All, "bench").unwrap();
            let targets = style_targets(&net, style, 1.0).unwrap();
            let tables = pre.tables();
            let n = tables.levels[0].count;
            let side = (n as f64).sqrt().round() as usize;
            let run = |engine: &mut dyn Engine| {
                let m = engine.locations();
                let mut state =
                    Checkpoint::fresh(initial_texels(m, 0), String::new());
                optimize(engine, &targets, &mut state, steps, 0.1, &[200, 400], |_| Ok(())).unwrap();
                let g = engine.grams(&state.texels).unwrap();
                g.iter().zip(&targets).map(|(a, b)| a.mse(b)).sum::<f64>() / targets.len() as f64
            };
            let surface = run(&mut CpuEngine::new(&net, Domain::Surface(tables.clone())).unwrap());
            let dense = run(&mut CpuEngine::new(&net, Domain::Grid { width: side, height: side }).unwrap());
            println!(
                "{}",
                serde_json::json!({
                    "texels": n, "dense_side": side, "steps": steps,
                    "surface_final_loss": surface, "dense2d_final_loss": dense, "ratio": surface / dense,
                })
            );
        }
        _ => {
            eprintln!("usage: synth-bench speed PRECOMPUTE WEIGHTS [STEPS] | quality PRECOMPUTE STYLE WEIGHTS [STEPS]");
            std::process::exit(2);
        }
    }
}
