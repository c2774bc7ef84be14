//! UV unwrapping with xatlas, and the unwrap cache entry.
//!
//! `unwrap MESH` loads and cleans the mesh ([`crate::mesh::load_with_report`]), UV-unwraps it
//! with xatlas packed for one `N×N` texture ([`atlas::pack`]), or keeps the input's own UVs
//! with `--keep-uvs` when they are a valid layout at that resolution, and writes the entry
//! `<cache>/unwrap/<key>/`:
//!
//! | file | content |
//! | --- | --- |
//! | `mesh.obj` | the welded mesh in the input's coordinates, with `vt` per corner |
//! | `mesh.glb` | the same mesh as binary glTF (no texture) |
//! | `report.json` | [`Report`]: cleaning counts, charts, utilisation, distortion |
//! | `entry.json` | [`EntryInfo`]: key, input path and hash, options, counts (written last) |
//!
//! Downstream stages find an entry with [`resolve`]. See `docs/unwrap.md`.

pub mod atlas;
pub mod cli;
pub mod entry;
mod ffi;
pub mod guard;
pub mod pack;
pub mod report;
pub mod stretch;

pub use entry::{resolve, EntryInfo, UnwrapEntry};

use crate::cache::{self, KeyBuilder};
use crate::error::{Error, Result};
use crate::mesh::{self, LoadReport, Mesh};
use std::path::Path;
use std::time::Instant;

/// Version of the unwrap entry's content; part of every key. Bump when the output of the same
/// input and options changes (loader rules, xatlas options, packing search, file layout).
pub const FORMAT_VERSION: u32 = 4;

/// The stage name in the cache.
pub const STAGE: &str = "unwrap";

/// Files of a complete entry (`entry.json` last: it marks the entry complete).
pub const ENTRY_FILES: [&str; 4] = ["mesh.obj", "mesh.glb", "report.json", "entry.json"];

/// Options of `unwrap`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct UnwrapOptions {
    /// Side of the square texture the atlas is packed for.
    pub resolution: u32,
    /// Minimum number of free texels between charts.
    pub padding: u32,
    /// Keep the input's UVs when they form a valid layout (in [0,1]², no two charts sharing a
    /// texel at the resolution, no mirrored faces inside a chart).
    pub keep_uvs: bool,
}

impl Default for UnwrapOptions {
    fn default() -> Self {
        UnwrapOptions { resolution: 1024, padding: 2, keep_uvs: false }
    }
}

impl UnwrapOptions {
    pub fn validate(&self) -> Result<()> {
        if !(8..=16384).contains(&self.resolution) {
            return Err(Error::input("--resolution", format!("{} is outside 8..=16384", self.resolution)));
        }
        if self.padding > 64 || self.padding * 8 >= self.resolution {
            return Err(Error::input("--padding", format!("{} is too large for resolution {}", self.padding, self.resolution)));
        }
        Ok(())
    }
}

/// Where the UVs came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UvSource {
    Xatlas,
    Input,
}

/// `report.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Report {
    pub key: String,
    pub input: String,
    pub load: LoadReport,
    pub resolution: u32,
    pub padding: u32,
    pub uv_source: UvSource,
    /// Why input UVs were not kept (with `--keep-uvs`).
    pub keep_uvs_rejected: Option<String>,
    pub charts: usize,
    /// Fraction of the resolution² texels used under the coverage rule of
    /// [`crate::mesh::raster`] (a triangle overlaps the texel with positive area): the texels
    /// precompute makes at that resolution, border texels included.
    pub utilization: f64,
    /// UV area over [0,1]² area.
    pub uv_area_fraction: f64,
    /// Texels per world unit of the packing (null for input UVs).
    pub texels_per_unit: Option<f64>,
    /// Faces split off their xatlas chart because their parameterization folded (null for
    /// input UVs).
    pub folded_faces: Option<usize>,
    /// Faces xatlas charted nowhere, collapsed onto a neighbour's UV (null for input UVs).
    pub uncharted_faces: Option<usize>,
    /// Charts added by cutting xatlas charts whose scale varied more than
    /// [`stretch::MAX_SCALE_RATIO`] (null for input UVs).
    pub scale_split_charts: Option<usize>,
    pub packing: atlas::PackingCheck,
    pub distortion: report::Distortion,
    pub components: usize,
    pub boundary_loops: usize,
    pub non_manifold_edges: usize,
}

