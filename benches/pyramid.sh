#!/usr/bin/env bash
# `make bench-pyramid`: coarse-to-fine synthesis against single-scale, measured in one run.
#   quality/time: bunny at RES² (512), for each style (pebbles, starry_night): single-scale
#                 SINGLE_STEPS (500) steps vs the `--pyramid` preset (RES/4, RES/2, RES; or
#                 `--pyramid --steps PYRAMID_STEPS` when that is set; `--optimizer
#                 PYRAMID_OPTIMIZER` when that is set, e.g. adam): wall time and final loss at
#                 RES² (the same loss: synth's final_loss is measured at the finest scale with the
#                 same exemplar), as ratios; one render sheet of both textures per style
#                 (`render --compare`, rows: single, pyramid) in OUT_DIR/compare_<style>/sheet.png.
#                 CPU seconds beside wall time (on a loaded machine the fair measure at
#                 THREADS=1); PAIR=1 runs each style's two runs side by side, so both see the
#                 same load (the figure's form: `make bench-pyramid PARTS=quality THREADS=1 PAIR=1`).
#   per texel:    s/step per texel on the bunny at each of SPEED_RES (256 512 1024 2048),
#                 SPEED_STEPS (3) steps each, ratios to the first.
#   big:          bunny BIG_RES² (1024) with the pyramid preset: synth's total wall time (coarser
#                 tables included when not cached yet) and peak RSS.
#   bigref:       the same with the preset's uncut steps (`--pyramid --steps BIGREF_STEPS`,
#                 150,40,130: what --pyramid ran at 1024² before stop 24 cut its finest scale):
#                 the quality baseline of big (final loss ratio) and, after both, one render
#                 sheet of both textures (rows: bigref, big) in OUT_DIR/compare_big/sheet.png.
#                 Not in the default parts (it is the 25-minute run the cut avoids):
#                 `make bench-pyramid PARTS="big bigref"`.
#   huge:         bunny HUGE_RES² (2048): peak RSS and s/step of HUGE_STEPS (2) single-scale
#                 steps (the finest scale of a pyramid), beside synth's up-front estimate; once
#                 with the memory available and once under --max-memory HUGE_LIMIT (3500 MB:
#                 the bunny's smallest plan, every block recomputed, is 3,446 MB since the
#                 merged row tiles; 3400 was refused up front), where the engine recomputes
#                 more blocks if that lowers its peak (same bytes, more time); then the
#                 pyramid's finest scale as the preset runs it (L-BFGS, its history counted in
#                 the plan): `--scales H/4,H/2,H --steps 1,1,HUGE_LBFGS_STEPS` (14: the history of
#                 10 pairs fills), peak RSS and the finest scale's s/step (`per_scale`).
# One unwrap of the bunny (packed for UNWRAP_RES², default 1024) serves every resolution.
# Every figure is from this one run. PARTS (default "quality speed big huge") picks and orders
# the parts, e.g. PARTS="speed huge" for the cost per texel and the 2048² memory alone. Reduced settings (to validate or on a busy machine), e.g.:
#   make bench-pyramid RES=128 SINGLE_STEPS=30 PYRAMID_STEPS=24,9,6 SPEED_RES="64 128 256" \
#        BIG_RES=256 HUGE_RES=512 UNWRAP_RES=256
# Usage: pyramid.sh BIN_DIR WEIGHTS CACHE OUT_DIR
set -euo pipefail
bin=$1 weights=$2 cache=$3 outdir=$4
res=${RES:-512}
single=${SINGLE_STEPS:-500}
pyr=${PYRAMID_STEPS:-}  # empty: the preset's own steps
pyr_opt=${PYRAMID_OPTIMIZER:-}  # empty: the preset's own optimizers (e.g. adam: the stop-13 preset's)
styles=${STYLES:-pebbles.jpg starry_night.jpg}
speed_res=${SPEED_RES:-256 512 1024 2048}
speed_steps=${SPEED_STEPS:-3}
big=${BIG_RES:-1024}
bigref_steps=${BIGREF_STEPS:-150,40,130}
huge=${HUGE_RES:-2048}
huge_steps=${HUGE_STEPS:-2}
huge_limit=${HUGE_LIMIT:-3500}
huge_lbfgs=${HUGE_LBFGS_STEPS:-14}
unwrap_res=${UNWRAP_RES:-1024}
threads=${THREADS:-$(nproc)}
pair=${PAIR:-}  # non-empty: each style's single-scale and pyramid runs side by side
parts=" ${PARTS:-quality speed big huge} "
assets=${ASSETS:-../shared/assets}
mesh=$assets/meshes/stanford-bunny.obj
field() { python3 -c 'import json,sys; print(json.loads(sys.argv[1])[sys.argv[2]])' "$1" "$2"; }
mkdir -p "$outdir"
log=$outdir/runs.jsonl
: > "$log"

