//! ONNX importer on fixtures written by the `onnx` package (tests/fixtures/weights/gen_fixtures.py):
//! a PyTorch-style export (raw_data initializers, MaxPool), a tf2onnx-style one (NHWC input
//! transpose, Constant+Identity weights in float_data, SAME_UPPER, AveragePool, a 1×1 conv
//! classifier to ignore) and a float16 one. Each must import to exactly the reference weights.

mod weights_common;

use prost::Message;
use std::path::{Path, PathBuf};
use surftex::weights::onnx::ModelProto;
use surftex::weights::{import_with, Arch, ImportOptions, Preprocessing, Vgg, Widths};
use weights_common::{assert_matches_reference, fixture, input_msg};

fn import(src: &Path, dir: &Path, opts: ImportOptions) -> surftex::Result<(serde_json::Value, Vgg)> {
    let dst = dir.join("out.safetensors");
    let json = import_with(src, &dst, &ImportOptions { widths: Widths::Reduced, ..opts })?;
    Ok((json, Vgg::load_with(&dst, Widths::Reduced)?))
}

#[test]
fn imports_torch_style_vgg16() {
    let dir = tempfile::tempdir().unwrap();
    let (json, vgg) = import(&fixture("vgg16_r32.onnx"), dir.path(), ImportOptions::default()).unwrap();
    assert_eq!(json["from_format"], "onnx");
    assert_eq!(vgg.arch, Arch::Vgg16);
    assert_eq!(vgg.preprocessing, Preprocessing::TorchRgb);
    assert_matches_reference(&vgg, "vgg16");
}

#[test]
fn imports_tf2onnx_style_vgg19() {
    let dir = tempfile::tempdir().unwrap();
    let (_, vgg) = import(&fixture("vgg19_r32_tf2onnx.onnx"), dir.path(), ImportOptions::default()).unwrap();
    assert_eq!(vgg.arch, Arch::Vgg19);
    assert_eq!(vgg.preprocessing, Preprocessing::CaffeBgr, "tf2onnx exports are Keras weights");
    assert_matches_reference(&vgg, "vgg19");
    // --preprocessing, --source, --license override.
    let opts = ImportOptions {
        preprocessing: Some(Preprocessing::TorchRgb),
        source: Some("here".into()),
        license: Some("CC BY 4.0".into()),
        arch: Some(Arch::Vgg19),
        ..Default::default()
    };
    let (_, vgg) = import(&fixture("vgg19_r32_tf2onnx.onnx"), dir.path(), opts).unwrap();
    assert_eq!((vgg.preprocessing, vgg.source.as_str(), vgg.license.as_str()), (Preprocessing::TorchRgb, "here", "CC BY 4.0"));
}

#[test]
fn imports_float16_vgg16() {
    let dir = tempfile::tempdir().unwrap();
    let (_, vgg) = import(&fixture("vgg16_r32_f16.onnx"), dir.path(), ImportOptions::default()).unwrap();
    assert_matches_reference(&vgg, "vgg16");
}

#[test]
fn imports_external_data() {
    let dir = tempfile::tempdir().unwrap();
    let (_, vgg) = import(&fixture("vgg16_r32_external.onnx"), dir.path(), ImportOptions::default()).unwrap();
    assert_matches_reference(&vgg, "vgg16");
    // A location outside the model's directory is refused, not followed.
    let p = dir.path().join("escape.onnx");
    let mut m = ModelProto::decode(std::fs::read(fixture("vgg16_r32_external.onnx")).unwrap().as_slice()).unwrap();
    for t in &mut m.graph.as_mut().unwrap().initializer {
        for e in &mut t.external_data {
            if e.key == "location" {
                e.value = "../fixtures/weights/vgg16_r32_external.onnx.data".into();
            }
        }
    }
    std::fs::write(&p, m.encode_to_vec()).unwrap();
    let msg = input_msg(import(&p, dir.path(), ImportOptions::default()));
    assert!(msg.contains("outside the model's directory"), "{msg}");
}

#[test]
fn refuses_wrong_arch_and_reduced_widths_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let dst = dir.path().join("out.safetensors");
    let opts = ImportOptions { arch: Some(Arch::Vgg19), widths: Widths::Reduced, ..Default::default() };
    let msg = input_msg(import_with(&fixture("vgg16_r32.onnx"), &dst, &opts));
    assert!(msg.contains("--arch vgg19"), "{msg}");
    let msg = input_msg(surftex::weights::import(&fixture("vgg16_r32.onnx"), &dst, None));
    assert!(msg.contains("[64, 3, 3, 3]"), "{msg}");
    assert!(!dst.exists(), "a refused import leaves no output");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nor temporary files");
}