/// Timings of one run (not stored in the entry, whose bytes must not depend on the machine).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Timings {
    pub total: f64,
    pub load: f64,
    /// Inside xatlas (charting and parameterization).
    pub xatlas: f64,
    /// Our packing (density search, rasterization, checks).
    pub pack: f64,
    pub pack_tries: usize,
    pub write: f64,
}

/// What `unwrap` produced or found.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub entry: UnwrapEntry,
    pub report: Report,
    pub reused: bool,
    pub timings: Timings,
}

/// The cache key of an input file (its bytes and format) and options.
pub fn cache_key(input: &Path, options: &UnwrapOptions) -> Result<String> {
    let bytes_hash = cache::hash_file(input).map_err(|_| Error::input(input, "cannot read mesh"))?;
    Ok(key_from_hash(&bytes_hash, format_label(input), options))
}

fn format_label(input: &Path) -> &'static str {
    // The loader picks the parser by extension: the same bytes could be read differently.
    let mut head = Vec::with_capacity(64);
    if let Ok(f) = std::fs::File::open(input) {
        use std::io::Read;
        let _ = f.take(64).read_to_end(&mut head);
    }
    match mesh::Format::detect(input, &head) {
        mesh::Format::Obj => "obj",
        mesh::Format::Gltf => "gltf",
    }
}

fn key_from_hash(input_hash: &str, format: &str, o: &UnwrapOptions) -> String {
    KeyBuilder::new(STAGE, FORMAT_VERSION)
        .str("input_blake3", input_hash)
        .str("format", format)
        .u64("resolution", o.resolution as u64)
        .u64("padding", o.padding as u64)
        .bool("keep_uvs", o.keep_uvs)
        .finish()
}

/// Unwrap a loaded mesh in memory (no cache): the mesh with its new UVs (or its own, kept with
/// `keep_uvs`), the chart of each face, and xatlas's packing figures when xatlas made the UVs.
/// With `keep_uvs`, [`Unwrapped::keep_uvs_rejected`] says why the input's UVs were not kept.
pub fn unwrap_mesh(mesh: &Mesh, options: &UnwrapOptions) -> Result<Unwrapped> {
    options.validate()?;
    let mut rejected = None;
    if options.keep_uvs {
        match keep_check(mesh, options) {
            Ok((face_chart, charts)) => {
                return Ok(Unwrapped { mesh: mesh.clone(), face_chart, charts, source: UvSource::Input, packed: None, keep_uvs_rejected: None });
            }
            Err(why) => rejected = Some(why),
        }
    }
    let packed = atlas::pack(mesh, atlas::PackParams { resolution: options.resolution, padding: options.padding })?;
    let mut out = mesh.clone();
    out.uvs = packed.uvs.clone();
    out.uv_triangles = packed.uv_triangles.clone();
    Ok(Unwrapped {
        mesh: out,
        face_chart: packed.face_chart.clone(),
        charts: packed.charts,
        source: UvSource::Xatlas,
        packed: Some(packed),
        keep_uvs_rejected: rejected,
    })
}

/// An unwrapped mesh in memory.
#[derive(Clone, Debug)]
pub struct Unwrapped {
    pub mesh: Mesh,
    pub face_chart: Vec<u32>,
    pub charts: usize,
    pub source: UvSource,
    pub packed: Option<atlas::Packed>,
    /// Why the input's UVs were not kept (only when `keep_uvs` was asked and they failed).
    pub keep_uvs_rejected: Option<String>,
}