# One unwrap (packed for UNWRAP_RES², 1024) serves every resolution, as it serves a pyramid.
tables() { # RES -> path of the bunny's tables at RES², cached
    local u p
    u=$("$bin/unwrap" "$mesh" --resolution "$unwrap_res" --cache-dir "$cache" 2>/dev/null)
    p=$("$bin/precompute" "$(field "$u" obj)" --resolution "$1" --levels 6 --cache-dir "$cache" 2>/dev/null)
    echo "$p" > "$outdir/tables_$1.json"
    field "$p" path
}
# synth NAME ARGS… : run synth under a peak-RSS meter; its JSON line + rss_mb + wall go to the log.
synth() {
    local name=$1
    shift
    python3 - "$name" "$bin/synth" "$@" --threads "$threads" --quiet >> "$log" <<'PY'
import json, resource, subprocess, sys, time
t = time.time()
r = subprocess.run(sys.argv[2:], check=True, stdout=subprocess.PIPE)
j = json.loads(r.stdout)
ru = resource.getrusage(resource.RUSAGE_CHILDREN)
j["name"] = sys.argv[1]
j["wall"] = time.time() - t
j["cpu_s"] = ru.ru_utime + ru.ru_stime  # the one child's user + system seconds
j["rss_mb"] = ru.ru_maxrss / 1024.0
print(json.dumps(j))
PY
}

