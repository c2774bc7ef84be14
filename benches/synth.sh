#!/usr/bin/env bash
# `make bench-synth`: synth's figures, each beside its baseline, measured in one run.
#   speed:   seconds per step on the bunny at 256² vs PyTorch (CPU) doing one dense 2D Gatys
#            step (VGG16, same layers) on an image with the same pixel count, same threads;
#            also our own engine's dense 2D step at that size.
#   memory:  peak RSS of `synth` at 1024² on the bunny (2 steps; the peak is reached in step 1).
#   quality: final loss after STEPS steps on the bunny at 256² vs plain 2D synthesis by the same
#            engine at the same pixel count (the ratio; 1 = as good as 2D).
# Usage: synth.sh BIN_DIR PYTHON WEIGHTS CACHE   (env: THREADS, QUALITY_STEPS, CARGO)
set -euo pipefail
bin=$1 py=$2 weights=$3 cache=$4
threads=${THREADS:-$(nproc)}
steps=${QUALITY_STEPS:-500}
cargo=${CARGO:-cargo}
assets=../shared/assets
mesh=$assets/meshes/stanford-bunny.obj
style=$assets/styles/pebbles.jpg
field() { python3 -c 'import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])' "$1" "$2"; }

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
tables() { # RES -> the bunny's precompute JSON line in $out/RES.json
    local u
    u=$("$bin/unwrap" "$mesh" --resolution "$1" --cache-dir "$cache")
    "$bin/precompute" "$(field "$u" obj)" --resolution "$1" --levels 6 --cache-dir "$cache" > "$out/$1.json"
}
echo "bench-synth: unwrap + precompute of the bunny at 256² and 1024² (cached)" >&2
tables 256
tables 1024
t256=$(field "$(cat "$out/256.json")" path)
t1024=$(field "$(cat "$out/1024.json")" path)
texels1024=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["groups"][0])' "$out/1024.json")

echo "bench-synth: speed ($threads threads)" >&2
ours=$(RAYON_NUM_THREADS=$threads $cargo bench -q --bench synth -- speed "$t256" "$weights" 5)
texels=$(field "$ours" texels)
torch=$("$py" benches/synth_torch_baseline.py --weights "$weights" --pixels "$texels" --threads "$threads" --steps 5)

echo "bench-synth: peak RSS at 1024²" >&2
rss=$(python3 - "$bin/synth" "$t1024" "$style" --weights "$weights" --steps 2 --quiet --out "$out/m" <<'PY'
import resource, subprocess, sys
subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0)
PY
)

echo "bench-synth: quality ($steps steps, surface and 2D)" >&2
q=$(RAYON_NUM_THREADS=$threads $cargo bench -q --bench synth -- quality "$t256" "$style" "$weights" "$steps")

python3 - "$ours" "$torch" "$rss" "$q" "$texels1024" "$threads" <<'PY'
import json, sys
ours, torch, rss, q = json.loads(sys.argv[1]), json.loads(sys.argv[2]), float(sys.argv[3]), json.loads(sys.argv[4])
t1024, threads = sys.argv[5], sys.argv[6]
s, d, p = ours["surface_seconds_per_step"], ours["dense2d_seconds_per_step"], torch["seconds_per_step"]
sc, dc, pc = ours["surface_cpu_seconds_per_step"], ours["dense2d_cpu_seconds_per_step"], torch["cpu_seconds_per_step"]
print(f"| figure | surftex | baseline | ratio | goal |")
print(f"| --- | --- | --- | --- | --- |")
print(f"| s/step, bunny 256² ({ours['texels']} texels, {threads} threads) | {s:.3f} | PyTorch {torch['torch']} dense 2D {torch['pixels']} px: {p:.3f} | {s/p:.2f}x | <= 1.25x |")
print(f"| CPU s/step (all threads), same runs | {sc:.3f} | PyTorch: {pc:.3f} | {sc/pc:.2f}x | |")
print(f"| s/step, our dense 2D engine, same pixels | {d:.3f} (CPU {dc:.3f}) | PyTorch: {p:.3f} (CPU {pc:.3f}) | {d/p:.2f}x | |")
print(f"| peak RSS, bunny 1024² ({t1024} texels) | {rss:.0f} MB | paper: 2,422 MB VRAM | {rss/2422:.2f}x | <= 1500 MB |")
print(f"| final loss, bunny 256², {q['steps']} steps | {q['surface_final_loss']:.4e} | 2D {q['dense_side']}² same engine: {q['dense2d_final_loss']:.4e} | {q['ratio']:.2f}x | ~1 |")
PY
