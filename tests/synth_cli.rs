//! The `synth` binary as users run it: outputs, resume, identical texture whatever the thread
//! count, and bad inputs (exit 2, one line, nothing written). Small mesh and resolution; the
//! default weights (`make weights`) are needed, without them the tests say so and pass.

mod synth_util;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use synth_util::*;

/// The teapot's tables at 64², built once per test process.
fn tables() -> &'static PathBuf {
    static T: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &T.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let p = precompute_file(&teapot(), 64, dir.path());
        (dir, p)
    })
    .1
}

fn synth(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_synth")).args(args).output().unwrap()
}

fn json(o: &Output) -> Value {
    assert!(o.status.success(), "synth failed: {}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8(o.stdout.clone()).unwrap();
    assert_eq!(s.lines().count(), 1, "one JSON line: {s:?}");
    serde_json::from_str(s.trim()).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn outputs_resume_and_thread_count_independence() {
    let Some(w) = default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let style = asset("styles/pebbles.jpg");
    let base = |out: &Path, steps: &str, threads: &str| {
        vec![s(tables()).to_string(), s(&style).to_string(), "--weights".into(), s(&w).to_string(), "--steps".into(),
             steps.to_string(), "--threads".into(), threads.to_string(), "--out".into(), s(out).to_string(), "--quiet".into()]
    };
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let mut args = base(&a, "6", "1");
    args.push("--exr".into());
    let ja = json(&synth(&args.iter().map(String::as_str).collect::<Vec<_>>()));
    for k in ["texture", "glb", "final_loss", "steps", "seconds", "seconds_per_step"] {
        assert!(!ja[k].is_null(), "JSON lacks {k}: {ja}");
    }
    assert_eq!(ja["steps"], 6);
    for f in ["texture.png", "texture.exr", "loss.csv", "loss.png", "mesh.glb", "checkpoint.safetensors"] {
        assert!(a.join(f).is_file(), "{f} missing");
    }
    let png = image::open(a.join("texture.png")).unwrap();
    assert_eq!((png.width(), png.height()), (64, 64));
    // The seam measure: in synth's JSON, and the same from `inspect` of the output directory.
    let sr = ja["seam_ratio"].as_f64().expect("seam_ratio in the JSON line");
    let io = Command::new(env!("CARGO_BIN_EXE_inspect")).arg(&a).output().unwrap();
    assert!(io.status.success(), "inspect failed: {}", String::from_utf8_lossy(&io.stderr));
    let ji: Value = serde_json::from_slice(&io.stdout).unwrap();
    let ir = ji["seam_ratio"].as_f64().expect("inspect prints seam_ratio");
    assert!(sr > 0.0 && (sr - ir).abs() < 1e-3 * sr, "synth says {sr}, inspect {ir}");
    let csv = std::fs::read_to_string(a.join("loss.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows[0], "step,loss,scale");
    assert_eq!(rows.len(), 7);
    assert!(gltf::Gltf::from_slice(&std::fs::read(a.join("mesh.glb")).unwrap()).is_ok());

    // Two threads: the same bytes.
    let jb = json(&synth(&base(&b, "6", "2").iter().map(String::as_str).collect::<Vec<_>>()));
    assert_eq!(std::fs::read(a.join("texture.png")).unwrap(), std::fs::read(b.join("texture.png")).unwrap());
    assert_eq!(ja["final_loss"], jb["final_loss"]);

    // Resume: 3 steps, then continue to 6: the same texture as 6 straight steps.
    let c = tmp.path().join("c");
    json(&synth(&base(&c, "3", "2").iter().map(String::as_str).collect::<Vec<_>>()));
    let mut args = base(&c, "6", "2");
    args.push("--resume".into());
    let jc = json(&synth(&args.iter().map(String::as_str).collect::<Vec<_>>()));
    assert_eq!(jc["steps_run"], 3);
    assert_eq!(std::fs::read(a.join("texture.png")).unwrap(), std::fs::read(c.join("texture.png")).unwrap());
    assert_eq!(std::fs::read_to_string(c.join("loss.csv")).unwrap(), csv);

    // A checkpoint of another run (other seed) is refused.
    let mut args = base(&c, "8", "2");
    args.extend(["--resume".into(), "--seed".into(), "5".into()]);
    let o = synth(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Exit 2, exactly one stderr line naming `culprit`, and no output directory contents.
fn refused(args: Vec<String>, out: &Path, culprit: &str) {
    let o = synth(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err:?}");
    assert!(err.starts_with("synth: ") && err.contains(culprit), "{err:?} should name {culprit}");
    assert!(o.stdout.is_empty());
    let left: Vec<_> = std::fs::read_dir(out).map(|d| d.flatten().map(|e| e.file_name()).collect()).unwrap_or_default();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn bad_inputs_exit_2_and_write_nothing() {
    let Some(w) = default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let style = asset("styles/pebbles.jpg");
    let args = |t: &Path, st: &Path, wt: &Path| {
        vec![s(t).to_string(), s(st).to_string(), "--weights".into(), s(wt).to_string(), "--steps".into(), "2".into(),
             "--out".into(), s(&out).to_string(), "--quiet".into()]
    };

    // A precompute file of another format version.
    let mut bytes = std::fs::read(tables()).unwrap();
    bytes[8..12].copy_from_slice(&99u32.to_le_bytes());
    let old = tmp.path().join("old.stp");
    std::fs::write(&old, &bytes).unwrap();
    refused(args(&old, &style, &w), &out, "old.stp");

    // A style image that does not decode, and one too small for five poolings.
    let junk = tmp.path().join("junk.png");
    std::fs::write(&junk, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    refused(args(tables(), &junk, &w), &out, "junk.png");
    let small = tmp.path().join("small.png");
    image::RgbImage::new(20, 20).save(&small).unwrap();
    refused(args(tables(), &small, &w), &out, "small.png");

    // Weights of another architecture: a safetensors file with one unrelated tensor.
    let bad_w = tmp.path().join("resnet.safetensors");
    let data = vec![0u8; 16];
    let view = safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![4], &data).unwrap();
    std::fs::write(&bad_w, safetensors::serialize(vec![("conv1.weight", view)], None).unwrap()).unwrap();
    refused(args(tables(), &style, &bad_w), &out, "resnet.safetensors");

    // An unknown layer name.
    let mut a = args(tables(), &style, &w);
    a.extend(["--layers".into(), "block1_conv9".into()]);
    refused(a, &out, "block1_conv9");
}

#[test]
fn precision_bf16_is_refused_where_it_cannot_run_and_never_resumed_in_f32() {
    use surftex::engine::Precision;
    use surftex::synth::{check_precision, engine_choice::EngineChoice};
    // The decision, with the CPU feature injected: bf16 needs avx512_bf16 and the CPU engine.
    for e in [EngineChoice::Auto, EngineChoice::Cpu, EngineChoice::Gpu] {
        assert!(check_precision(Precision::F32, e, false).is_ok());
        let err = check_precision(Precision::Bf16, e, false).unwrap_err().to_string();
        assert!(err.contains("--precision"), "{err}");
        if e != EngineChoice::Gpu {
            assert!(err.contains("avx512_bf16"), "{err}");
            assert!(check_precision(Precision::Bf16, e, true).is_ok());
        }
    }
    assert!(check_precision(Precision::Bf16, EngineChoice::Gpu, true).unwrap_err().to_string().contains("--precision"));

    let Some(w) = default_weights() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let style = asset("styles/pebbles.jpg");
    let out = tmp.path().join("out");
    let args = |steps: &str, precision: &str, extra: &[&str]| {
        let mut v = vec![s(tables()).to_string(), s(&style).to_string(), "--weights".into(), s(&w).to_string(), "--steps".into(),
                         steps.to_string(), "--out".into(), s(&out).to_string(), "--quiet".into(), "--precision".into(), precision.into()];
        v.extend(extra.iter().map(|x| x.to_string()));
        v
    };
    // The binary, on any CPU: bf16 with the GPU engine, exit 2 before anything is written.
    refused(args("2", "bf16", &["--engine", "gpu"]), &out, "--precision");
    if !surftex::engine::bf16::available() {
        // This CPU: refused up front, naming the option and the feature.
        refused(args("2", "bf16", &[]), &out, "avx512_bf16");
        return;
    }
    let j = json(&synth(&args("3", "bf16", &["--engine", "cpu"]).iter().map(String::as_str).collect::<Vec<_>>()));
    assert_eq!(j["precision"], "bf16");
    assert!(j["final_loss"].as_f64().unwrap().is_finite());
    // Its checkpoint is another run's for f32: refused, not continued in another arithmetic.
    let o = synth(&args("5", "f32", &["--engine", "cpu", "--resume"]).iter().map(String::as_str).collect::<Vec<_>>());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("checkpoint is from another run"), "{err}");
    // And continued in bf16.
    let j = json(&synth(&args("5", "bf16", &["--engine", "cpu", "--resume"]).iter().map(String::as_str).collect::<Vec<_>>()));
    assert_eq!((j["steps"].as_u64(), j["steps_run"].as_u64()), (Some(5), Some(2)));
}
