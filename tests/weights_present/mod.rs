//! The default VGG16 weights for the tests that need them: present, or a failure under CI.
//!
//! `make test` runs `make weights` first and CI sets `CI`, so there a missing file is a broken
//! setup and the test fails; on a developer machine without the weights the test says so on
//! stderr and passes without checking anything (it cannot, without the weights).

use std::path::{Path, PathBuf};

/// Where `make weights` puts the default weights, relative to the crate root.
pub const DEFAULT_WEIGHTS: &str = "cache/weights/vgg16-imagenet.safetensors";

/// The default weights' path; `None` (after saying so) when they are absent outside CI.
///
/// # Panics
/// When they are absent and the `CI` environment variable is set.
pub fn default_weights() -> Option<PathBuf> {
    let w = Path::new(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_WEIGHTS);
    if w.is_file() {
        return Some(w);
    }
    assert!(std::env::var_os("CI").is_none(), "CI without {}: run `make weights`", w.display());
    eprintln!("SKIPPED: {} is absent (run `make weights`)", w.display());
    None
}