/// Decode a fixture with our own message subset, edit it, write it back.
fn edited(dir: &Path, name: &str, edit: impl FnOnce(&mut ModelProto)) -> PathBuf {
    let mut m = ModelProto::decode(std::fs::read(fixture(name)).unwrap().as_slice()).unwrap();
    edit(&mut m);
    let p = dir.join(format!("edited-{name}"));
    std::fs::write(&p, m.encode_to_vec()).unwrap();
    p
}

#[test]
fn refuses_graphs_that_are_not_vgg_conv_stacks() {
    let dir = tempfile::tempdir().unwrap();
    let try_import = |p: &Path| input_msg(import(p, dir.path(), ImportOptions::default()));

    // Our re-encoding of an unedited fixture still imports (so each refusal is the edit's).
    let p = edited(dir.path(), "vgg16_r32.onnx", |_| {});
    import(&p, dir.path(), ImportOptions::default()).unwrap();

    let convs = |m: &mut ModelProto| -> Vec<usize> {
        let g = m.graph.as_ref().unwrap();
        (0..g.node.len()).filter(|&i| g.node[i].op_type == "Conv").collect()
    };
    // A missing conv: block 3 has two.
    let p = edited(dir.path(), "vgg16_r32.onnx", |m| {
        let i = convs(m)[6];
        m.graph.as_mut().unwrap().node.remove(i);
    });
    assert!(try_import(&p).contains("[2, 2, 2, 3, 3]"));
    // A missing pool merges blocks 1 and 2.
    let p = edited(dir.path(), "vgg16_r32.onnx", |m| {
        let g = m.graph.as_mut().unwrap();
        let i = g.node.iter().position(|n| n.op_type == "MaxPool").unwrap();
        g.node.remove(i);
    });
    assert!(try_import(&p).contains("[4, 3, 3, 3"));
    // Stride 2, no padding, grouped.
    for (attr, msg) in [("strides", "strides"), ("pads", "padding"), ("group", "group")] {
        let p = edited(dir.path(), "vgg16_r32.onnx", |m| {
            let i = convs(m)[3];
            let n = &mut m.graph.as_mut().unwrap().node[i];
            let a = n.attribute.iter_mut().find(|a| a.name == attr).unwrap();
            match attr {
                "strides" => a.ints = vec![2, 2],
                "pads" => a.ints = vec![0, 0, 0, 0],
                _ => a.i = 2,
            }
        });
        let got = try_import(&p);
        assert!(got.contains(msg) && got.contains("/features/4/Conv"), "{got}");
    }
    // A transposed (HWIO) weight.
    let p = edited(dir.path(), "vgg16_r32.onnx", |m| {
        let g = m.graph.as_mut().unwrap();
        let t = g.initializer.iter_mut().find(|t| t.name == "block2_conv1/kernel").unwrap();
        t.dims = vec![3, 3, 2, 4];
        let i = g.node.iter().position(|n| n.op_type == "Conv" && n.input[1] == "block2_conv1/kernel").unwrap();
        g.node[i].attribute.retain(|a| a.name != "kernel_shape");
    });
    assert!(try_import(&p).contains("block2_conv1"));
    // Truncated data.
    let p = edited(dir.path(), "vgg16_r32.onnx", |m| {
        let g = m.graph.as_mut().unwrap();
        let t = g.initializer.iter_mut().find(|t| t.name == "block1_conv2/kernel").unwrap();
        t.raw_data.truncate(8);
    });
    assert!(try_import(&p).contains("block1_conv2/kernel"));
    // A weight that is a graph input, not an initializer.
    let p = edited(dir.path(), "vgg16_r32.onnx", |m| {
        let g = m.graph.as_mut().unwrap();
        g.initializer.retain(|t| t.name != "block5_conv3/bias");
    });
    assert!(try_import(&p).contains("block5_conv3/bias"));
    // A batch norm inside the stack.
    let p = edited(dir.path(), "vgg16_r32.onnx", |m| {
        let g = m.graph.as_mut().unwrap();
        let i = g.node.iter().position(|n| n.op_type == "Relu").unwrap();
        g.node[i].op_type = "BatchNormalization".into();
    });
    assert!(try_import(&p).contains("BatchNormalization"));
    // Not protobuf at all.
    let p = dir.path().join("junk.onnx");
    std::fs::write(&p, b"\x08\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff").unwrap();
    assert!(try_import(&p).contains("not an ONNX model"));
}