part_quality() {
    echo "bench-pyramid: tables (cached)" >&2
    t=$(tables "$res")
    r4=$((res / 4)) r2=$((res / 2))
    # The coarser tables of the same unwrap, made once before timing (synth would make them too).
    "$bin/synth" "$t" "$assets/styles/pebbles.jpg" --weights "$weights" --scales "$r4,$r2,$res" --steps 1,1,1 \
        --quiet --out "$outdir/warm" --threads "$threads" > /dev/null
    for st in $styles; do
        name=${st%.*}
        echo "bench-pyramid: $name at $res²: single $single steps, --pyramid $r4,$r2,$res x ${pyr:-preset}" >&2
        if [ -n "$pair" ]; then
            # Side by side: both runs see the same load (at THREADS=1 each takes one core).
            synth "single_$name" "$t" "$assets/styles/$st" --weights "$weights" --steps "$single" --out "$outdir/single_$name" &
            a=$!
            synth "pyramid_$name" "$t" "$assets/styles/$st" --weights "$weights" --pyramid ${pyr:+--steps "$pyr"} ${pyr_opt:+--optimizer "$pyr_opt"} --out "$outdir/pyramid_$name" &
            b=$!
            wait "$a"
            wait "$b"
        else
            synth "single_$name" "$t" "$assets/styles/$st" --weights "$weights" --steps "$single" --out "$outdir/single_$name"
            synth "pyramid_$name" "$t" "$assets/styles/$st" --weights "$weights" --pyramid ${pyr:+--steps "$pyr"} ${pyr_opt:+--optimizer "$pyr_opt"} --out "$outdir/pyramid_$name"
        fi
        "$bin/render" --compare "$outdir/single_$name" "$outdir/pyramid_$name" --views 4 --size 256 \
            --out "$outdir/compare_$name" > "$outdir/compare_$name.json" 2>/dev/null
    done
}
part_speed() {
    for r in $speed_res; do
        echo "bench-pyramid: s/step at $r²" >&2
        tr=$(tables "$r")
        synth "speed_$r" "$tr" "$assets/styles/pebbles.jpg" --weights "$weights" --steps "$speed_steps" --checkpoint-every 0 --out "$outdir/speed_$r"
    done
}
part_big() {
    echo "bench-pyramid: pyramid preset at $big²" >&2
    tb=$(tables "$big")
    synth "big" "$tb" "$assets/styles/pebbles.jpg" --weights "$weights" --pyramid ${pyr_opt:+--optimizer "$pyr_opt"} --out "$outdir/big"
}
part_bigref() {
    echo "bench-pyramid: the uncut preset ($bigref_steps) at $big²" >&2
    tb=$(tables "$big")
    synth "bigref" "$tb" "$assets/styles/pebbles.jpg" --weights "$weights" --pyramid --steps "$bigref_steps" ${pyr_opt:+--optimizer "$pyr_opt"} --out "$outdir/bigref"
}
part_huge() {
    echo "bench-pyramid: $huge², $huge_steps steps" >&2
    th=$(tables "$huge")
    synth "huge" "$th" "$assets/styles/pebbles.jpg" --weights "$weights" --steps "$huge_steps" --checkpoint-every 0 --out "$outdir/huge"
    synth "huge_bounded" "$th" "$assets/styles/pebbles.jpg" --weights "$weights" --steps "$huge_steps" --checkpoint-every 0 \
        --max-memory "$huge_limit" --out "$outdir/huge_bounded"
    echo "bench-pyramid: $huge², the preset's finest scale (L-BFGS), $huge_lbfgs steps" >&2
    synth "huge_pyramid" "$th" "$assets/styles/pebbles.jpg" --weights "$weights" --scales "$((huge / 4)),$((huge / 2)),$huge" \
        --steps "1,1,$huge_lbfgs" --checkpoint-every 0 --out "$outdir/huge_pyramid"
}
for part in $parts; do
    "part_$part"
done
if [[ $parts == *" big "* && $parts == *" bigref "* ]]; then
    "$bin/render" --compare "$outdir/bigref" "$outdir/big" --views 4 --size 512 \
        --out "$outdir/compare_big" > "$outdir/compare_big.json" 2>/dev/null
fi

python3 - "$log" "$outdir" "$threads" <<'PY'
import json, sys
runs = {j["name"]: j for j in map(json.loads, open(sys.argv[1]))}
out, threads = sys.argv[2], sys.argv[3]
texels = lambda r: json.load(open(f"{out}/tables_{r}.json"))["texels"]
print(f"| figure ({threads} threads) | pyramid | baseline | ratio |")
print("| --- | --- | --- | --- |")
for n in sorted(k[len("single_"):] for k in runs if k.startswith("single_")):
    s, p = runs[f"single_{n}"], runs[f"pyramid_{n}"]
    sc = "→".join(map(str, p["scales"]))
    print(f"| {n}: wall time, {sc} × {p['steps']} steps vs single {s['steps']} | {p['seconds']:.1f} s | {s['seconds']:.1f} s | {p['seconds']/s['seconds']:.2f}x |")
    print(f"| {n}: CPU seconds (user + system) | {p['cpu_s']:.1f} s | {s['cpu_s']:.1f} s | {p['cpu_s']/s['cpu_s']:.2f}x |")
    print(f"| {n}: final loss at {p['scales'][-1]}² | {p['final_loss']:.4e} | {s['final_loss']:.4e} | {p['final_loss']/s['final_loss']:.2f}x |")
    print(f"| {n}: render sheet | {out}/compare_{n}/sheet.png (rows: single, pyramid) | | |")
speed = sorted((int(k[6:]), v) for k, v in runs.items() if k.startswith("speed_"))
if speed:
    r0, v0 = speed[0]
    base = v0["seconds_per_step"] / texels(r0)
    for r, v in speed:
        pt = v["seconds_per_step"] / texels(r)
        est = v.get("memory_estimate_mb")
        est = f", estimate {est:.0f} MB" if est else ""
        print(f"| s/step per texel at {r}² ({texels(r)} texels, {v['seconds_per_step']:.3f} s/step, peak RSS {v['rss_mb']:.0f} MB{est}) | {pt*1e6:.3f} µs | {r0}²: {base*1e6:.3f} µs | {pt/base:.2f}x |")
