#!/usr/bin/env bash
# `make bench-gpu`: the GPU engine's figures, each beside its baselines, measured in one run, set-up
# included (benches/gpu_setup.sh: Rust, a C++ compiler, the Vulkan loader and driver, torch from
# PyPI, the default weights; each only where missing), so that one command runs it on a fresh
# machine with a GPU.
#   speed:  s/step of the bunny at each of GPU_SIZES (default 256 1024) with `synth --engine gpu`
#           (GPU_STEPS steps), `synth --engine cpu` (GPU_CPU_STEPS steps, all cores) and PyTorch's
#           dense 2D Gatys step (benches/synth_torch_baseline.py, the bench-synth script) on an
#           image with the same pixel count, on cuda where torch sees a GPU (else its CPU).
#   memory: the device memory the GPU engine held (wgpu's allocator report) beside torch's peak.
#   check:  the loss at step 0 of the GPU and CPU engines (same texels, same targets).
# Every row names the card it was measured on (and torch's device). On a CPU adapter only
# (lavapipe) it refuses sizes above GPU_CPU_ADAPTER_MAX_RES (default 128: 1024² would take
# hours there) unless GPU_ALLOW_CPU_ADAPTER=1; `make bench-gpu GPU_SIZES=32 GPU_STEPS=2
# GPU_CPU_STEPS=1` is the short run on lavapipe.
# Environment (mk/gpu.mk sets it): CARGO SYNTH_VENV SYNTH_TORCH GPU_TORCH_CU12 WEIGHTS CACHE
# ASSETS WEIGHTS_VGG16_BLAKE3 GPU_SIZES GPU_STEPS GPU_CPU_STEPS THREADS GPU_MESH GPU_STYLE.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$SECONDS
here=$(pwd)
cache=${CACHE:-cache}
weights=${WEIGHTS:-$cache/weights/vgg16-imagenet.safetensors}
weights_blake3=${WEIGHTS_VGG16_BLAKE3:?WEIGHTS_VGG16_BLAKE3 (mk/weights.mk)}
venv_dir=${SYNTH_VENV:-.venv}
torch_pin=${SYNTH_TORCH:-torch==2.15.0}
torch_cu12_pin=${GPU_TORCH_CU12:-torch==2.7.1}
bin=${CARGO_TARGET_DIR:-target}/release
sizes=${GPU_SIZES:-256 1024}
steps=${GPU_STEPS:-20}
cpu_steps=${GPU_CPU_STEPS:-2}
threads=${THREADS:-$(nproc)}
field() { python3 -c 'import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])' "$1" "$2"; }

# The bunny and the exemplar: ASSETS (default ../shared/assets, as the Makefile), else the
# shared/assets folder of a copied checkout.
assets=${ASSETS:-../shared/assets}
[[ -d $assets/meshes ]] || [[ ! -d shared/assets/meshes ]] || assets=shared/assets
mesh=${GPU_MESH:-$assets/meshes/stanford-bunny.obj}
style=${GPU_STYLE:-$assets/styles/pebbles.jpg}
for f in "$mesh" "$style"; do
  [[ -f $f ]] || { echo "bench-gpu: $f: not found (set ASSETS=DIR with meshes/ and styles/, or GPU_MESH / GPU_STYLE)" >&2; exit 2; }
done

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
source benches/gpu_setup.sh
gpu_setup_build
# The unwrap and precompute of every size (xatlas takes minutes on the bunny), all at once in
# the background while the weights and torch arrive; each writes its precompute's JSON line.
tables_pids=()
for res in $sizes; do
  ( u=$("$bin/unwrap" "$mesh" --resolution "$res" --cache-dir "$cache") &&
    "$bin/precompute" "$(field "$u" obj)" --resolution "$res" --levels 6 --cache-dir "$cache" >"$out/pre$res.json" ) 2>"$out/pre$res.log" &
  tables_pids+=($!)
done
say "unwrap + precompute of $(basename "$mesh") at ${sizes// /², }² started (cached)"
gpu_setup_rest
for i in "${!tables_pids[@]}"; do
  wait "${tables_pids[$i]}" || { res=$(echo $sizes | cut -d' ' -f$((i + 1))); cat "$out/pre$res.log" >&2; die "unwrap/precompute at ${res}² failed (above)"; }
