#!/usr/bin/env bash
# Alternate our bench step (f32 and --precision bf16, benches/synth.rs speed) and PyTorch's dense
# step, ROUNDS rounds at T threads; prints each round and the medians with their ratios.
# env: REPO (checkout with the bench built), TABLES (tables.stp), W (weights), T, ROUNDS, STEPS, PY
set -euo pipefail
REPO=${REPO:-.}; T=${T:-1}; ROUNDS=${ROUNDS:-3}; STEPS=${STEPS:-5}
PY=${PY:-$REPO/.venv/bin/python}; W=${W:-$REPO/cache/weights/vgg16-imagenet.safetensors}
cd "$REPO"
rows=()
for r in $(seq "$ROUNDS"); do
  ours=$(RAYON_NUM_THREADS=$T cargo bench -q --bench synth -- speed "$TABLES" "$W" "$STEPS")
  tx=$(python3 -c 'import json,sys;print(json.loads(sys.argv[1])["texels"])' "$ours")
  torch=$("$PY" benches/synth_torch_baseline.py --weights "$W" --pixels "$tx" --threads "$T" --steps "$STEPS")
  row=$(python3 - "$ours" "$torch" "$r" "$T" <<'PY'
import json,sys
o,t=json.loads(sys.argv[1]),json.loads(sys.argv[2])
s,b,p=o["surface_seconds_per_step"],o.get("surface_bf16_seconds_per_step",float("nan")),t["seconds_per_step"]
print(json.dumps({"round":int(sys.argv[3]),"threads":int(sys.argv[4]),"f32":s,"bf16":b,"torch":p}))
PY
)
  echo "$row"; rows+=("$row")
done
python3 - "${rows[@]}" <<'PY'
import json,sys,statistics as st
r=[json.loads(a) for a in sys.argv[1:]]
m={k:st.median(x[k] for x in r) for k in ("f32","bf16","torch")}
rf=st.median(x["f32"]/x["torch"] for x in r); rb=st.median(x["bf16"]/x["torch"] for x in r); bb=st.median(x["bf16"]/x["f32"] for x in r)
print(f"T={r[0]['threads']} medians: f32 {m['f32']:.3f} s/step, bf16 {m['bf16']:.3f}, torch {m['torch']:.3f}; per-round ratio medians f32/torch {rf:.3f}, bf16/torch {rb:.3f}, bf16/f32 {bb:.3f}")
PY
