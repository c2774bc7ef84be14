//! `make bench-invariants`: the cost of the tables invariant check that `Precompute::open` runs
//! (issue 14), next to one synth step on the same tables, in one run.
//!
//! `invariants PRECOMPUTE WEIGHTS [STEPS]` prints one JSON line: median wall seconds of the
//! invariant pass (`check_invariants`), of its gutter part alone (`invariants::check_gutter`: the
//! `gutter_*` sections synth's texture writer reads), of the payload hash, of one surface-network step
//! (forward + backward + Adam, every layer), and the ratio check / step.

use std::path::Path;
use std::time::Instant;
use surftex::engine::{CpuEngine, Domain, Engine, LayerSet, Network};
use surftex::limits::Limits;
use surftex::precompute::Precompute;
use surftex::synth::{checkpoint::Checkpoint, initial_texels, optimize};
use surftex::weights::Vgg;

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(|a, b| a.partial_cmp(b).unwrap());
    t[t.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    if args.len() < 2 {
        eprintln!("usage: invariants PRECOMPUTE WEIGHTS [STEPS]");
        std::process::exit(2);
    }
    let path = Path::new(&args[0]);
    let steps: usize = args.get(2).map_or(3, |s| s.parse().unwrap());
    let pre = Precompute::open(path).unwrap();
    let time = |f: &dyn Fn()| {
        median(
            (0..5)
                .map(|_| {
                    let t = Instant::now();
                    f();
                    t.elapsed().as_secs_f64()
                })
                .collect(),
        )
    };
    let check = time(&|| pre.check_invariants(&Limits::DEFAULT).unwrap());
    let texels = pre.tables().texel_pixel.len() as u64;
    let gutter = time(&|| surftex::precompute::invariants::check_gutter(&pre, texels).unwrap());
    let hash = time(&|| pre.verify_hash().unwrap());

    let vgg = Vgg::load(Path::new(&args[1])).unwrap();
    let net = Network::new(&vgg, &LayerSet::All, "bench").unwrap();
    let tables = pre.tables();
    let n = tables.levels[0].count;
    let mut engine = CpuEngine::new(&net, Domain::Surface(tables.clone())).unwrap();
    let targets = engine.grams(&initial_texels(n, 7).iter().map(|v| v * 5.0).collect::<Vec<_>>()).unwrap();
    let mut state = Checkpoint::fresh(initial_texels(n, 0), String::new());
    let mut times = Vec::new();
    let mut last = Instant::now();
    optimize(&mut engine, &targets, &mut state, steps + 1, 0.1, &[], |_| {
        times.push(last.elapsed().as_secs_f64());
        last = Instant::now();
        Ok(())
    })
    .unwrap();
    // The first step warms caches and the allocator.
    let step = median(times[1..].to_vec());
    println!(
        "{}",
        serde_json::json!({
            "texels": n, "threads": rayon::current_num_threads(),
            "invariant_check_seconds": check, "gutter_check_seconds": gutter,
            "gutter_pixels": pre.info("gutter_pixel").map_or(0, |s| s.shape[0]), "payload_hash_seconds": hash,
            "synth_step_seconds": step, "check_over_step": check / step,
            "open_checks_over_step": (check + hash) / step,
        })
    );
}