/// Whether the input's UVs can be kept: returns their charts, or why not.
fn keep_check(mesh: &Mesh, o: &UnwrapOptions) -> std::result::Result<(Vec<u32>, usize), String> {
    if !mesh.has_uvs() {
        return Err("the input has no UVs".into());
    }
    let (face_chart, charts) = atlas::uv_charts(mesh);
    let check = atlas::check_packing(&mesh.uvs, &mesh.uv_triangles, &face_chart, o.resolution, o.padding);
    if check.outside_corners > 0 {
        return Err(format!("{} UV corners lie outside [0,1]²", check.outside_corners));
    }
    if check.overlap_texels > 0 {
        return Err(format!("{} texels are shared by two charts at {}²", check.overlap_texels, o.resolution));
    }
    if check.padding_violations > 0 {
        return Err(format!("{} texels are closer than {} texels to another chart", check.padding_violations, o.padding));
    }
    // A chart folded over itself shows as faces of both windings in one chart.
    let mut pos = vec![0usize; charts];
    let mut neg = vec![0usize; charts];
    for f in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.uv_corners(f);
        let s = (b - a).perp_dot(c - a);
        if s > 0.0 {
            pos[face_chart[f] as usize] += 1;
        } else if s < 0.0 {
            neg[face_chart[f] as usize] += 1;
        }
    }
    let folded = (0..charts).filter(|&c| pos[c] > 0 && neg[c] > 0).count();
    if folded > 0 {
        return Err(format!("{folded} UV charts fold over themselves (mixed winding)"));
    }
    Ok((face_chart, charts))
}

/// Build the report of an unwrapped mesh.
pub fn build_report(key: &str, input: &Path, load: &LoadReport, u: &Unwrapped, o: &UnwrapOptions) -> Report {
    let (utilization, uv_area_fraction) = report::utilization(&u.mesh, o.resolution);
    let packing = atlas::check_packing(&u.mesh.uvs, &u.mesh.uv_triangles, &u.face_chart, o.resolution, o.padding);
    let topo = u.mesh.topology();
    Report {
        key: key.to_string(),
        input: input.display().to_string(),
        load: load.clone(),
        resolution: o.resolution,
        padding: o.padding,
        uv_source: u.source,
        keep_uvs_rejected: u.keep_uvs_rejected.clone(),
        charts: u.charts,
        utilization,
        uv_area_fraction,
        texels_per_unit: u.packed.as_ref().map(|p| p.texels_per_unit),
        folded_faces: u.packed.as_ref().map(|p| p.folded_faces),
        uncharted_faces: u.packed.as_ref().map(|p| p.unassigned_faces),
        scale_split_charts: u.packed.as_ref().map(|p| p.scale_split_charts),
        packing,
        distortion: report::distortion(&u.mesh),
        components: topo.components,
        boundary_loops: topo.boundary_loops.len(),
        non_manifold_edges: topo.non_manifold_edges.len(),
    }
}

/// What the unwrap stage runs on: the mesh file, the unwrap's parameters (what its cache key
/// holds), and the cache it writes to.
#[derive(Clone, Debug)]
pub struct Options {
    pub input: std::path::PathBuf,
    pub unwrap: UnwrapOptions,
    pub cache_root: std::path::PathBuf,
}

/// Run the stage: load, unwrap, write (or reuse) the cache entry under `cache_root`, silently.
pub fn run(opts: &Options) -> Result<Outcome> {
    run_with(opts, &crate::stage::Silent)
}

/// [`run`], telling `progress` what it finds on the way (a damaged entry, loader notes).
pub fn run_with(opts: &Options, progress: &dyn crate::stage::Progress) -> Result<Outcome> {
    let (input, options, cache_root) = (opts.input.as_path(), &opts.unwrap, opts.cache_root.as_path());
    let t_start = Instant::now();
    options.validate()?;
    crate::cli::require_utf8("--cache-dir", cache_root)?;
    if !input.is_file() {
        let why = if input.exists() { "not a regular file" } else { "no such file" };
        return Err(Error::input(input, format!("cannot read mesh: {why}")));
    }
    let input_hash = cache::hash_file(input).map_err(|e| Error::input(input, format!("cannot read mesh: {e}")))?;
    let key = key_from_hash(&input_hash, format_label(input), options);
    let lock = cache::Entry::lock(cache_root, STAGE, &key)?;
    let result = produce(input, options, &key, input_hash, &lock, t_start, progress);
    if result.is_err() {
        // Leave no empty entry directory behind for an input that failed (remove_dir only
        // removes an empty one).
        let _ = std::fs::remove_dir(&lock.dir);
    }
    result
}

