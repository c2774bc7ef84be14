//! Style transfer inside a synth run (`--content`): the content texels, `ao.png` when the
//! content is the baked AO, and the run's `content` JSON object (the loss's style and content
//! columns of `loss.csv` are written by [`super::run`] with the rest of the log).

use super::{image_io, ContentOptions};
use crate::atomic;
use crate::content::{self, Source};
use crate::error::{Error, Result};
use crate::precompute::Precompute;
use crate::tables::SurfaceTables;
use std::path::Path;
use std::time::Instant;

/// The content of a run, computed before anything is written.
pub struct Prepared {
    /// RGB in [0,1] per used texel (`texels × 3`).
    pub texels: Vec<f32>,
    /// Seconds it took (the AO bake or the transfer).
    pub seconds: f64,
}

/// Compute the content texels (checks the source: exit 2 naming the file on bad input).
pub fn prepare(opts: &ContentOptions, pre: &Precompute) -> Result<Prepared> {
    if !(opts.weight.is_finite() && opts.weight >= 0.0) {
        return Err(Error::input("--content-weight", format!("must be a finite non-negative number, got {}", opts.weight)));
    }
    if let Source::Ao(a) = &opts.source {
        if a.rays == 0 {
            return Err(Error::input("--ao-rays", "must be at least 1"));
        }
    }
    let start = Instant::now();
    let texels = content::texels(&opts.source, pre)?;
    Ok(Prepared { texels, seconds: start.elapsed().as_secs_f64() })
}

/// Write what the content adds to the outputs (`ao.png` for `ao`) and describe it.
pub fn outputs(
    c: &Prepared,
    opts: &ContentOptions,
    tables: &SurfaceTables,
    out: &Path,
    [style, content_loss]: [f64; 2],
) -> Result<serde_json::Value> {
    let (source, ao_png, rays) = match &opts.source {
        Source::Layout(p) | Source::Mesh(p) => (p.display().to_string(), None, None),
        Source::Ao(a) => {
            let png = image_io::png_bytes(&image_io::dilated_texture(tables, &c.texels))?;
            (String::from("ao"), Some(atomic::write_bytes(out.join("ao.png"), &png)?), Some(a.rays))
        }
    };
    Ok(serde_json::json!({
        "source": source,
        "kind": opts.source.kind(),
        "weight": opts.weight,
        "layers": opts.layers,
        "ao": ao_png,
        "ao_rays": rays,
        "seconds": c.seconds,
        "final_style": style,
        "final_content": content_loss,
    }))
}
