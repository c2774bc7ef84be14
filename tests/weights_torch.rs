//! PyTorch (`.pth` / `.pt`) and timm (`.safetensors`) importers on fixtures written by torch,
//! torchvision and timm themselves (tests/fixtures/weights/gen_fixtures.py): each must import to
//! exactly the reference weights.

mod weights_common;

use std::path::Path;
use surftex::weights::{import_with, Arch, ImportOptions, Preprocessing, Vgg, Widths};
use weights_common::{assert_matches_reference, fixture, input_msg};

fn import(name: &str, dir: &Path) -> surftex::Result<(serde_json::Value, Vgg)> {
    let dst = dir.join(format!("{name}.safetensors"));
    let json = import_with(&fixture(name), &dst, &ImportOptions { widths: Widths::Reduced, ..Default::default() })?;
    Ok((json, Vgg::load_with(&dst, Widths::Reduced)?))
}

#[test]
fn imports_torchvision_zip_state_dict() {
    let dir = tempfile::tempdir().unwrap();
    let (json, vgg) = import("vgg16_r32_torchvision.pth", dir.path()).unwrap();
    assert_eq!(json["from_format"], "pytorch");
    assert_eq!((vgg.arch, vgg.preprocessing), (Arch::Vgg16, Preprocessing::TorchRgb));
    assert_matches_reference(&vgg, "vgg16");
}

#[test]
fn imports_legacy_format_with_strided_view() {
    let dir = tempfile::tempdir().unwrap();
    let (_, vgg) = import("vgg19_r32_legacy.pth", dir.path()).unwrap();
    assert_eq!(vgg.arch, Arch::Vgg19);
    assert_matches_reference(&vgg, "vgg19");
}

#[test]
fn imports_nested_f16_checkpoint_with_module_prefix() {
    let dir = tempfile::tempdir().unwrap();
    let (_, vgg) = import("vgg16_r32_checkpoint_f16.pt", dir.path()).unwrap();
    assert_matches_reference(&vgg, "vgg16");
}

#[test]
fn imports_timm_safetensors() {
    let dir = tempfile::tempdir().unwrap();
    let (json, vgg) = import("vgg19_r32_timm.safetensors", dir.path()).unwrap();
    assert_eq!(json["from_format"], "timm-safetensors");
    assert_eq!((vgg.arch, vgg.preprocessing), (Arch::Vgg19, Preprocessing::TorchRgb));
    assert_matches_reference(&vgg, "vgg19");
}

#[test]
fn reimports_native_with_new_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let (_, first) = import("vgg19_r32_timm.safetensors", dir.path()).unwrap();
    let src = dir.path().join("vgg19_r32_timm.safetensors.safetensors");
    let dst = dir.path().join("again.safetensors");
    let opts = ImportOptions { preprocessing: Some(Preprocessing::CaffeBgr), widths: Widths::Reduced, ..Default::default() };
    import_with(&src, &dst, &opts).unwrap();
    let again = Vgg::load_with(&dst, Widths::Reduced).unwrap();
    assert_eq!(again.blocks, first.blocks);
    assert_eq!(again.preprocessing, Preprocessing::CaffeBgr);
}

#[test]
fn refuses_batch_norm_and_broken_checkpoints() {
    let dir = tempfile::tempdir().unwrap();
    let msg = input_msg(import("vgg16_bn_r32.pth", dir.path()));
    assert!(msg.contains("batch-norm"), "{msg}");

    // Truncated zip and legacy files.
    for name in ["vgg16_r32_torchvision.pth", "vgg19_r32_legacy.pth"] {
        let bytes = std::fs::read(fixture(name)).unwrap();
        let p = dir.path().join(format!("cut-{name}"));
        std::fs::write(&p, &bytes[..bytes.len() * 2 / 3]).unwrap();
        let dst = dir.path().join("cut.safetensors");
        let opts = ImportOptions { widths: Widths::Reduced, ..Default::default() };
        let msg = input_msg(import_with(&p, &dst, &opts));
        assert!(!msg.is_empty());
        assert!(!dst.exists());
    }

    // A legacy-format pickle that is not a checkpoint.
    let p = dir.path().join("plain.pkl");
    // pickle.dumps({'a': 1}, protocol=2)
    std::fs::write(&p, b"\x80\x02}q\x00X\x01\x00\x00\x00aq\x01K\x01s.").unwrap();
    let opts = ImportOptions { widths: Widths::Reduced, ..Default::default() };
    let msg = input_msg(import_with(&p, &dir.path().join("o.safetensors"), &opts));
    assert!(msg.contains("magic"), "{msg}");

    // The full-size check applies to imports by default.
    let msg = input_msg(surftex::weights::import(&fixture("vgg19_r32_timm.safetensors"), &dir.path().join("o.safetensors"), None));
    assert!(msg.contains("[64, 3, 3, 3]"), "{msg}");
}

/// A zip entry whose declared size is far beyond what the archive can hold is refused before
/// anything is allocated on it (fuzzing found a 50 kB file that asked for 2 GB and aborted).
#[test]
fn refuses_a_zip_entry_that_claims_more_than_the_archive_holds() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(fixture("vgg16_r32_torchvision.pth")).unwrap();
    // Patch the uncompressed size of the `…/data.pkl` entry in its local header (offset 22 of
    // `PK\x03\x04`) and in the central directory (offset 24 of `PK\x01\x02`).
    let huge = 0x7F00_0006u32.to_le_bytes();
    let mut patched = 0;
    for i in 0..bytes.len().saturating_sub(46) {
        let (sig, name_at, size_at) = match &bytes[i..i + 4] {
            b"PK\x03\x04" => (30, 26, 22),
            b"PK\x01\x02" => (46, 28, 24),
            _ => continue,
        };
        let name_len = u16::from_le_bytes([bytes[i + name_at], bytes[i + name_at + 1]]) as usize;
        if bytes.get(i + sig..i + sig + name_len).is_some_and(|n| n.ends_with(b"data.pkl")) {
            bytes[i + size_at..i + size_at + 4].copy_from_slice(&huge);
            patched += 1;
        }
    }
    assert_eq!(patched, 2, "local header and central directory entry of data.pkl");
    let p = dir.path().join("claims.pth");
    std::fs::write(&p, &bytes).unwrap();
    let dst = dir.path().join("claims.safetensors");
    let msg = input_msg(import_with(&p, &dst, &ImportOptions { widths: Widths::Reduced, ..Default::default() }));
    assert!(msg.contains("claims"), "{msg}");
    assert!(!dst.exists());
}