b = runs.get("big")
if b:
  print(f"| bunny {b['scales'][-1]}², --pyramid ({'→'.join(map(str, b['scales']))}, {b['steps']} steps): total wall time | {b['seconds']:.0f} s ({b['seconds']/60:.1f} min) | goal 15 min | {b['seconds']/900:.2f}x |")
  print(f"| same run: peak RSS | {b['rss_mb']:.0f} MB | | |")
  print(f"| same run: CPU seconds (user + system); per scale s/step | {b['cpu_s']:.0f} s; " + ", ".join(f"{t['resolution']}² {t['seconds_per_step']:.2f} × {t['steps']}" for t in b['per_scale']) + " | | |")
r = runs.get("bigref")
if r:
  print(f"| bunny {r['scales'][-1]}², --pyramid --steps {','.join(str(t['steps']) for t in r['per_scale'])} (uncut): total wall time | {r['seconds']:.0f} s ({r['seconds']/60:.1f} min) | goal 15 min | {r['seconds']/900:.2f}x |")
  if b:
    print(f"| final loss at {b['scales'][-1]}²: --pyramid ({b['steps']} steps) vs uncut ({r['steps']}) | {b['final_loss']:.4e} | {r['final_loss']:.4e} | {b['final_loss']/r['final_loss']:.3f}x |")
    print(f"| wall time, same runs | {b['seconds']:.0f} s | {r['seconds']:.0f} s | {b['seconds']/r['seconds']:.2f}x |")
    print(f"| render sheet | {out}/compare_big/sheet.png (rows: uncut, --pyramid) | | |")
h = runs.get("huge")
if h:
  print(f"| bunny {h['scales'][-1]}² ({texels(h['scales'][-1])} texels): peak RSS (synth's estimate {h.get('memory_estimate_mb', 0):.0f} MB, recomputed blocks {h.get('recomputed_blocks')}) | {h['rss_mb']:.0f} MB | goal 4096 MB | {h['rss_mb']/4096:.2f}x |")
  print(f"| same run: s/step | {h['seconds_per_step']:.2f} s | | |")
if h and "huge_bounded" in runs:
    hb = runs["huge_bounded"]
    print(f"| same, --max-memory: peak RSS (estimate {hb['memory_estimate_mb']:.0f} MB, recomputed blocks {hb.get('recomputed_blocks')}) | {hb['rss_mb']:.0f} MB | unbounded: {h['rss_mb']:.0f} MB | {hb['rss_mb']/h['rss_mb']:.2f}x |")
    print(f"| same, --max-memory: s/step | {hb['seconds_per_step']:.2f} s | {h['seconds_per_step']:.2f} s | {hb['seconds_per_step']/h['seconds_per_step']:.2f}x |")
    print(f"| same, --max-memory: texture bytes equal the unbounded run's | {open(hb['texture'],'rb').read() == open(h['texture'],'rb').read()} | | |")
hp = runs.get("huge_pyramid")
if hp:
    fin = hp["per_scale"][-1]
    print(f"| bunny {fin['resolution']}², the pyramid's finest scale (L-BFGS, {fin['steps']} steps): peak RSS (estimate {hp['memory_estimate_mb']:.0f} MB, recomputed blocks {hp.get('recomputed_blocks')}) | {hp['rss_mb']:.0f} MB | goal 4096 MB | {hp['rss_mb']/4096:.2f}x |")
    adam = f"{h['seconds_per_step']:.2f} s (Adam, single scale)" if h else ""
    ratio = f"{fin['seconds_per_step']/h['seconds_per_step']:.2f}x" if h else ""
    print(f"| same run: s/step at {fin['resolution']}² | {fin['seconds_per_step']:.2f} s | {adam} | {ratio} |")
PY
