//! Weights and checkpoints (issue 14): the tensor data's BLAKE3 in the native metadata, checked
//! on load (a flipped bit is refused; files without it load and `inspect` says unverified);
//! safetensors is told from pickle by its header length, not its first byte; checkpoints are
//! byte-identical between identical runs; absurd weights and non-UTF-8 outputs exit 2.

mod synth_util;
mod weights_common;

use std::path::Path;
use std::process::Command;
use surftex::weights::{self, native, Vgg, Widths};

fn small_vgg() -> Vgg {
    // VGG16 with every width divided by 32 (as the importer fixtures), deterministic values.
    let mut k = 0u32;
    weights_common::vgg_of(surftex::weights::Arch::Vgg16, 32, surftex::weights::Preprocessing::CaffeBgr, || {
        k += 1;
        ((k * 2654435761) % 1000) as f32 / 1000.0 - 0.5
    })
}

fn header_len(b: &[u8]) -> usize {
    u64::from_le_bytes(b[..8].try_into().unwrap()) as usize
}

#[test]
fn flipped_bits_in_the_tensor_data_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("w.safetensors");
    native::write(&path, &small_vgg()).unwrap();
    assert!(native::has_data_hash(&path).unwrap());
    let good = std::fs::read(&path).unwrap();
    let data = 8 + header_len(&good);
    let bad = tmp.path().join("flipped.safetensors");
    for k in 0..8 {
        let mut b = good.clone();
        let at = data + (good.len() - data) * k / 8 + 3;
        b[at] ^= 1 << k;
        std::fs::write(&bad, &b).unwrap();
        let e = native::read(&bad, Widths::Reduced).err().unwrap_or_else(|| panic!("flip {k} at {at} accepted"));
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("flipped.safetensors") && e.to_string().contains("tensors_blake3"), "{e}");
    }
    // Without the key (an older file): read, and inspect says it is unverified.
    let text = String::from_utf8(good[8..data].to_vec()).unwrap();
    let start = text.find(",\"tensors_blake3\"").unwrap();
    let end = start + text[start + 1..].find('"').unwrap() + 1; // key's opening quote
    let value_end = end + text[end..].match_indices('"').nth(3).unwrap().0 + 1;
    let stripped = format!("{}{}", &text[..start], &text[value_end..]);
    let padded = format!("{stripped:<width$}", width = text.len());
    let mut old = good.clone();
    old[8..data].copy_from_slice(padded.as_bytes());
    let oldp = tmp.path().join("old.safetensors");
    std::fs::write(&oldp, &old).unwrap();
    assert!(!native::has_data_hash(&oldp).unwrap());
    native::read(&oldp, Widths::Reduced).unwrap();
    let d = weights::describe(&oldp).unwrap();
    assert!(d["integrity"].as_str().unwrap().starts_with("unverified"), "{d}");
}

#[test]
fn a_header_length_starting_with_0x80_is_still_safetensors() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("w.safetensors");
    native::write(&path, &small_vgg()).unwrap();
    let b = std::fs::read(&path).unwrap();
    let n = header_len(&b);
    // Re-pad the header (spaces are allowed) to a length whose low byte is 0x80, the pickle
    // PROTO opcode the old sniffer took it for.
    let m = (n / 256 + 1) * 256 + 0x80;
    let mut out = (m as u64).to_le_bytes().to_vec();
    out.extend_from_slice(&b[8..8 + n]);
    out.resize(8 + m, b' ');
    out.extend_from_slice(&b[8 + n..]);
    assert_eq!(out[0], 0x80);
    let odd = tmp.path().join("odd.safetensors");
    std::fs::write(&odd, &out).unwrap();
    let dst = tmp.path().join("copy.safetensors");
    let opts = weights::ImportOptions { widths: Widths::Reduced, ..Default::default() };
    weights::import_with(&odd, &dst, &opts).unwrap();
    assert_eq!(native::read(&dst, Widths::Reduced).unwrap().blocks, small_vgg().blocks);
}

#[test]
fn checkpoints_are_byte_identical_between_identical_runs() {
    use surftex::synth::{adam::Adam, checkpoint::Checkpoint};
    let make = || Checkpoint { step: 2, texels: vec![0.5; 30], adam: Adam::new(30), losses: vec![1.0, 2.0], loss_parts: vec![[0.75, 0.25], [1.5, 0.5]], fingerprint: "f".repeat(64), scale: 1, lbfgs: None };
    let first = make().to_bytes().unwrap();
    // Every call builds a new HashMap with its own random order: all must give the same bytes.
    for _ in 0..32 {
        assert_eq!(make().to_bytes().unwrap(), first);
    }
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("c.safetensors");
    std::fs::write(&p, &first).unwrap();
    let back = Checkpoint::read(&p).unwrap();
    assert_eq!((back.step, back.texels, back.losses), (2, vec![0.5; 30], vec![1.0, 2.0]));
}

#[test]
fn absurd_weights_and_non_utf8_outputs_exit_2_leaving_nothing() {
    let Some(w) = synth_util::default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let tables = synth_util::precompute_file(&surftex::precompute::shapes::cube(2), 64, tmp.path());
    let style = synth_util::asset("styles/pebbles.jpg");
    let run = |weights: &Path, out: &std::ffi::OsStr| {
        Command::new(env!("CARGO_BIN_EXE_synth"))
            .arg(&tables)
            .arg(&style)
            .arg("--weights")
            .arg(weights)
            .args(["--steps", "2", "--quiet", "--out"])
            .arg(out)
            .output()
            .unwrap()
    };
    // Every weight times 1e36: finite in the file, the loss overflows at step 0.
    let mut vgg = Vgg::load(&w).unwrap();
    for b in &mut vgg.blocks {
        for l in b {
            l.weight.iter_mut().for_each(|x| *x *= 1e36);
        }
    }
    let huge = tmp.path().join("huge.safetensors");
    native::write(&huge, &vgg).unwrap();
    let out = tmp.path().join("out");
    let o = run(&huge, out.as_os_str());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    // Our own lines only: probing the GPU (synth's default `auto`) may load Vulkan drivers that
    // print theirs (Mesa without XDG_RUNTIME_DIR).
    assert!(err.contains("huge.safetensors") && err.lines().filter(|l| l.starts_with("synth:")).count() == 1, "{err}");
    assert!(!out.exists(), "output directory left behind");

    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let bad = tmp.path().join(std::ffi::OsStr::from_bytes(b"out-\xff"));
        let o = run(&w, bad.as_os_str());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("UTF-8"), "{err}");
        assert!(!bad.exists());
    }
}
