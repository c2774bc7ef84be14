//! `make bench-weights`: time to load the default weights into the engine's layout
//! (`Vgg::load`: map, check, copy into `Vec<f32>` per layer), side by side with the floor of
//! reading the same bytes (`std::fs::read`), as a ratio, and against the target of a
//! fraction of a second. Page cache warm (one untimed load first); median of the runs.
//!
//! Usage: weights_load [FILE] (default cache/weights/vgg16-imagenet.safetensors; `make weights`).

use std::path::PathBuf;
use std::time::Instant;

fn median_ms(mut f: impl FnMut(), runs: usize) -> (f64, f64) {
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[runs / 2], t[0])
}

fn main() {
    let path = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with("--"))
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("cache/weights/vgg16-imagenet.safetensors"));
    if !path.exists() {
        eprintln!("{}: absent; run `make weights` first", path.display());
        std::process::exit(2);
    }
    let runs = 15;
    let vgg = surftex::weights::Vgg::load(&path).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let (load, load_min) = median_ms(|| drop(std::hint::black_box(surftex::weights::Vgg::load(&path).unwrap())), runs);
    let (read, read_min) = median_ms(|| drop(std::hint::black_box(std::fs::read(&path).unwrap())), runs);
    eprintln!(
        "{}: {} {} conv layers, {} parameters, {:.1} MB",
        path.display(),
        vgg.arch.name(),
        vgg.layers().count(),
        vgg.parameter_count(),
        bytes as f64 / 1e6
    );
    eprintln!("Vgg::load           median {load:7.2} ms (min {load_min:.2})");
    eprintln!("fs::read (floor)    median {read:7.2} ms (min {read_min:.2})");
    eprintln!("load / read         {:.2}x", load / read);
    eprintln!("load / 1 s target   {:.3}", load / 1000.0);
    println!(
        "{}",
        serde_json::json!({
            "bench": "weights_load",
            "file": path.display().to_string(),
            "bytes": bytes,
            "runs": runs,
            "load_ms_median": load,
            "load_ms_min": load_min,
            "read_ms_median": read,
            "read_ms_min": read_min,
            "load_over_read": load / read,
            "load_over_1s": load / 1000.0,
        })
    );
}
