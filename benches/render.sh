#!/usr/bin/env bash
# Figure for issue 6: time to render 8 views at 512² of the Stanford bunny on this machine's
# adapter (lavapipe when there is no GPU). The bunny has no UVs, so it gets spherical UVs
# (benches/render_uvs.py) and the marble exemplar as texture. Reports the median of 3 runs of
# the whole command (load, draw, read-back, PNG writing) and of the drawing alone (draw, read-back, CPU resolve; JSON render_seconds),
# each next to the same render without supersampling (--supersample 1) as the baseline ratio.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${CARGO_TARGET_DIR:-target}/release/render
MESH=../shared/assets/meshes/stanford-bunny.obj
TEX=../shared/assets/styles/marble.png
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
python3 benches/render_uvs.py "$MESH" "$WORK/bunny.obj"

run() { # $1: supersample; prints "wall render" seconds for the median of 3 runs
  for i in 1 2 3; do
    s=$(date +%s.%N)
    json=$("$BIN" "$WORK/bunny.obj" --texture "$TEX" --views 8 --size 512 --supersample "$1" --out "$WORK/out$1" 2>/dev/null)
    e=$(date +%s.%N)
    r=$(python3 -c 'import json,sys; print(json.loads(sys.argv[1])["render_seconds"])' "$json")
    echo "$(python3 -c "print($e-$s)") $r"
  done | sort -n | sed -n 2p
}
adapter=$("$BIN" "$WORK/bunny.obj" --texture "$TEX" --views 1 --size 64 --out "$WORK/warm" 2>/dev/null \
  | python3 -c 'import json,sys; print(json.load(sys.stdin)["adapter"])')
read -r w2 r2 < <(run 2)
read -r w1 r1 < <(run 1)
python3 - "$adapter" "$w2" "$r2" "$w1" "$r1" <<'PY'
import sys
a, w2, r2, w1, r1 = sys.argv[1], *map(float, sys.argv[2:])
print(f"bench-render: bunny (69451 triangles), 8 views at 512x512, adapter: {a}")
print(f"  default (2x2 supersampled): {w2:.3f} s wall, {r2:.3f} s draw+read-back")
print(f"  baseline (no supersampling): {w1:.3f} s wall, {r1:.3f} s draw+read-back")
print(f"  ratio default/baseline: {w2 / w1:.2f}x wall, {r2 / r1:.2f}x draw+read-back")
PY
