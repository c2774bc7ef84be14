//! The `precompute` stage's run: resolve the input, key the entry, reuse or compute, write
//! (the binary's arguments: [`super::cli`]).

use super::{compute_with, file, input, texels::BorderRule, LevelStats, Params, Precompute, TangentRule, FORMAT_VERSION};
use crate::cache::{self, Entry, KeyBuilder};
use crate::error::{Error, Result};
use crate::stage::Progress;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// Name of the tables file inside a precompute cache entry.
pub const FILE_NAME: &str = "tables.stp";

/// What to precompute.
#[derive(Clone, Debug)]
pub struct Options {
    pub unwrapped: String,
    pub resolution: u32,
    pub levels: usize,
    pub tangents: TangentRule,
    pub cache_dir: Option<PathBuf>,
    /// Border-texel rule ([`BorderRule::Clamp`] only to measure the old rule; hidden option).
    pub border_rule: BorderRule,
}

/// The cache key of a precompute entry: upstream key, every parameter, the format version.
pub fn key(upstream: &str, params: &Params) -> String {
    KeyBuilder::new("precompute", FORMAT_VERSION)
        .str("upstream", upstream)
        .u64("width", params.width as u64)
        .u64("height", params.height as u64)
        .u64("levels", params.levels as u64)
        .str("tangents", &params.tangents.spec())
        .finish()
}

/// The key of an entry computed under the old border rule (distinct from every default key).
fn key_with(upstream: &str, params: &Params, rule: BorderRule) -> String {
    match rule {
        BorderRule::Continue => key(upstream, params),
        BorderRule::Clamp => KeyBuilder::new("precompute", FORMAT_VERSION).str("base", &key(upstream, params)).str("border", "clamp").finish(),
    }
}

/// What a precompute run produced or found.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub key: String,
    pub path: PathBuf,
    pub reused: bool,
    pub upstream: String,
    pub params: Params,
    /// Items per level (texels at level 0).
    pub groups: Vec<usize>,
    pub stats: Vec<LevelStats>,
    /// The metadata's `texel_size` (per level).
    pub texel_size: serde_json::Value,
    pub seconds: f64,
}

pub fn run(req: &Options, progress: &dyn Progress) -> Result<Outcome> {
    let started = Instant::now();
    let opt = |m: String| Error::input("precompute", m);
    if req.resolution == 0 || req.resolution > 16384 {
        return Err(opt(format!("--resolution {} is out of range (1..=16384)", req.resolution)));
    }
    if req.levels == 0 || req.levels > 16 {
        return Err(opt(format!("--levels {} is out of range (1..=16)", req.levels)));
    }
    let root = cache::cache_root(req.cache_dir.as_deref());
    crate::cli::require_utf8("--cache-dir", &root)?;
    let inp = input::resolve(&req.unwrapped, &root)?;
    let params = Params { width: req.resolution, height: req.resolution, levels: req.levels, tangents: req.tangents };
    let key = key_with(&inp.upstream_key, &params, req.border_rule);
    let entry = Entry::lock(&root, "precompute", &key)?;
    let path = entry.path(FILE_NAME);
    let mut reused = false;
    let mut computed = None;
    if entry.has_all(&[FILE_NAME]) {
        match Precompute::open(&path) {
            Ok(_) => reused = true,
            Err(e) => progress.note(&format!("precompute: {e}; recomputing")),
        }
    }
    if reused {
        progress.note(&format!("precompute: reusing {} (same mesh and parameters)", path.display()));
    } else {
        progress.note(&format!(
            "precompute: {} at {}x{}, {} levels, tangents {}",
            inp.obj.display(),
            params.width,
            params.height,
            params.levels,
            params.tangents.spec()
        ));
        let c = compute_with(&inp.mesh, &params, req.border_rule).map_err(|e| match e {
            Error::Internal(m) => Error::input(&inp.obj, m),
            e => e,
        })?;
        for line in tangent_notes(&c.tangent_report) {
            progress.note(&line);
        }
        let t = Instant::now();
        file::write(&path, &key, &inp.upstream_key, &params, &c)?;
        let phases: Vec<String> = c.timings.iter().map(|(n, s)| format!("{n} {s:.2}")).collect();
        progress.note(&format!("precompute: phases (s): {}, write {:.2}", phases.join(", "), t.elapsed().as_secs_f64()));
        computed = Some(c);
    }
    let (groups, stats, texel_size) = match &computed {
        Some(c) => (c.tables.levels.iter().map(|l| l.count).collect::<Vec<_>>(), c.stats.clone(), json!(c.texel_size)),
        None => {
            let p = Precompute::open(&path)?;
            let g = p.tables().levels.iter().map(|l| l.count).collect();
            (g, p.stats(), p.meta()["texel_size"].clone())
        }
    };
    let seconds = started.elapsed().as_secs_f64();
    if !reused {
        progress.note(&format!("precompute: {} texels, groups per level {:?}, {:.2} s -> {}", groups[0], groups, seconds, path.display()));
    }
    Ok(Outcome { key, path, reused, upstream: inp.upstream_key, params, groups, stats, texel_size, seconds })
}

impl crate::stage::Outcome for Outcome {
    fn json(&self) -> serde_json::Value {
        json!({
            "key": self.key,
            "path": self.path.display().to_string(),
            "reused": self.reused,
            "upstream": self.upstream,
            "resolution": self.params.width,
            "levels": self.params.levels,
            "tangents": self.params.tangents.spec(),
            "texels": self.groups[0],
            "groups": self.groups,
            "invalid_taps": self.stats.iter().map(|s| s.failed).collect::<Vec<_>>(),
            "overshoot_corrections": self.stats.iter().map(|s| s.corrected).collect::<Vec<_>>(),
            "texel_size": self.texel_size,
            "seconds": self.seconds,
        })
    }
}

/// What the smooth field's report (also kept in the file's meta) says the user should know: where
/// the solve fell back to the vertex rule.
fn tangent_notes(report: &serde_json::Value) -> Vec<String> {
    let mut notes = Vec::new();
    if let Some(why) = report.get("fallback").and_then(|v| v.as_str()) {
        notes.push(format!("precompute: smooth tangents: {why}"));
    }
    if let Some(n) = report.get("fallback_components").and_then(|v| v.as_u64()).filter(|&n| n > 0) {
        notes.push(format!("precompute: smooth tangents: {n} component(s) without area or with a non-finite solve use the vertex rule"));
    }
    notes
}
