//! The native weights format: round trip, determinism, and refusal of anything that is not a
//! VGG16/19 conv stack of the expected shapes.

mod weights_common;

use rand::{Rng, SeedableRng};
use weights_common::input_msg;
use std::collections::HashMap;
use std::path::Path;
use surftex::weights::{self, native, Arch, Preprocessing, Vgg, Widths};

/// A VGG with random weights and every width divided by `div` (1 = the real shapes).
fn random_vgg(arch: Arch, div: usize, seed: u64) -> Vgg {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let vgg = weights_common::vgg_of(arch, div, Preprocessing::TorchRgb, || rng.random_range(-1.0..1.0));
    Vgg { source: "test \"quoted\" ü".into(), license: "none".into(), ..vgg }
}

#[test]
fn round_trip_reduced_and_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    for arch in [Arch::Vgg16, Arch::Vgg19] {
        let vgg = random_vgg(arch, 16, 7);
        let p = dir.path().join(format!("{}.safetensors", arch.name()));
        native::write(&p, &vgg).unwrap();
        let back = Vgg::load_with(&p, Widths::Reduced).unwrap();
        assert_eq!(back, vgg);
        // Same model, same bytes (the hash pinned for `make weights` relies on it).
        let p2 = dir.path().join("again.safetensors");
        native::write(&p2, &vgg).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), std::fs::read(&p2).unwrap());
        // The file is ordinary safetensors for other tools.
        let bytes = std::fs::read(&p).unwrap();
        let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
        assert_eq!(st.len(), 2 * arch.conv_count());
        assert_eq!(st.tensor("block1_conv1.weight").unwrap().shape(), &[4, 3, 3, 3]);
        // Reduced widths are refused by the engine's loader.
        let msg = input_msg(Vgg::load(&p));
        assert!(msg.contains("block1_conv1") && msg.contains("[64, 3, 3, 3]"), "{msg}");
        // No temporary files left behind.
        assert!(std::fs::read_dir(dir.path()).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().starts_with(".tmp")));
    }
}

#[test]
fn round_trip_standard_vgg16() {
    let dir = tempfile::tempdir().unwrap();
    let vgg = random_vgg(Arch::Vgg16, 1, 3);
    let p = dir.path().join("w.safetensors");
    native::write(&p, &vgg).unwrap();
    let back = Vgg::load(&p).unwrap();
    assert_eq!(back.blocks.iter().map(|b| b.len()).collect::<Vec<_>>(), [2, 2, 3, 3, 3]);
    assert_eq!(back, vgg);
    assert_eq!(back.parameter_count(), 14_714_688);
    let d = weights::describe(&p).unwrap();
    assert_eq!(d["architecture"], "vgg16");
    assert_eq!(d["preprocessing"], "torch-rgb");
    assert_eq!(d["widths"], "standard");
    assert_eq!(d["layers"].as_array().unwrap().len(), 13);
    assert_eq!(d["layers"][12]["name"], "block5_conv3");
    assert_eq!(d["layers"][12]["weight"], serde_json::json!([512, 512, 3, 3]));
    assert_eq!(d["blake3"], blake3::hash(&std::fs::read(&p).unwrap()).to_hex().as_str());
}

/// Tensors of a reduced VGG16 as (name, shape, f32 values), to be edited into bad files.
fn tensors(vgg: &Vgg) -> Vec<(String, Vec<usize>, Vec<f32>)> {
    vgg.layers()
        .flat_map(|l| {
            [
                (format!("{}.weight", l.name), vec![l.out_channels, l.in_channels, 3, 3], l.weight.clone()),
                (format!("{}.bias", l.name), vec![l.out_channels], l.bias.clone()),
            ]
        })
        .collect()
}

fn write_raw(p: &Path, ts: &[(String, Vec<usize>, Vec<f32>)], meta: &[(&str, &str)], dtype: safetensors::Dtype) {
    let views: Vec<(String, safetensors::tensor::TensorView)> = ts
        .iter()
        .map(|(n, s, v)| {
            let bytes: &[u8] = bytemuck::cast_slice(v);
            let (dt, bytes) = match dtype {
                safetensors::Dtype::F32 => (dtype, bytes),
                _ => (dtype, &bytes[..bytes.len() / 2]),
            };
            (n.clone(), safetensors::tensor::TensorView::new(dt, s.clone(), bytes).unwrap())
        })
        .collect();
    let meta: HashMap<String, String> = meta.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    std::fs::write(p, safetensors::serialize(views, Some(meta)).unwrap()).unwrap();
}

