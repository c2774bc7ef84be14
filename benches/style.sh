#!/usr/bin/env bash
# `make bench-style`: style transfer's figures, each beside its baseline, in one run.
#   AO bake:  wall and CPU seconds of the whole per-texel AO bake (AO_RAYS rays, default 32 as
#             synth and inspect, BVH build included)
#             for Spot and the bunny at 1024², against the goal of 5 s on 2 cores; its error
#             against a reference with REF_RAYS rays (every 16th texel).
#   s/step:   style transfer (`--content ao`: 5 style layers + block4_conv2 content) next to
#             plain synthesis (every conv and pool output) on the same mesh and resolution
#             (Spot 256², STEPS steps each, interleaved twice), as a ratio.
# Usage: style.sh BIN_DIR WEIGHTS CACHE   (env: THREADS, STEPS, AO_RAYS, REF_RAYS, CARGO)
set -euo pipefail
bin=$1 weights=$2 cache=$3
threads=${THREADS:-$(nproc)}
steps=${STEPS:-6}
ref_rays=${REF_RAYS:-1024}
ao_rays=${AO_RAYS:-32}
cargo=${CARGO:-cargo}
assets=../shared/assets
style=$assets/styles/great_wave.jpg
field() { python3 -c 'import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])' "$1" "$2"; }

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
tables() { # MESH RES -> path of its precompute file (cached)
    local u
    u=$("$bin/unwrap" "$assets/meshes/$1.obj" --resolution "$2" --cache-dir "$cache" 2>/dev/null)
    field "$("$bin/precompute" "$(field "$u" obj)" --resolution "$2" --levels 6 --cache-dir "$cache" 2>/dev/null)" path
}
echo "bench-style: unwrap + precompute of Spot and the bunny at 1024², Spot at 256² (cached)" >&2
spot=$(tables spot 1024)
bunny=$(tables stanford-bunny 1024)
spot256=$(tables spot 256)

echo "bench-style: AO bakes ($threads threads, reference $ref_rays rays)" >&2
RAYON_NUM_THREADS=$threads $cargo bench -q --bench style_ao -- "$ao_rays" "$ref_rays" 16 "$spot" "$bunny" > "$out/ao.jsonl"

echo "bench-style: s/step, plain synthesis and style transfer on Spot 256² ($steps steps each, twice)" >&2
run() { "$bin/synth" "$spot256" "$style" --weights "$weights" --steps "$steps" --quiet --threads "$threads" --out "$out/$1" "${@:2}"; }
for k in 1 2; do
    run plain$k > "$out/plain$k.json"
    run transfer$k --content ao > "$out/transfer$k.json"
done

python3 - "$out" "$threads" "$steps" <<'PY'
import json, sys, os
out, threads, steps = sys.argv[1], sys.argv[2], sys.argv[3]
ao = [json.loads(l) for l in open(os.path.join(out, "ao.jsonl"))]
print("| figure | surftex | baseline | ratio | goal |")
print("| --- | --- | --- | --- | --- |")
for r, name in zip(ao, ["Spot", "bunny"]):
    print(f"| AO bake, {name} 1024² ({r['texels']} texels, {r['triangles']} triangles, {r['rays']} rays, {threads} threads) "
          f"| {r['seconds']:.2f} s wall, {r['cpu_seconds']:.2f} s CPU | goal 5 s | {r['seconds']/5:.2f}x | <= 1x |")
    print(f"| AO error vs {r['reference_rays']} rays ({r['reference_texels']} texels), {name} | rms {r['rms_error']:.4f}, max {r['max_error']:.3f}, bias {r['bias']:+.5f} "
          f"| plain Monte Carlo rms {r['plain_mc_rms']:.4f} | {r['rms_error']/r['plain_mc_rms']:.2f}x | |")
sp = lambda n: json.load(open(os.path.join(out, n + ".json")))["seconds_per_step"]
plain = min(sp("plain1"), sp("plain2"))
tr = min(sp("transfer1"), sp("transfer2"))
print(f"| s/step, style transfer (--content ao), Spot 256² | {tr:.3f} | plain synthesis {plain:.3f} | {tr/plain:.2f}x | |")
PY
