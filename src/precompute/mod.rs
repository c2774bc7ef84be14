//! precompute: the surface-CNN tables of one (unwrapped mesh, resolution), in one mmap-able,
//! content-addressed file. (Being built under issue 3; the signatures below are the contract
//! synth and inspect code against.)

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::tables::{SurfaceTables, SurfaceTablesOwned};
use std::path::Path;

/// How tangent frames are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TangentRule {
    /// The paper's: Gram–Schmidt of a fixed vector against N.
    Paper,
    /// The reference code's: area-weighted face tangents per vertex, interpolated.
    Vertex,
}

/// Every parameter that changes the tables.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    pub width: u32,
    pub height: u32,
    pub levels: usize,
    pub tangents: TangentRule,
}

/// Tables computed in memory (what the file stores, before writing).
pub struct Computed {
    pub tables: SurfaceTablesOwned,
}

/// Compute every table for `mesh` (which must have UVs) in memory.
pub fn compute(_mesh: &Mesh, _params: &Params) -> Result<Computed> {
    Err(Error::Internal("precompute is not built yet".into()))
}

/// A precompute file, memory-mapped.
pub struct Precompute {
    _private: (),
}

impl Precompute {
    pub fn open(path: &Path) -> Result<Precompute> {
        Err(Error::input(path, "precompute files are not built yet"))
    }
    /// Zero-copy view of the tables.
    pub fn tables(&self) -> SurfaceTables<'_> {
        unreachable!("precompute is not built yet")
    }
    /// The unwrapped mesh the tables were computed on, in the input's own coordinates, UVs
    /// included (for writing the textured GLB).
    pub fn mesh(&self) -> Mesh {
        unreachable!("precompute is not built yet")
    }
    pub fn key(&self) -> &str {
        unreachable!("precompute is not built yet")
    }
}

/// First bytes of every precompute file.
pub const MAGIC: &[u8; 8] = b"SURFTEXP";

/// What `inspect FILE` should do with a precompute file besides the summary.
#[derive(Clone, Debug, Default)]
pub struct InspectOptions {
    pub verify: bool,
    pub export: Option<std::path::PathBuf>,
    pub png: Option<std::path::PathBuf>,
}

/// `inspect` on a precompute file: the summary (JSON) and the requested extras.
pub fn inspect(path: &Path, _opts: &InspectOptions) -> Result<serde_json::Value> {
    Err(Error::input(path, "precompute inspection is not built yet"))
}
