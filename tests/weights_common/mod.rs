//! Shared by the weights tests: the committed fixtures and their reference weights.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use surftex::weights::{Arch, ConvLayer, Preprocessing, Vgg, BLOCK_WIDTHS};
use surftex::Error;

pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/weights").join(name)
}

/// The message of an input error (panics on success or another error).
pub fn input_msg<T>(r: surftex::Result<T>) -> String {
    match r {
        Err(Error::Input { message, .. }) => message,
        Err(e) => panic!("expected an input error, got {e}"),
        Ok(_) => panic!("expected an input error, got success"),
    }
}

/// Every layer of `vgg` equals `reference.safetensors`' `<arch>.<layer>.weight/bias` exactly.
pub fn assert_matches_reference(vgg: &Vgg, arch: &str) {
    let bytes = std::fs::read(fixture("reference.safetensors")).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let get = |n: &str| -> (Vec<usize>, Vec<f32>) {
        let t = st.tensor(n).unwrap_or_else(|_| panic!("reference has {n}"));
        (t.shape().to_vec(), t.data().chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect())
    };
    let mut count = 0;
    for l in vgg.layers() {
        let (ws, w) = get(&format!("{arch}.{}.weight", l.name));
        let (_, b) = get(&format!("{arch}.{}.bias", l.name));
        assert_eq!(ws, [l.out_channels, l.in_channels, 3, 3], "{}", l.name);
        assert!(w == l.weight, "{}: weights differ from the reference", l.name);
        assert!(b == l.bias, "{}: biases differ from the reference", l.name);
        count += 1;
    }
    let expected = st.names().iter().filter(|n| n.starts_with(&format!("{arch}.")) && n.ends_with(".weight")).count();
    assert_eq!(count, expected);
}

/// A VGG of `arch` with every width divided by `div` (1 = the real shapes), its values drawn from
/// `value` (per layer: the weights, then the biases), source and licence "test".
pub fn vgg_of(arch: Arch, div: usize, preprocessing: Preprocessing, mut value: impl FnMut() -> f32) -> Vgg {
    let mut cin = 3;
    let blocks = arch
        .block_sizes()
        .iter()
        .enumerate()
        .map(|(b, &n)| {
            (0..n)
                .map(|c| {
                    let cout = BLOCK_WIDTHS[b] / div;
                    let weight = (0..cout * cin * 9).map(|_| value()).collect();
                    let bias = (0..cout).map(|_| value()).collect();
                    let l = ConvLayer { name: format!("block{}_conv{}", b + 1, c + 1), in_channels: cin, out_channels: cout, weight, bias };
                    cin = cout;
                    l
                })
                .collect()
        })
        .collect();
    Vgg { arch, preprocessing, blocks, source: "test".into(), license: "test".into() }
}
