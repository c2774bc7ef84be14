//! `unwrap MESH [--resolution N] [--padding P] [--keep-uvs] [--cache-dir D]`: UV-unwrap a mesh
//! into the cache and print one JSON line (key, obj, glb, report, charts, utilization, ...).

use clap::Parser;
use std::path::PathBuf;
use surftex::unwrap::{self, UnwrapOptions};

#[derive(Parser)]
#[command(name = "unwrap", about = "UV-unwrap a mesh (OBJ, glTF, GLB) with xatlas into the surftex cache")]
struct Args {
    /// Input mesh (.obj, .gltf, .glb).
    mesh: PathBuf,
    /// Side of the square texture to pack the charts for.
    #[arg(long, default_value_t = UnwrapOptions::default().resolution)]
    resolution: u32,
    /// Minimum number of free texels between charts.
    #[arg(long, default_value_t = UnwrapOptions::default().padding)]
    padding: u32,
    /// Keep the input's UVs when they are a valid layout at this resolution.
    #[arg(long)]
    keep_uvs: bool,
    /// Cache directory (default $SURFTEX_CACHE, else ./cache).
    #[arg(long)]
    cache_dir: Option<PathBuf>,
}

fn main() {
    let args = Args::parse();
    surftex::cli::run("unwrap", move || {
        let options = UnwrapOptions { resolution: args.resolution, padding: args.padding, keep_uvs: args.keep_uvs };
        let root = surftex::cache::cache_root(args.cache_dir.as_deref());
        let out = unwrap::run(&args.mesh, &options, &root)?;
        let r = &out.report;
        if out.reused {
            eprintln!("unwrap: reusing cache entry {}", out.entry.dir.display());
        } else {
            eprintln!("unwrap: {}: {}", args.mesh.display(), r.load.summary());
            if let Some(why) = &r.keep_uvs_rejected {
                eprintln!("unwrap: input UVs not kept: {why}; unwrapping with xatlas");
            }
            eprintln!(
                "unwrap: {} charts, {:.1}% of {}² texels used, angle distortion {:.3}, area distortion {:.3} ({:.2} s)",
                r.charts,
                100.0 * r.utilization,
                r.resolution,
                r.distortion.angle.mean,
                r.distortion.area.mean,
                out.timings.total
            );
            eprintln!("unwrap: wrote {}", out.entry.dir.display());
        }
        Ok(unwrap::stdout_json(&out))
    })
}
