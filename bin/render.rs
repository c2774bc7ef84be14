//! `render`: headless views of a textured mesh (see `surftex::render`).
use clap::Parser;

fn main() {
    // Mesa's implicit device-select Vulkan layer connects to a Wayland/X display to rank GPUs,
    // and on a headless machine prints "error: XDG_RUNTIME_DIR is invalid" lines that look like
    // our failures. wgpu chooses the adapter itself, so the layer is switched off unless the
    // user set the variable. Done first, while the process has a single thread.
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    let args = surftex::render::cli::Args::parse();
    surftex::cli::run("render", move || surftex::render::cli::main(args))
}
