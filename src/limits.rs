//! The input limits: how big an input may be before a stage refuses it (exit 2 naming the limit
//! and how to raise it) rather than running out of memory or time. Each has a default and an
//! environment variable that raises (or lowers) it; README.md lists them in one table.
//!
//! Read once per run with [`Limits::from_env`] and passed down: no global state.

use crate::error::{Error, Result};
use std::path::Path;

/// One limit: its name in messages and the environment variable that sets it.
#[derive(Clone, Copy, Debug)]
pub struct Limit {
    pub name: &'static str,
    pub env: &'static str,
    pub default: u64,
}

/// Every limit's value for this run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Triangles of a mesh after triangulation and flattening of the glTF scene graph.
    pub faces: u64,
    /// Vertices of a mesh as read (before welding).
    pub vertices: u64,
    /// Mesh instances of a glTF scene after flattening the node hierarchy.
    pub instances: u64,
    /// Depth of the glTF node hierarchy.
    pub node_depth: u64,
    /// Decoded pixels of a style image (width × height).
    pub image_pixels: u64,
    /// Bytes of a style image file.
    pub style_bytes: u64,
    /// Width and height of a precompute file's tables.
    pub tables_dim: u64,
}

impl Limits {
    /// xatlas needs about 10 kB per face: 500k faces stay within a few GB (a 1M-face file
    /// reached 10 GB and crashed).
    pub const FACES: Limit = Limit { name: "faces", env: "SURFTEX_MAX_FACES", default: 500_000 };
    pub const VERTICES: Limit = Limit { name: "vertices", env: "SURFTEX_MAX_VERTICES", default: 1_500_000 };
    pub const INSTANCES: Limit = Limit { name: "instances", env: "SURFTEX_MAX_INSTANCES", default: 4096 };
    pub const NODE_DEPTH: Limit = Limit { name: "node depth", env: "SURFTEX_MAX_NODE_DEPTH", default: 256 };
    pub const IMAGE_PIXELS: Limit = Limit { name: "image pixels", env: "SURFTEX_MAX_IMAGE_PIXELS", default: 4096 * 4096 };
    pub const STYLE_BYTES: Limit = Limit { name: "style file size", env: "SURFTEX_MAX_STYLE_BYTES", default: 256 << 20 };
    pub const TABLES_DIM: Limit = Limit { name: "tables dimension", env: "SURFTEX_MAX_TABLES_DIM", default: 16384 };

    pub const ALL: [Limit; 7] =
        [Self::FACES, Self::VERTICES, Self::INSTANCES, Self::NODE_DEPTH, Self::IMAGE_PIXELS, Self::STYLE_BYTES, Self::TABLES_DIM];

    /// The defaults, whatever the environment says (tests, library users).
    pub const DEFAULT: Limits = Limits {
        faces: Self::FACES.default,
        vertices: Self::VERTICES.default,
        instances: Self::INSTANCES.default,
        node_depth: Self::NODE_DEPTH.default,
        image_pixels: Self::IMAGE_PIXELS.default,
        style_bytes: Self::STYLE_BYTES.default,
        tables_dim: Self::TABLES_DIM.default,
    };

    /// The defaults, each overridden by its environment variable when that is set. A variable
    /// that is not a positive integer is an error naming it.
    pub fn from_env() -> Result<Limits> {
        let get = |l: Limit| -> Result<u64> {
            match std::env::var_os(l.env) {
                None => Ok(l.default),
                Some(v) => v
                    .to_str()
                    .and_then(|s| s.trim().replace('_', "").parse::<u64>().ok())
                    .filter(|&n| n > 0)
                    .ok_or_else(|| Error::input(Path::new(l.env), format!("the {} limit must be a positive integer, got {v:?}", l.name))),
            }
        };
        Ok(Limits {
            faces: get(Self::FACES)?,
            vertices: get(Self::VERTICES)?,
            instances: get(Self::INSTANCES)?,
            node_depth: get(Self::NODE_DEPTH)?,
            image_pixels: get(Self::IMAGE_PIXELS)?,
            style_bytes: get(Self::STYLE_BYTES)?,
            tables_dim: get(Self::TABLES_DIM)?,
        })
    }

    /// `from_env`, falling back to the defaults when a variable is malformed (for readers that
    /// cannot report an error of their own, e.g. `Default`-style constructors).
    pub fn from_env_or_default() -> Limits {
        Self::from_env().unwrap_or(Self::DEFAULT)
    }
}

impl Limit {
    /// The error for `path` exceeding this limit with `value`.
    pub fn exceeded(&self, path: &Path, what: &str, value: u64, max: u64) -> Error {
        Error::input(
            path,
            format!("{what}: {value} exceeds the {} limit of {max} (raise it with {}={})", self.name, self.env, value.max(max * 2)),
        )
    }
}
