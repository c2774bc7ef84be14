//! `inspect` on weights, as a user runs it: one JSON line on success; exit status 2 and one
//! line naming the file on bad input, with nothing written.

mod weights_common;

use std::process::Command;
use surftex::weights::{import_with, ImportOptions, Widths};
use weights_common::fixture;

fn inspect(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_inspect")).args(args).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

#[test]
fn describes_weights_in_one_json_line() {
    let dir = tempfile::tempdir().unwrap();
    let native = dir.path().join("w.safetensors");
    let opts = ImportOptions { widths: Widths::Reduced, ..Default::default() };
    import_with(&fixture("vgg16_r32_torchvision.pth"), &native, &opts).unwrap();
    let (code, out, _) = inspect(&[native.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert_eq!(out.lines().count(), 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["architecture"], "vgg16");
    assert_eq!(v["preprocessing"], "torch-rgb");
    assert_eq!(v["widths"], "reduced (test fixture)");
    assert_eq!(v["blocks"], serde_json::json!([2, 2, 3, 3, 3]));
    assert_eq!(v["layers"][2]["weight"], serde_json::json!([4, 2, 3, 3]));
    assert_eq!(v["blake3"], blake3::hash(&std::fs::read(&native).unwrap()).to_hex().as_str());
}

#[test]
fn bad_input_is_status_2_and_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let dst = dir.path().join("out.safetensors");
    let golden = "../shared/fixtures/vgg16_2d_golden.safetensors";
    let cases: Vec<(Vec<String>, &str)> = vec![
        // A reduced stack is not VGG16 outside tests.
        (vec![fixture("vgg16_r32.onnx").display().to_string(), "--import-to".into(), dst.display().to_string()], "[64, 3, 3, 3]"),
        // A batch-norm VGG.
        (vec![fixture("vgg16_bn_r32.pth").display().to_string(), "--import-to".into(), dst.display().to_string()], "batch-norm"),
        // A safetensors file that is not surftex weights.
        (vec![golden.into()], "--import-to"),
        // Not a weights file at all.
        (vec![fixture("gen_fixtures.py").display().to_string(), "--import-to".into(), dst.display().to_string()], "cannot import"),
    ];
    for (args, needle) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, out, err) = inspect(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty());
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with("inspect: ") && err.contains(needle), "{args:?}: {err}");
        assert!(!dst.exists());
    }
    let (code, _, err) = inspect(&[fixture("vgg16_r32.onnx").to_str().unwrap(), "--import-to", dst.to_str().unwrap(), "--preprocessing", "bgr"]);
    assert_eq!(code, 2, "{err}");
}
