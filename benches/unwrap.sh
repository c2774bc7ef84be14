#!/usr/bin/env bash
# Figures for issue 2 (unwrap), on this machine, with unwrap's default options
# (--resolution 1024 --padding 2) and a fresh cache (nothing reused):
#  - UV utilisation at 1024² (used texels under the coverage rule of src/mesh/raster.rs: the
#    texels precompute makes) for teapot, bunny, spot, fandisk, rocker-arm, their median, and the
#    ratio to the issue's goal (65 %) and to the top of the paper's range (48–69 %); beside it
#    the touched texels (the packer's stricter touch rule, `packing.covered_texels`), which is
#    what `utilization` counted before issue 15;
#  - overlap texels between charts (must be 0) as checked by unwrap's own rasterization;
#  - faces whose texel footprint is 4 or more (report.distortion.footprint) and the charts the
#    stretch bound added (scale_split_charts; before/after: `make bench-unwrap-stretch`);
#  - the bunny's unwrap time (whole command) and the share of it spent inside xatlas, next to
#    the paper's 37 s of xatlas for the same mesh (their machine) as a ratio.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${CARGO_TARGET_DIR:-target}/release/unwrap
A=../shared/assets/meshes
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
for m in teapot stanford-bunny spot fandisk rocker-arm; do
  s=$(date +%s.%N)
  json=$("$BIN" "$A/$m.obj" --cache-dir "$WORK/cache" 2>/dev/null)
  e=$(date +%s.%N)
  echo "$m $(python3 -c "print($e-$s)") $json"
done > "$WORK/runs.txt"
python3 - "$WORK/runs.txt" <<'PY'
import json, statistics, sys
rows = []
for line in open(sys.argv[1]):
    name, wall, js = line.split(" ", 2)
    j = json.loads(js)
    r = json.load(open(j["report"]))
    rows.append((name, float(wall), j, r))
print(f"{'mesh':16} {'faces':>7} {'charts':>6} {'util@1024²':>10} {'touched':>8} {'overlap':>7} {'area dist':>9} {'angle dist':>10} {'fp>=4':>6} {'cut':>4} {'seconds':>8}")
for name, wall, j, r in rows:
    d = r["distortion"]
    print(f"{name:16} {j['faces']:7d} {j['charts']:6d} {100*j['utilization']:9.1f}% {100*r['packing']['covered_texels']/1024**2:7.1f}% {r['packing']['overlap_texels']:7d} "
          f"{d['area']['mean']:9.3f} {d['angle']['mean']:10.3f} {d['footprint']['faces_over_4']:6d} {r['scale_split_charts']:4d} {wall:8.2f}")
med = statistics.median(j["utilization"] for _, _, j, _ in rows)
tmed = statistics.median(r["packing"]["covered_texels"] / 1024**2 for _, _, _, r in rows)
print(f"median touched (the touch rule, utilization before issue 15) {100*tmed:.1f}%: used/touched {med/tmed:.4f}")
print(f"median utilisation {100*med:.1f}%  (goal 65%: ratio {med/0.65:.3f}; paper 48-69%: ratio to 69% {med/0.69:.3f})")
name, wall, j, r = next(x for x in rows if x[0] == "stanford-bunny")
s = j["seconds"]
print(f"bunny ({j['faces']} faces): {wall:.1f} s wall, unwrap total {s['total']:.1f} s, xatlas {s['xatlas']:.1f} s "
      f"({100*s['xatlas']/s['total']:.1f}% of it), packing {s['pack']:.2f} s, load {s['load']:.2f} s, write {s['write']:.2f} s")
print(f"bunny xatlas time vs the paper's 37 s: ratio {s['xatlas']/37:.2f} (different machines)")
PY