fn produce(
    input: &Path,
    options: &UnwrapOptions,
    key: &str,
    input_hash: String,
    lock: &cache::Entry,
    t_start: Instant,
    progress: &dyn crate::stage::Progress,
) -> Result<Outcome> {
    let key = key.to_string();
    if lock.has_all(&ENTRY_FILES) {
        match entry::open_dir(&lock.dir).and_then(|found| Ok((entry::read_report(&found)?, found))) {
            Ok((report, found)) => {
                let timings = Timings { total: t_start.elapsed().as_secs_f64(), ..Default::default() };
                return Ok(Outcome { entry: found, report, reused: true, timings });
            }
            // An entry that fails to read back or verify is rebuilt below (its files are
            // overwritten, entry.json last).
            Err(e) => {
                progress.note(&format!("unwrap: {e}; recomputing the entry"));
                let _ = std::fs::remove_file(lock.path("entry.json"));
            }
        }
    }
    let t = Instant::now();
    let (mesh, load) = mesh::load_with_report(input)?;
    let t_load = t.elapsed().as_secs_f64();
    for note in &load.notes {
        progress.note(&format!("unwrap: {}: {note}", input.display()));
    }
    guard::check_scale(&mesh, input)?;
    let u = unwrap_mesh(&mesh, options).map_err(|e| guard::name_input(e, input))?;
    let report = build_report(&key, input, &load, &u, options);
    if !report.packing.ok() {
        return Err(Error::Internal(format!("packing check failed: {:?}", report.packing)));
    }
    let t = Instant::now();
    let obj = lock.path("mesh.obj");
    let glb = lock.path("mesh.glb");
    mesh::export::write_obj(&obj, &u.mesh).map_err(writable)?;
    mesh::export::write_glb(&glb, &u.mesh, None).map_err(writable)?;
    let report_json = serde_json::to_vec_pretty(&report).map_err(|e| Error::Internal(e.to_string()))?;
    crate::atomic::write_bytes(lock.path("report.json"), &report_json).map_err(writable)?;
    let info = EntryInfo {
        key: key.clone(),
        format_version: FORMAT_VERSION,
        input: input.display().to_string(),
        input_blake3: input_hash,
        options: *options,
        vertices: u.mesh.positions.len(),
        faces: u.mesh.triangles.len(),
        uvs: u.mesh.uvs.len(),
        charts: u.charts,
        uv_source: u.source,
        files: entry::manifest(&lock.dir)?,
    };
    let info_json = serde_json::to_vec_pretty(&info).map_err(|e| Error::Internal(e.to_string()))?;
    crate::atomic::write_bytes(lock.path("entry.json"), &info_json).map_err(writable)?;
    let t_write = t.elapsed().as_secs_f64();
    let entry = UnwrapEntry { key, dir: lock.dir.clone(), obj, glb, report: lock.path("report.json"), info };
    let p = u.packed.as_ref();
    let timings = Timings {
        total: t_start.elapsed().as_secs_f64(),
        load: t_load,
        xatlas: p.map_or(0.0, |p| p.seconds_xatlas),
        pack: p.map_or(0.0, |p| p.seconds_pack),
        pack_tries: p.map_or(0, |p| p.pack_tries),
        write: t_write,
    };
    Ok(Outcome { entry, report, reused: false, timings })
}

/// A failed write inside the cache is the user's environment (read-only or full disk).
fn writable(e: Error) -> Error {
    match e {
        Error::Io { path, source } => Error::input(path, format!("cannot write the cache entry: {source}")),
        other => other,
    }
}

/// The stdout JSON line of a run.
impl crate::stage::Outcome for Outcome {
    fn json(&self) -> serde_json::Value {
        let o = self;
        serde_json::json!({
            "key": o.entry.key,
            "dir": o.entry.dir,
            "obj": o.entry.obj,
            "glb": o.entry.glb,
            "report": o.entry.report,
            "reused": o.reused,
            "charts": o.report.charts,
            "utilization": o.report.utilization,
            "uv_source": o.report.uv_source,
            "vertices": o.entry.info.vertices,
            "faces": o.entry.info.faces,
            "seconds": o.timings,
        })
    }
}
