#!/usr/bin/env bash
# `make bench-gpu`: the GPU engine's figures, each beside its baselines, measured in one run.
#   speed:  s/step of the bunny at each of GPU_SIZES (default 256 1024) with `synth --engine gpu`
#           (GPU_STEPS steps), `synth --engine cpu` (GPU_CPU_STEPS steps, all cores) and PyTorch's
#           dense 2D Gatys step (benches/synth_torch_baseline.py, the bench-synth script) on an
#           image with the same pixel count, on cuda where torch sees a GPU (else its CPU).
#   memory: the device memory the GPU engine held (wgpu's allocator report) beside torch's peak.
#   check:  the loss at step 0 of the GPU and CPU engines (same texels, same targets).
# Every row names the adapter (and torch's device) it was measured on.
# Usage: gpu.sh BIN_DIR PYTHON WEIGHTS CACHE   (env: GPU_SIZES, GPU_STEPS, GPU_CPU_STEPS, THREADS)
set -euo pipefail
bin=$1 py=$2 weights=$3 cache=$4
sizes=${GPU_SIZES:-256 1024}
steps=${GPU_STEPS:-20}
cpu_steps=${GPU_CPU_STEPS:-2}
threads=${THREADS:-$(nproc)}
assets=../shared/assets
mesh=${GPU_MESH:-$assets/meshes/stanford-bunny.obj}
style=${GPU_STYLE:-$assets/styles/pebbles.jpg}
field() { python3 -c 'import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])' "$1" "$2"; }

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
device=$("$py" -c 'import torch; print("cuda" if torch.cuda.is_available() else "cpu")')
rows=()
for res in $sizes; do
  echo "bench-gpu: unwrap + precompute of $(basename "$mesh") at ${res}² (cached)" >&2
  u=$("$bin/unwrap" "$mesh" --resolution "$res" --cache-dir "$cache")
  p=$("$bin/precompute" "$(field "$u" obj)" --resolution "$res" --levels 6 --cache-dir "$cache")
  tables=$(field "$p" path)
  common=("$tables" "$style" --weights "$weights" --checkpoint-every 0 --quiet --milestones "")
  echo "bench-gpu: ${res}²: GPU engine, $steps steps" >&2
  g=$("$bin/synth" "${common[@]}" --engine gpu --steps "$steps" --out "$out/gpu$res")
  echo "bench-gpu: ${res}²: CPU engine, $cpu_steps steps ($threads threads)" >&2
  c=$("$bin/synth" "${common[@]}" --engine cpu --steps "$cpu_steps" --threads "$threads" --out "$out/cpu$res")
  texels=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["groups"][0])' "$p")
  echo "bench-gpu: ${res}²: PyTorch dense 2D on $device, $texels pixels" >&2
  t=$("$py" benches/synth_torch_baseline.py --weights "$weights" --pixels "$texels" --threads "$threads" --steps 5 --device "$device")
  l0g=$(sed -n 2p "$out/gpu$res/loss.csv" | cut -d, -f2)
  l0c=$(sed -n 2p "$out/cpu$res/loss.csv" | cut -d, -f2)
  rows+=("$(python3 -c 'import json,sys; print(json.dumps({"res":int(sys.argv[1]),"texels":int(sys.argv[2]),"gpu":json.loads(sys.argv[3]),"cpu":json.loads(sys.argv[4]),"torch":json.loads(sys.argv[5]),"l0g":float(sys.argv[6]),"l0c":float(sys.argv[7])}))' \
    "$res" "$texels" "$g" "$c" "$t" "$l0g" "$l0c")")
done

python3 - "$threads" "${rows[@]}" <<'PY'
import json, sys
threads = sys.argv[1]
print("| figure | GPU engine | CPU engine | PyTorch dense 2D, same pixels | GPU / CPU | GPU / PyTorch | goal (H100) |")
print("| --- | --- | --- | --- | --- | --- | --- |")
for r in map(json.loads, sys.argv[2:]):
    g, c, t = r["gpu"], r["cpu"], r["torch"]
    card = g["adapter"]
    tdev = t.get("device_name", t["device"] + f", {t['threads']} threads")
    gs, cs, ts = g["seconds_per_step"], c["seconds_per_step"], t["seconds_per_step"]
    goal = "<= 0.25 s, <= 1.25x PyTorch" if r["res"] == 1024 else ""
    print(f"| s/step, bunny {r['res']}² ({r['texels']} texels) | {gs:.4f} on {card} | {cs:.4f} ({threads} threads) | "
          f"{ts:.4f} on {tdev} | {gs/cs:.3f}x | {gs/ts:.3f}x | {goal} |")
    tm = t.get("peak_memory_mb")
    tms = f"{tm:.0f} MB on {tdev}" if tm is not None else "n/a (not on cuda)"
    mgoal = "<= 1500 MB" if r["res"] == 1024 else ""
    gm = g["gpu_memory_mb"]
    ratio = "" if tm is None else f"{gm / tm:.2f}x"
    print(f"| GPU memory, bunny {r['res']}² | {gm:.0f} MB on {card} | | {tms} | | {ratio} | {mgoal} |")
    rel = abs(r["l0g"] - r["l0c"]) / r["l0c"]
    print(f"| loss at step 0, bunny {r['res']}² | {r['l0g']:.6e} on {card} | {r['l0c']:.6e} | | rel diff {rel:.1e} | | agree (1e-4) |")
PY
