//! Run the texture optimization from Rust with a progress callback, then write the texture.
//!
//! `surftex::synth::run_with` (what the `synth` binary calls) reports its steps to a
//! `surftex::stage::Progress` but cannot be stopped from it. So this example drives the same
//! pieces `run_with` does — network, style Gram targets, CPU engine,
//! [`surftex::synth::optimize`] — and gets a call after every step, where an application could
//! update its own progress display or stop early.
//!
//! ```sh
//! cargo run --release --example precompute_in_memory -- /work/shared/assets/meshes/suzanne.obj 128 6 suzanne.stp
//! cargo run --release --example synth_with_progress -- suzanne.stp /work/shared/assets/styles/dots.png 20 suzanne.png
//! ```
//!
//! Arguments: TABLES.stp STYLE [STEPS=20] [OUT.png=texture.png]
//! [WEIGHTS=cache/weights/vgg16-imagenet.safetensors].

use std::path::PathBuf;
use surftex::engine::{CpuEngine, Domain, LayerSet, Network};
use surftex::precompute::Precompute;
use surftex::synth::{self, checkpoint::Checkpoint, image_io};
use surftex::weights::Vgg;
use surftex::Error;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    surftex::cli::run("synth_with_progress", move || {
        let usage = || Error::input("synth_with_progress", "usage: TABLES.stp STYLE [STEPS] [OUT.png] [WEIGHTS]");
        let tables_path = PathBuf::from(args.first().ok_or_else(usage)?);
        let style = PathBuf::from(args.get(1).ok_or_else(usage)?);
        let steps: usize = match args.get(2) {
            Some(s) => s.parse().map_err(|_| Error::input("STEPS", format!("{s} is not a number")))?,
            None => 20,
        };
        let out = PathBuf::from(args.get(3).map_or("texture.png", String::as_str));
        let weights = PathBuf::from(args.get(4).map_or("cache/weights/vgg16-imagenet.safetensors", String::as_str));

        let file = Precompute::open(&tables_path)?;
        let tables = file.tables();
        let net = Network::new(&Vgg::load(&weights)?, &LayerSet::All, "layers")?;
        if tables.levels.len() < net.levels_needed() {
            return Err(Error::input(&tables_path, format!("needs {} levels for every VGG layer", net.levels_needed())));
        }
        // Gram matrices of the exemplar through the 2D network: the targets of the loss.
        let targets = synth::style_targets(&net, &style, 1.0)?;
        // The same network walking the surface tables instead of a pixel grid.
        let mut engine = CpuEngine::new(&net, Domain::Surface(tables.clone()))?;
        let n = tables.levels[0].count;
        // fingerprint: only checked when resuming from a checkpoint file.
        let mut state = Checkpoint::fresh(synth::initial_texels(n, 0), String::new());
        // The reference schedule: lr 0.1, halved after steps 200 and 400.
        synth::optimize(&mut engine, &targets, &mut state, steps, 0.1, &[200, 400], |s| {
            eprintln!("step {}/{steps}: style loss {:.4e}", s.step, s.losses.last().copied().unwrap_or(f64::NAN));
            Ok(()) // an Err here stops the loop and is returned by optimize
        })?;
        // Texels back into the W×H image; unused pixels filled by dilation, as synth writes it.
        let image = image_io::dilated_texture(&tables, &state.texels);
        let written = surftex::atomic::write_bytes(&out, &image_io::png_bytes(&image)?)?;
        Ok(serde_json::json!({ "texture": written, "steps": state.step, "losses": state.losses }))
    })
}
