#!/usr/bin/env bash
# Figures for issue 3: precompute of the teapot and the bunny at 1024² (6 levels), the teapot
# at 2048² (scaling), wall time, CPU time and peak RSS (/usr/bin/time -v), plus the bunny's
# valid level-0 tap share and overshoot corrections per level. Each figure is printed next to
# its goal and the authors' figure as ratios. The meshes are unwrapped once through `unwrap`
# (its cache entry is reused across runs); precompute itself always runs in a fresh cache.
# Load on a shared machine inflates wall time: compare the CPU seconds too. The first run
# unwraps the bunny through xatlas (about 2 minutes here); later runs reuse that entry.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${CARGO_TARGET_DIR:-target}/release
CACHE=${CACHE:-cache}
ASSETS=${ASSETS:-../shared/assets}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

unwrapped() { # $1 mesh name, $2 resolution: prints the unwrapped obj path
  "$BIN/unwrap" "$ASSETS/meshes/$1.obj" --resolution "$2" --cache-dir "$CACHE" 2>/dev/null \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)["obj"])'
}

measure() { # $1 label, $2 obj, $3 resolution: prints one JSON line of figures
  local out="$WORK/$1.json" tv="$WORK/$1.time"
  /usr/bin/time -v "$BIN/precompute" "$2" --resolution "$3" --levels 6 --cache-dir "$WORK/cache-$1" >"$out" 2>"$tv"
  python3 - "$1" "$out" "$tv" <<'PY'
import json, re, sys
label, out, tv = sys.argv[1:]
j = json.load(open(out))
t = open(tv).read()
def field(name):
    m = re.search(re.escape(name) + r":\s*(.+)", t)
    return m.group(1).strip()
wall = field("Elapsed (wall clock) time (h:mm:ss or m:ss)").split(":")
wall = sum(float(x) * 60 ** i for i, x in enumerate(reversed(wall)))
print(json.dumps({"label": label, "wall": wall, "cpu": float(field("User time (seconds)")) + float(field("System time (seconds)")),
                  "rss_mb": int(field("Maximum resident set size (kbytes)")) / 1024, "json": j,
                  "phases": [l for l in t.splitlines() if "phases" in l]}))
PY
}

"$BIN/precompute" --help >/dev/null
teapot=$(unwrapped teapot 1024)
bunny=$(unwrapped stanford-bunny 1024)
{
  measure teapot-1024 "$teapot" 1024
  measure bunny-1024 "$bunny" 1024
  measure teapot-2048 "$teapot" 2048
  measure bunny-2048 "$bunny" 2048
} >"$WORK/all.jsonl"
python3 - "$WORK/all.jsonl" "$(nproc)" "$(cut -d' ' -f1-3 /proc/loadavg)" "$WORK" "$BIN" <<'PY'
import json, subprocess, sys
rows = {r["label"]: r for r in map(json.loads, open(sys.argv[1]))}
print(f"precompute benchmark ({sys.argv[2]} cores, load average {sys.argv[3]})")
print(f"{'run':<12} {'wall s':>7} {'cpu s':>7} {'peak MB':>8} {'texels':>9}  wall vs goal 10 s | peak vs goal 2048 MB")
for k in ["teapot-1024", "bunny-1024", "teapot-2048", "bunny-2048"]:
    r = rows[k]
    print(f"{k:<12} {r['wall']:7.2f} {r['cpu']:7.2f} {r['rss_mb']:8.0f} {r['json']['texels']:9d}  {r['wall']/10:.2f}x | {r['rss_mb']/2048:.2f}x")
for m in ["teapot", "bunny"]:
    a, b = rows[f"{m}-1024"], rows[f"{m}-2048"]
    print(f"scaling {m}: 2048²/1024² wall {b['wall']/a['wall']:.2f}x, cpu {b['cpu']/a['cpu']:.2f}x (goal <= 4.5x)")
print("authors' precompute: teapot 1024² 212 s (12-core desktop) -> "
      f"{212/rows['teapot-1024']['wall']:.1f}x faster here; bunny 1024² 104 s -> {104/rows['bunny-1024']['wall']:.1f}x faster here")
for k in ["teapot-1024", "bunny-1024"]:
    for l in rows[k]["phases"]:
        print(f"  {k} {l.split(': ', 1)[1]}")
# Tap figures for the bunny, from inspect's summary of the file.
b = rows["bunny-1024"]["json"]
s = json.loads(subprocess.run([f"{sys.argv[5]}/inspect", b["path"]], capture_output=True, text=True, check=True).stdout)
print("bunny 1024² taps per level: valid share (before replacement), overshoot corrections share")
for lv in s["levels"]:
    taps = lv["taps"]
    print(f"  level {lv['level']}: {lv['items']:7d} items, valid {100*(1-lv['invalid_taps']/taps):6.2f}%, "
          f"overshoot corrections {lv['overshoot_corrections']:7d} ({100*lv['overshoot_corrections']/taps:5.2f}%), "
          f"extended {lv.get('extended', 0):6d} ({100*lv.get('extended', 0)/taps:5.2f}%)")
PY
