//! `make bench-synth`'s measurements on our side (see benches/synth.sh for the whole run):
//!
//! - `speed PRECOMPUTE WEIGHTS [STEPS]`: median seconds per optimization step of the surface
//!   network on the precompute's texels, and of the same engine's dense 2D network on a square
//!   image with the same number of pixels (what PyTorch's baseline step runs); where the CPU
//!   has `avx512_bf16`, also the surface step with `--precision bf16` (`surface_bf16_*`, run
//!   right after the f32 one, and `bf16_over_f32`, the ratio of the two wall medians).
//! - `quality PRECOMPUTE STYLE WEIGHTS [STEPS]`: final loss of a full synthesis on the surface
//!   and of plain 2D synthesis by the same engine on a square image of the same pixel count.
//!
//! - `scaling WEIGHTS STEPS ROUNDS PRECOMPUTE...`: seconds per step per texel of the surface
//!   network at each precompute's resolution (the bunny at 256², 512², 1024², 2048² in
//!   `make bench-synth-scaling`), the resolutions interleaved round by round so that the
//!   machine's load falls alike on all of them; per resolution the median over rounds of each
//!   round's median step, wall and CPU seconds, the engine's recompute plan and its predicted
//!   peak, and the ratios to the first precompute. With `SCALING_RECOMPUTE=none` in the
//!   environment every block is kept instead (the time the default plan's recomputation costs).
//!
//! Each prints one JSON line.

use std::path::Path;
use std::time::Instant;
use surftex::engine::{CpuEngine, Domain, Engine, Gram, LayerSet, Network, Precision};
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
            drop(surface);
            let mut line = serde_json::json!({
                "texels": n, "dense_side": side, "threads": rayon::current_num_threads(),
                "surface_seconds_per_step": surface_s.0, "dense2d_seconds_per_step": dense_s.0,
                "surface_cpu_seconds_per_step": surface_s.1, "dense2d_cpu_seconds_per_step": dense_s.1,
            });
            if surftex::engine::bf16::available() {
                let mut bf = CpuEngine::new(&net, Domain::Surface(tables.clone())).unwrap();
                bf.set_precision(Precision::Bf16).unwrap();
                let bf_s = median_step(&mut bf, &targets, steps);
                line["surface_bf16_seconds_per_step"] = bf_s.0.into();
                line["surface_bf16_cpu_seconds_per_step"] = bf_s.1.into();
                line["bf16_over_f32"] = (bf_s.0 / surface_s.0).into();
            }
            println!("{line}");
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
        "scaling" => {
            let vgg = Vgg::load(Path::new(&args[1])).unwrap();
            let steps: usize = args[2].parse().unwrap();
            let rounds: usize = args[3].parse().unwrap();
            let pres: Vec<Precompute> = args[4..].iter().map(|p| Precompute::open(Path::new(p)).unwrap()).collect();
            let net = Network::new(&vgg, &LayerSet::All, "bench").unwrap();
            // Targets from a small dense image (their values do not change the cost).
            let targets = CpuEngine::new(&net, Domain::Grid { width: 64, height: 64 })
                .unwrap()
                .grams(&initial_texels(64 * 64, 7).iter().map(|v| v * 5.0).collect::<Vec<_>>())
                .unwrap();
            let mut per: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); pres.len()];
            let mut plans = vec![(Vec::new(), 0usize); pres.len()];
            for round in 0..rounds {
                for (j, pre) in pres.iter().enumerate() {
                    // The engine synth builds by default (its plan where the memory suffices).
                    let mut engine = CpuEngine::new(&net, Domain::Surface(pre.tables())).unwrap();
                    // SCALING_RECOMPUTE=none: every block kept (what recomputing costs).
                    if std::env::var("SCALING_RECOMPUTE").is_ok_and(|v| v == "none") {
                        engine.set_recompute(&[]);
                    }
                    plans[j] = (engine.recompute().to_vec(), engine.peak_bytes());
                    let (w, c) = median_step(&mut engine, &targets, steps);
                    eprintln!("scaling: round {round}, {} texels: {w:.3} s/step wall, {c:.3} CPU", engine.locations());
                    per[j].0.push(w);
                    per[j].1.push(c);
                }
            }
            let texels: Vec<usize> = pres.iter().map(|p| p.tables().levels[0].count).collect();
            let rows: Vec<serde_json::Value> = (0..pres.len())
                .map(|j| {
                    let (w, c) = (median(per[j].0.clone()), median(per[j].1.clone()));
                    let (w0, c0) = (median(per[0].0.clone()), median(per[0].1.clone()));
                    let (n, n0) = (texels[j] as f64, texels[0] as f64);
                    serde_json::json!({
                        "resolution": pres[j].header().width, "texels": texels[j],
                        "seconds_per_step": w, "cpu_seconds_per_step": c,
                        "wall_per_texel_ratio": (w / n) / (w0 / n0), "cpu_per_texel_ratio": (c / n) / (c0 / n0),
                        "rounds_wall": per[j].0, "rounds_cpu": per[j].1,
                        "recompute": plans[j].0, "peak_bytes_estimate": plans[j].1,
                    })
                })
                .collect();
            println!("{}", serde_json::json!({ "threads": rayon::current_num_threads(), "steps": steps, "rounds": rounds, "scales": rows }));
        }
        _ => {
            eprintln!("usage: synth-bench speed PRECOMPUTE WEIGHTS [STEPS] | quality PRECOMPUTE STYLE WEIGHTS [STEPS] | scaling WEIGHTS STEPS ROUNDS PRECOMPUTE...");
            std::process::exit(2);
        }
    }
}