const META: [(&str, &str); 4] =
    [("format", "surftex-vgg"), ("format_version", "1"), ("architecture", "vgg16"), ("preprocessing", "caffe-bgr")];

#[test]
fn refuses_what_is_not_a_vgg_conv_stack() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.safetensors");
    let good = tensors(&random_vgg(Arch::Vgg16, 16, 1));
    let load = |p: &Path| input_msg(Vgg::load_with(p, Widths::Reduced));

    // The unedited tensors load: the refusals below are due to each edit alone.
    write_raw(&p, &good, &META, safetensors::Dtype::F32);
    let ok = Vgg::load_with(&p, Widths::Reduced).unwrap();
    assert_eq!((ok.arch, ok.preprocessing), (Arch::Vgg16, Preprocessing::CaffeBgr));

    // A missing layer: block3 has 2 convs.
    let ts: Vec<_> = good.iter().filter(|t| !t.0.starts_with("block3_conv3")).cloned().collect();
    write_raw(&p, &ts, &META, safetensors::Dtype::F32);
    assert!(load(&p).contains("[2, 2, 2, 3, 3]"));

    // A gap in the numbering.
    let ts: Vec<_> = good
        .iter()
        .map(|t| (t.0.replace("block3_conv3", "block3_conv4"), t.1.clone(), t.2.clone()))
        .collect();
    write_raw(&p, &ts, &META, safetensors::Dtype::F32);
    assert!(load(&p).contains("conv4"));

    // A classifier tensor.
    let mut ts = good.clone();
    ts.push(("classifier.0.weight".into(), vec![2, 2], vec![0.0; 4]));
    write_raw(&p, &ts, &META, safetensors::Dtype::F32);
    assert!(load(&p).contains("classifier.0.weight"));

    // A transposed-to-HWIO kernel shape.
    let mut ts = good.clone();
    ts[4].1 = vec![3, 3, 4, 8];
    write_raw(&p, &ts, &META, safetensors::Dtype::F32);
    assert!(load(&p).contains("block2_conv1"));

    // A wrong bias length.
    let mut ts = good.clone();
    ts[1] = (ts[1].0.clone(), vec![3], vec![0.0; 3]);
    write_raw(&p, &ts, &META, safetensors::Dtype::F32);
    assert!(load(&p).contains("biases"));

    // A NaN.
    let mut ts = good.clone();
    ts[4].2[5] = f32::NAN;
    write_raw(&p, &ts, &META, safetensors::Dtype::F32);
    assert!(load(&p).contains("non-finite"));

    // Not F32.
    write_raw(&p, &good, &META, safetensors::Dtype::F16);
    assert!(load(&p).contains("F16"));

    // Metadata: missing format, wrong architecture, unknown preprocessing.
    write_raw(&p, &good, &META[1..], safetensors::Dtype::F32);
    assert!(load(&p).contains("--import-to"));
    let m = [META[0], META[1], ("architecture", "vgg19"), META[3]];
    write_raw(&p, &good, &m, safetensors::Dtype::F32);
    assert!(load(&p).contains("metadata says vgg19"));
    let m = [META[0], META[1], META[2], ("preprocessing", "bgr")];
    write_raw(&p, &good, &m, safetensors::Dtype::F32);
    assert!(load(&p).contains("preprocessing"));

    // Not safetensors at all, truncated, missing.
    std::fs::write(&p, b"hello world, this is not a weights file").unwrap();
    assert!(load(&p).contains("safetensors"));
    write_raw(&p, &good, &META, safetensors::Dtype::F32);
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() - 100]).unwrap();
    assert!(load(&p).contains("safetensors"));
    assert!(load(&dir.path().join("absent.safetensors")).contains("cannot open"));
}
