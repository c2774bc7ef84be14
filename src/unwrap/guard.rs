//! What unwrap checks on a cleaned mesh before handing it to xatlas, and how xatlas's failures
//! on user input are reported.
//!
//! xatlas works in single precision and squares lengths: coordinates whose extent is far from
//! 1 overflow or underflow (no output after minutes, or faces left out of every chart), and a
//! mesh whose shortest edge is below f32 resolution of its extent has faces that collapse.
//! Such inputs are refused up front (exit 2) rather than hanging or failing inside xatlas.

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use std::path::Path;

/// The bounding-box extent (longest side) must lie in this range.
pub const EXTENT_RANGE: (f64, f64) = (1e-15, 1e15);
/// Extent over shortest edge at most this (f32 has about 7 significant digits).
pub const MAX_DYNAMIC_RANGE: f64 = 1e7;

/// Refuse coordinates xatlas cannot chart (see the module docs).
pub fn check_scale(mesh: &Mesh, path: &Path) -> Result<()> {
    let Some((lo, hi)) = mesh.bounds() else { return Ok(()) };
    let extent = (hi - lo).max_element();
    if !(extent >= EXTENT_RANGE.0 && extent <= EXTENT_RANGE.1) {
        return Err(Error::input(
            path,
            format!(
                "the mesh extent {extent:e} is outside {:e}..{:e}; rescale the coordinates (unwrap charts in single precision)",
                EXTENT_RANGE.0, EXTENT_RANGE.1
            ),
        ));
    }
    let shortest = (0..mesh.triangles.len())
        .flat_map(|f| {
            let [a, b, c] = mesh.corners(f);
            [(b - a).length(), (c - b).length(), (a - c).length()]
        })
        .fold(f64::INFINITY, f64::min);
    if extent / shortest > MAX_DYNAMIC_RANGE {
        return Err(Error::input(
            path,
            format!(
                "degenerate dynamic range: the shortest edge ({shortest:e}) is {:.1e} times below the mesh extent ({extent:e}), beyond single precision (limit {MAX_DYNAMIC_RANGE:e}); remove the tiny faces or split the mesh",
                extent / shortest
            ),
        ));
    }
    Ok(())
}

/// xatlas failing on a mesh that passed the checks, or charts that do not fit the resolution,
/// are about the input: exit 2 naming the file (and the option to change, if any).
pub fn name_input(e: Error, input: &Path) -> Error {
    match e {
        Error::Input { path, message } if path == Path::new("--resolution") => Error::input(input, message),
        Error::Internal(m) if m.starts_with("xatlas") => Error::input(input, format!("cannot unwrap: {m}")),
        other => other,
    }
}
