#!/usr/bin/env bash
# `make bench-synth-scaling`: the CPU engine's cost per texel as textures grow (issue 16 item 3).
# The bunny at each of SCALING_RES (one unwrap, packed for 1024², serves every resolution, as it
# serves a pyramid), SCALING_STEPS timed steps per engine after one warm-up step, SCALING_ROUNDS
# rounds with the resolutions interleaved so that a shared machine's load falls alike on all of
# them. Prints the median s/step (wall and CPU seconds, all threads) and per texel as ratios to
# the first resolution, with each engine's recompute plan (blocks whose convs are recomputed in
# the backward) and predicted peak.
# Usage: synth_scaling.sh BIN_DIR WEIGHTS CACHE   (env: SCALING_RES, SCALING_STEPS, SCALING_ROUNDS,
# THREADS, CARGO)
set -euo pipefail
bin=$1 weights=$2 cache=$3
res=${SCALING_RES:-256 512 1024 2048}
steps=${SCALING_STEPS:-2}
rounds=${SCALING_ROUNDS:-3}
threads=${THREADS:-$(nproc)}
cargo=${CARGO:-cargo}
mesh=${ASSETS:-../shared/assets}/meshes/stanford-bunny.obj
field() { python3 -c 'import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])' "$1" "$2"; }

echo "bench-synth-scaling: unwrap (1024²) + precompute of the bunny at $res (cached)" >&2
u=$("$bin/unwrap" "$mesh" --resolution 1024 --cache-dir "$cache" 2>/dev/null)
paths=()
for r in $res; do
    p=$("$bin/precompute" "$(field "$u" obj)" --resolution "$r" --levels 6 --cache-dir "$cache" 2>/dev/null)
    paths+=("$(field "$p" path)")
done
echo "bench-synth-scaling: $rounds rounds × $steps steps, $threads threads, load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
out=$(RAYON_NUM_THREADS=$threads $cargo bench -q --bench synth -- scaling "$weights" "$steps" "$rounds" "${paths[@]}")
echo "bench-synth-scaling: done, load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
python3 - "$out" <<'PY'
import json, sys
j = json.loads(sys.argv[1])
s0 = j["scales"][0]
print(f"| bunny, {j['threads']} threads, median of {j['rounds']} rounds × {j['steps']} steps | s/step wall | CPU s/step | per texel wall vs {s0['resolution']}² | per texel CPU vs {s0['resolution']}² | recomputed blocks | predicted peak |")
print("| --- | --- | --- | --- | --- | --- | --- |")
for s in j["scales"]:
    rec = ",".join(str(b + 1) for b, r in enumerate(s["recompute"]) if r) or "none"
    print(f"| {s['resolution']}² ({s['texels']} texels) | {s['seconds_per_step']:.3f} | {s['cpu_seconds_per_step']:.3f} | {s['wall_per_texel_ratio']:.2f}x | {s['cpu_per_texel_ratio']:.2f}x | {rec} | {s['peak_bytes_estimate'] / 1e6:.0f} MB |")
PY
