//! Precompute a mesh in memory: load it, unwrap it with xatlas, compute the surface-CNN tables,
//! and optionally write them as a tables file (`docs/precompute-format.md`), all without the
//! cache or the binaries.
//!
//! ```sh
//! cargo run --release --example precompute_in_memory -- \
//!     /work/shared/assets/meshes/suzanne.obj 128 6 suzanne.stp
//! ```
//!
//! Arguments: MESH [RESOLUTION=128] [LEVELS=6] [OUT.stp]. Prints one JSON line, as the
//! binaries do (bad input: exit status 2 and one line on stderr).

use std::path::PathBuf;
use surftex::precompute::{self, Params, Precompute, TangentRule};
use surftex::{mesh, unwrap, Error};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    surftex::cli::run("precompute_in_memory", move || {
        let input = PathBuf::from(args.first().ok_or_else(|| Error::input("MESH", "usage: MESH [RESOLUTION] [LEVELS] [OUT.stp]"))?);
        let number = |i: usize, name: &str, default: usize| -> surftex::Result<usize> {
            args.get(i).map_or(Ok(default), |s| s.parse().map_err(|_| Error::input(name, format!("{s} is not a number"))))
        };
        let resolution = number(1, "RESOLUTION", 128)? as u32;
        let levels = number(2, "LEVELS", 6)?;

        // 1. Load and clean the mesh (the same loader and weld rule as `unwrap`).
        let (mesh, _report) = mesh::load_with_report(&input)?;

        // 2. Unwrap in memory for a resolution² texture (`unwrap` would also write a cache entry).
        let options = unwrap::UnwrapOptions { resolution, ..Default::default() };
        let unwrapped = unwrap::unwrap_mesh(&mesh, &options)?;

        // 3. Every table the surface VGG needs: texels, frames, taps, graphs, poolings.
        let params = Params { width: resolution, height: resolution, levels, tangents: TangentRule::Paper };
        let computed = precompute::compute(&unwrapped.mesh, &params)?;
        let items: Vec<usize> = computed.tables.levels.iter().map(|l| l.count).collect();
        let failed: Vec<u64> = computed.stats.iter().map(|s| s.failed).collect();

        // 4. Optionally write the tables file, keyed as the stages would key it: the upstream key
        //    is the key `unwrap` gives this input and these options.
        let mut written = None;
        if let Some(out) = args.get(3) {
            let upstream = unwrap::cache_key(&input, &options)?;
            let key = precompute::stage::key(&upstream, &params);
            let path = precompute::file::write(out.as_ref(), &key, &upstream, &params, &computed)?;
            Precompute::open(&path)?; // read back and verify, as every reader does
            written = Some(path);
        }
        Ok(serde_json::json!({
            "charts": unwrapped.charts,
            "texels": items[0],
            "items_per_level": items,
            "failed_taps_per_level": failed,
            "texel_size": computed.texel_size,
            "written": written,
        }))
    })
}
