#!/usr/bin/env bash
# Figures for issue 13, one run, side by side as ratios (machines are shared and noisy):
# - roughness per level (inspect's `tangent_field.roughness_deg`: mean angle between the T of
#   neighbouring texels/groups after transport into a common tangent plane) of the `paper`,
#   `vertex` and `smooth` rules on the Stanford bunny (a scan) and on a noisy icosphere
#   (5 subdivisions, radial vertex noise of 30% of the edge length, generated here), at 512²;
#   their singular point counts;
# - precompute wall and CPU time of `smooth` vs `paper` at 1024² on the bunny (goal: ≤ 1.30×),
#   and the time of the `frames` phase alone.
# Both meshes are unwrapped once at 1024 (the unwrap cache entry is reused; the first bunny
# unwrap takes about 2 minutes here); every precompute runs in a fresh cache.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${CARGO_TARGET_DIR:-target}/release
CACHE=${CACHE:-cache}
ASSETS=${ASSETS:-../shared/assets}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

python3 - "$WORK/noisy_sphere.obj" <<'PY'
import math, random, sys
random.seed(13)
t = (1 + 5 ** 0.5) / 2
v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
     (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
norm = lambda p: tuple(c / math.sqrt(sum(x * x for x in p)) for c in p)
v = [norm(p) for p in v]
f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
     (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
for _ in range(5):
    mid, nf = {}, []
    def m(a, b):
        k = (min(a, b), max(a, b))
        if k not in mid:
            v.append(norm(tuple((x + y) / 2 for x, y in zip(v[a], v[b]))))
            mid[k] = len(v) - 1
        return mid[k]
    for a, b, c in f:
        ab, bc, ca = m(a, b), m(b, c), m(c, a)
        nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
    f = nf
edge = math.dist(v[f[0][0]], v[f[0][1]])
with open(sys.argv[1], "w") as o:
    for p in v:
        s = 1 + random.uniform(-1, 1) * 0.3 * edge
        o.write("v %.9f %.9f %.9f\n" % tuple(c * s for c in p))
    for a, b, c in f:
        o.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))
PY

unwrapped() { # $1 mesh path: prints the unwrapped obj path
  "$BIN/unwrap" "$1" --resolution 1024 --cache-dir "$CACHE" 2>/dev/null \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)["obj"])'
}
BUNNY=$(unwrapped "$ASSETS/meshes/stanford-bunny.obj")
SPHERE=$(unwrapped "$WORK/noisy_sphere.obj")

run() { # $1 label, $2 obj, $3 resolution, $4 rule: one JSON line (precompute + inspect + time)
  local d="$WORK/$1"
  mkdir -p "$d"
  /usr/bin/time -v "$BIN/precompute" "$2" --resolution "$3" --levels 6 --tangents "$4" --cache-dir "$d/cache" >"$d/p.json" 2>"$d/p.err"
  "$BIN/inspect" "$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["path"])' "$d/p.json")" >"$d/i.json" 2>/dev/null
  python3 - "$1" "$4" "$d" <<'PY'
import json, re, sys
label, rule, d = sys.argv[1:]
t = open(d + "/p.err").read()
def field(name):
    return re.search(re.escape(name) + r":\s*(.+)", t).group(1).strip()
wall = field("Elapsed (wall clock) time (h:mm:ss or m:ss)").split(":")
wall = sum(float(x) * 60 ** i for i, x in enumerate(reversed(wall)))
cpu = float(field("User time (seconds)")) + float(field("System time (seconds)"))
ph = re.search(r"frames ([0-9.]+)", t)
i = json.load(open(d + "/i.json"))["tangent_field"]
print(json.dumps({"label": label, "rule": rule, "wall": wall, "cpu": cpu, "frames_s": float(ph.group(1)) if ph else None,
                  "roughness_deg": i["roughness_deg"], "singular_points": i["singularities"]["count"],
                  "index_sum": i["singularities"]["index_sum"]}))
PY
}

{
  for rule in paper vertex smooth; do
    run "bunny512-$rule" "$BUNNY" 512 "$rule"
    run "sphere512-$rule" "$SPHERE" 512 "$rule"
  done
  run bunny1024-paper "$BUNNY" 1024 paper
  run bunny1024-smooth "$BUNNY" 1024 smooth
} >"$WORK/all.jsonl"

python3 - "$WORK/all.jsonl" <<'PY'
import json, sys
rows = {r["label"]: r for r in map(json.loads, open(sys.argv[1]))}
for r in rows.values():
    print(json.dumps(r))
print()
print("| mesh (512²) | rule | roughness level 0 (°) | ratio to paper | levels 0–5 (°) | singular points |")
print("| --- | --- | --- | --- | --- | --- |")
for mesh in ["bunny", "sphere"]:
    base = rows[f"{mesh}512-paper"]["roughness_deg"][0]
    for rule in ["paper", "vertex", "smooth"]:
        r = rows[f"{mesh}512-{rule}"]
        lv = " ".join("%.1f" % x for x in r["roughness_deg"] if x is not None)
        print(f"| {'bunny' if mesh == 'bunny' else 'noisy sphere'} | {rule} | {r['roughness_deg'][0]:.2f} | {r['roughness_deg'][0] / base:.3f} | {lv} | {r['singular_points']} (sum {r['index_sum']}) |")
p, s = rows["bunny1024-paper"], rows["bunny1024-smooth"]
print()
print(f"precompute bunny 1024², 6 levels: paper {p['wall']:.2f} s wall / {p['cpu']:.2f} s CPU, smooth {s['wall']:.2f} s / {s['cpu']:.2f} s")
print(f"smooth / paper: wall {s['wall'] / p['wall']:.3f}x, CPU {s['cpu'] / p['cpu']:.3f}x (goal <= 1.30x); frames phase {p['frames_s']:.2f} s -> {s['frames_s']:.2f} s")
PY
