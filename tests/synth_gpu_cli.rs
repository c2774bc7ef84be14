//! `synth --engine`: the GPU engine from the command line (on lavapipe in CI), resume with it,
//! `auto` never taking a CPU adapter, and `gpu` without an adapter (exit 2, one line).
//! Without any Vulkan adapter the GPU runs skip locally but FAIL under CI (CI=true).

mod synth_util;

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};
use surftex::engine::gpu::{AdapterPolicy, GpuContext};
use synth_util::*;

fn synth(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_synth"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn json(o: &Output) -> Value {
    assert!(o.status.success(), "synth failed: {}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8(o.stdout.clone()).unwrap();
    assert_eq!(s.lines().count(), 1, "one JSON line: {s:?}");
    serde_json::from_str(s.trim()).unwrap()
}

fn any_adapter() -> bool {
    let found = GpuContext::new(AdapterPolicy::Any).unwrap().is_some();
    if !found {
        assert!(std::env::var_os("CI").is_none(), "CI without a Vulkan adapter: run `make vulkan`");
        eprintln!("SKIPPED: no Vulkan adapter (run `make vulkan`)");
    }
    found
}

#[test]
fn engine_gpu_runs_resumes_and_auto_avoids_cpu_adapters() {
    let Some(w) = default_weights() else { return };
    if !any_adapter() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let tables = precompute_file(&teapot(), 32, tmp.path());
    let style = asset("styles/pebbles.jpg");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let args = |out: &Path, steps: &str, engine: &str, extra: &[&str]| {
        let mut v = vec![s(&tables), s(&style), "--weights".into(), s(&w), "--steps".into(), steps.into(), "--engine".into(),
                         engine.into(), "--style-scale".into(), "0.25".into(), "--checkpoint-every".into(), "2".into(),
                         "--out".into(), s(out), "--quiet".into()];
        v.extend(extra.iter().map(|x| x.to_string()));
        v
    };
    let run = |a: Vec<String>, env: &[(&str, &str)]| synth(&a.iter().map(String::as_str).collect::<Vec<_>>(), env);

    // Four steps straight, and two + a resume to four: the same texture, bit for bit (untied:
    // the whole step on the device, with its texel and moment syncs at checkpoints).
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let o = run(args(&a, "4", "gpu", &["--untied"]), &[]);
    let ja = json(&o);
    assert_eq!(ja["engine"], "gpu", "{ja}");
    let adapter = ja["adapter"].as_str().expect("adapter named").to_string();
    // Without --quiet, stderr names the engine and the adapter too.
    let loud: Vec<String> = args(&tmp.path().join("loud"), "1", "gpu", &[]).into_iter().filter(|a| a != "--quiet").collect();
    let o = run(loud, &[]);
    assert!(String::from_utf8_lossy(&o.stderr).contains(&format!("synth: engine gpu on {adapter}")), "stderr names the adapter");
    json(&run(args(&b, "2", "gpu", &["--untied"]), &[]));
    let jb = json(&run(args(&b, "4", "gpu", &["--untied", "--resume"]), &[]));
    assert_eq!(jb["steps_run"], 2);
    assert_eq!(std::fs::read(a.join("texture.png")).unwrap(), std::fs::read(b.join("texture.png")).unwrap());
    let csv = |d: &Path| std::fs::read_to_string(d.join("loss.csv")).unwrap();
    assert_eq!(csv(&a), csv(&b));
    // The same run on the CPU engine: the same losses within float tolerance (4 steps from the
    // seeded start need not lower the loss at lr 0.1; equality with the CPU engine is the check).
    let c = tmp.path().join("c");
    let jc = json(&run(args(&c, "4", "cpu", &["--untied"]), &[]));
    assert_eq!(jc["engine"], "cpu");
    let rel = |ja: &serde_json::Value, jc: &serde_json::Value, k: &str| (ja[k].as_f64().unwrap() - jc[k].as_f64().unwrap()).abs() / jc[k].as_f64().unwrap();
    assert!(rel(&ja, &jc, "initial_loss") < 1e-5 && rel(&ja, &jc, "final_loss") < 1e-3, "gpu {ja}\ncpu {jc}");
    // Tied (the default): the GPU run takes the host loop through synth::ties, as the CPU one.
    let (d, e) = (tmp.path().join("tied-gpu"), tmp.path().join("tied-cpu"));
    let jd = json(&run(args(&d, "4", "gpu", &[]), &[]));
    let je = json(&run(args(&e, "4", "cpu", &[]), &[]));
    assert!(rel(&jd, &je, "initial_loss") < 1e-5 && rel(&jd, &je, "final_loss") < 1e-3, "tied gpu {jd}\ncpu {je}");
    assert!(rel(&jd, &ja, "final_loss") > 1e-6, "the tie changes the run: tied {jd}\nuntied {ja}");

    // auto: the GPU engine only on a hardware adapter (lavapipe is a CPU adapter).
    let hardware = GpuContext::new(AdapterPolicy::HardwareOnly).unwrap().is_some();
    let jc = json(&run(args(&tmp.path().join("c"), "1", "auto", &[]), &[]));
    assert_eq!(jc["engine"], if hardware { "gpu" } else { "cpu" }, "{jc}");
    if !hardware {
        assert!(jc["adapter"].is_null());
    }

    // gpu with no usable adapter: exit 2, one line naming --engine, nothing written.
    let d = tmp.path().join("d");
    let o = run(args(&d, "1", "gpu", &[]), &[("WGPU_ADAPTER_NAME", "no such adapter, surely")]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{err}");
    // Mesa's loader may print its own warnings (XDG_RUNTIME_DIR); ours is the one synth line.
    let ours: Vec<&str> = err.lines().filter(|l| l.starts_with("synth")).collect();
    assert_eq!(ours.len(), 1, "{err}");
    assert!(ours[0].starts_with("synth: --engine: "), "{err}");
    assert!(!d.join("texture.png").exists());
}

/// The out-of-memory refusal: the plan's estimate is checked against the device memory budget
/// (the adapter's device-local heap, or `--gpu-memory` lower) before anything is allocated or
/// written. Just under the estimate: exit 2, one line naming the need and the budget, nothing
/// in the output directory; just over it (the number the refusal quoted): the run goes.
#[test]
fn engine_gpu_refuses_a_texture_over_its_memory_budget() {
    let Some(w) = default_weights() else { return };
    if !any_adapter() {
        return;
    }
    let ctx = GpuContext::new(AdapterPolicy::Any).unwrap().unwrap();
    if ctx.info.backend == wgpu::Backend::Vulkan {
        let b = ctx.memory_budget.expect("Vulkan reports its memory heaps");
        assert_eq!(b.source, surftex::engine::gpu::memory::BudgetSource::Adapter);
        assert!(b.bytes >= 64 << 20, "{b}");
    }
    drop(ctx);
    let tmp = tempfile::tempdir().unwrap();
    let tables = precompute_file(&teapot(), 32, tmp.path());
    let style = asset("styles/pebbles.jpg");
    let run = |out: &Path, mb: &str| {
        synth(
            &[tables.to_str().unwrap(), style.to_str().unwrap(), "--weights", w.to_str().unwrap(), "--steps", "1", "--engine", "gpu",
              "--style-scale", "0.25", "--layers", "block1_conv1,block2_conv1", "--untied", "--quiet", "--gpu-memory", mb, "--out", out.to_str().unwrap()],
            &[],
        )
    };
    let d = tmp.path().join("refused");
    // Half a MiB: well under what any layout of the teapot at 32² needs (about 1 MiB).
    let o = run(&d, "0.5");
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{err}");
    let ours: Vec<&str> = err.lines().filter(|l| l.starts_with("synth")).collect();
    assert_eq!(ours.len(), 1, "{err}");
    let line = ours[0];
    eprintln!("refusal: {line}");
    assert!(line.starts_with("synth: --engine: texture too large for adapter "), "{line}");
    assert!(line.contains("the budget is 0.5 MiB (the limit given, --gpu-memory)"), "{line}");
    let need: f64 = line.split("needs about ").nth(1).and_then(|r| r.split(' ').next()).and_then(|n| n.parse().ok()).expect(line);
    assert!(need > 0.5 && line.contains(&format!("needs about {need:.1} MiB of device memory")), "{line}");
    assert!(!d.exists() || std::fs::read_dir(&d).unwrap().next().is_none(), "nothing written under {}", d.display());
    // Just under the need (rounded to 0.1 MiB in the message): refused; just over it: runs.
    let o = run(&tmp.path().join("under"), &format!("{}", need - 0.1));
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let j = json(&run(&tmp.path().join("fits"), &format!("{}", need + 0.1)));
    assert_eq!(j["engine"], "gpu", "{j}");
}
