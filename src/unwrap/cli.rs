//! The `unwrap` binary's arguments, and its summary on stderr.

use super::{run_with, Options, Outcome, UnwrapOptions};
use crate::cli::Terminal;
use crate::error::Result;
use crate::stage::Progress;
use std::path::PathBuf;

/// `unwrap MESH [--resolution N] [--padding P] [--keep-uvs] [--cache-dir D]`.
#[derive(clap::Parser, Debug, Clone)]
#[command(name = "unwrap", about = "UV-unwrap a mesh (OBJ, glTF, GLB) with xatlas into the surftex cache")]
pub struct Args {
    /// Input mesh (.obj, .gltf, .glb).
    pub mesh: PathBuf,
    /// Side of the square texture to pack the charts for.
    #[arg(long, default_value_t = UnwrapOptions::default().resolution)]
    pub resolution: u32,
    /// Minimum number of free texels between charts.
    #[arg(long, default_value_t = UnwrapOptions::default().padding)]
    pub padding: u32,
    /// Keep the input's UVs when they are a valid layout at this resolution.
    #[arg(long)]
    pub keep_uvs: bool,
    /// Cache directory (default $SURFTEX_CACHE, else ./cache).
    #[arg(long)]
    pub cache_dir: Option<PathBuf>,
}

pub fn main(args: Args) -> Result<Outcome> {
    let options = Options {
        input: args.mesh.clone(),
        unwrap: UnwrapOptions { resolution: args.resolution, padding: args.padding, keep_uvs: args.keep_uvs },
        cache_root: crate::cache::cache_root(args.cache_dir.as_deref()),
    };
    let term = Terminal::notes();
    let out = run_with(&options, &term)?;
    let r = &out.report;
    if out.reused {
        term.note(&format!("unwrap: reusing cache entry {}", out.entry.dir.display()));
    } else {
        term.note(&format!("unwrap: {}: {}", args.mesh.display(), r.load.summary()));
        if let Some(why) = &r.keep_uvs_rejected {
            term.note(&format!("unwrap: input UVs not kept: {why}; unwrapping with xatlas"));
        }
        term.note(&format!(
            "unwrap: {} charts, {:.1}% of {}² texels used, angle distortion {:.3}, area distortion {:.3} ({:.2} s)",
            r.charts,
            100.0 * r.utilization,
            r.resolution,
            r.distortion.angle.mean,
            r.distortion.area.mean,
            out.timings.total
        ));
        term.note(&format!("unwrap: wrote {}", out.entry.dir.display()));
    }
    Ok(out)
}