done
setup_s=$((SECONDS - start))
card=$(field "$chosen" name)
# The faster paths synth takes there (by capability, as GpuContext chooses them).
paths=$(python3 -c 'import json,sys; a=json.loads(sys.argv[1]); w=a["subgroup_size"][0]
print(f"subgroup loss tree ({w} lanes)" if a["subgroup"] and w & (w - 1) == 0 and 2 <= w <= 128 else "plain f32")' "$chosen")
if [[ $(field "$chosen" cpu) == True ]]; then
  max=${GPU_CPU_ADAPTER_MAX_RES:-128}
  for res in $sizes; do
    if (( res > max )) && [[ -z ${GPU_ALLOW_CPU_ADAPTER:-} ]]; then
      echo "bench-gpu: the only adapter is $card, a CPU driver: ${res}² would take hours there." \
           "A GPU's Vulkan driver is missing (see the adapters above); for a short run on the CPU driver" \
           "use GPU_SIZES=32 GPU_STEPS=2 GPU_CPU_STEPS=1 (or GPU_ALLOW_CPU_ADAPTER=1)" >&2
      exit 2
    fi
  done
fi
echo "bench-gpu: card: $card; PyTorch on $TORCH_DEVICE; set-up took ${setup_s} s" >&2

# On the CPU, the dense baseline at 1024² takes long per step: fewer timed steps there.
if [[ $TORCH_DEVICE == cuda ]]; then torch_steps=(--steps 5 --warmup 2); else torch_steps=(--steps 2 --warmup 1); fi
cpu_name=$(sed -n 's/^model name\s*: //p' /proc/cpuinfo 2>/dev/null | head -1)
rows=()
for res in $sizes; do
  p=$(cat "$out/pre$res.json")
  tables=$(field "$p" path)
  common=("$tables" "$style" --weights "$weights" --checkpoint-every 0 --quiet --milestones "")
  echo "bench-gpu: ${res}²: GPU engine on $card, $steps steps" >&2
  g=$("$bin/synth" "${common[@]}" --engine gpu --steps "$steps" --out "$out/gpu$res")
  # The plain f32 path (the reference the capability-selected faster paths must match).
  echo "bench-gpu: ${res}²: GPU engine on $card, plain f32 path, $steps steps" >&2
  gp=$("$bin/synth" "${common[@]}" --engine gpu --gpu-paths plain --steps "$steps" --out "$out/gpuplain$res")
  same=$(cmp -s "$out/gpu$res/loss.csv" "$out/gpuplain$res/loss.csv" && echo 1 || echo 0)
  echo "bench-gpu: ${res}²: CPU engine, $cpu_steps steps ($threads threads)" >&2
  c=$("$bin/synth" "${common[@]}" --engine cpu --steps "$cpu_steps" --threads "$threads" --out "$out/cpu$res")
  texels=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["groups"][0])' "$p")
  # The dense VGG's five 2×2 poolings need a 32² image at least (a tiny size's texel count is less).
  tpix=$(( texels < 1024 ? 1024 : texels ))
  echo "bench-gpu: ${res}²: PyTorch dense 2D on $TORCH_DEVICE, $tpix pixels" >&2
  t=$("$PY" benches/synth_torch_baseline.py --weights "$weights" --pixels "$tpix" --threads "$threads" "${torch_steps[@]}" --device "$TORCH_DEVICE")
  l0g=$(sed -n 2p "$out/gpu$res/loss.csv" | cut -d, -f2)
  l0c=$(sed -n 2p "$out/cpu$res/loss.csv" | cut -d, -f2)
  rows+=("$(python3 -c 'import json,sys; print(json.dumps({"res":int(sys.argv[1]),"texels":int(sys.argv[2]),"gpu":json.loads(sys.argv[3]),"cpu":json.loads(sys.argv[4]),"torch":json.loads(sys.argv[5]),"l0g":float(sys.argv[6]),"l0c":float(sys.argv[7]),"plain":json.loads(sys.argv[8]),"same":sys.argv[9]=="1","paths":sys.argv[10],"tpix":int(sys.argv[11])}))' \
    "$res" "$texels" "$g" "$c" "$t" "$l0g" "$l0c" "$gp" "$same" "$paths" "$tpix")")
done

python3 - "$threads" "$cpu_name" "$((SECONDS - start))" "$setup_s" "${rows[@]}" <<'PY'
import json, sys
threads, cpu_name, total, setup = sys.argv[1], sys.argv[2] or "CPU", sys.argv[3], sys.argv[4]
print("| figure | GPU engine | CPU engine | PyTorch dense 2D, same pixels | GPU / CPU | GPU / PyTorch | goal (H100-class GPU) |")
print("| --- | --- | --- | --- | --- | --- | --- |")
for r in map(json.loads, sys.argv[5:]):
    g, c, t = r["gpu"], r["cpu"], r["torch"]
    card = g["adapter"]
    cpu = f"{cpu_name}, {threads} threads"
    tdev = t.get("device_name", t["device"] + f", {t['threads']} threads")
    if r["tpix"] != r["texels"]:
        tdev += f", {r['tpix']} pixels (32², the least 5 poolings take)"
    gs, cs, ts = g["seconds_per_step"], c["seconds_per_step"], t["seconds_per_step"]
    goal = "<= 0.25 s, <= 1.25x PyTorch" if r["res"] == 1024 else ""
    print(f"| s/step, bunny {r['res']}² ({r['texels']} texels) | {gs:.4f} on {card} | {cs:.4f} on {cpu} | "
          f"{ts:.4f} on {tdev} | {gs/cs:.3f}x | {gs/ts:.3f}x | {goal} |")
    tm = t.get("peak_memory_mb")
    tms = f"{tm:.0f} MB on {tdev}" if tm is not None else f"n/a (torch on {tdev})"
    mgoal = "<= 1500 MB" if r["res"] == 1024 else ""
    gm = g["gpu_memory_mb"]
    ratio = "" if tm is None else f"{gm / tm:.2f}x"
    print(f"| GPU memory, bunny {r['res']}² | {gm:.0f} MB on {card} | | {tms} | | {ratio} | {mgoal} |")
    gp = r["plain"]["seconds_per_step"]
    same = "same losses, bit for bit" if r["same"] else "LOSSES DIFFER"
    print(f"| s/step, bunny {r['res']}², GPU engine paths: {r['paths']} vs plain f32 | {gs:.4f} vs {gp:.4f} on {card} | | | "
          f"{gs/gp:.3f}x ({same}) | | |")
    rel = abs(r["l0g"] - r["l0c"]) / r["l0c"]
    print(f"| loss at step 0, bunny {r['res']}² | {r['l0g']:.6e} on {card} | {r['l0c']:.6e} on {cpu} | | rel diff {rel:.1e} | | agree (1e-4) |")
print(f"\nbench-gpu: {total} s in all ({setup} s of set-up)")
PY
