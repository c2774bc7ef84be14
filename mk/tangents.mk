# tangents (issue 13): roughness of the paper, vertex and smooth tangent rules on the bunny and
# a noisy sphere at 512², and precompute time of smooth vs paper at 1024² on the bunny, as
# ratios from one run (see benches/tangents.sh).
.PHONY: bench-tangents
bench-tangents:
	$(CARGO) build --release --bin unwrap --bin precompute --bin inspect
	benches/tangents.sh

# The render sheet of docs/tangents-great-wave.png: The Great Wave synthesized on the bunny at
# 256² with the paper, smooth and direction:0,1,0 rules, one row each (`render --compare`).
SHEET_RES   ?= 256
SHEET_STEPS ?= 175
SHEET_STYLE ?= $(ASSETS)/styles/great_wave.jpg
SHEET_OUT   ?= $(OUT)/tangents-sheet
.PHONY: tangents-sheet
tangents-sheet: build
	@mkdir -p $(SHEET_OUT)
	obj=$$($(BIN)/unwrap $(ASSETS)/meshes/stanford-bunny.obj --resolution 1024 --cache-dir $(CACHE) | python3 -c 'import json,sys; print(json.load(sys.stdin)["obj"])'); \
	for rule in paper smooth direction:0,1,0; do \
	  name=$${rule/direction:0,1,0/direction-y}; \
	  tables=$$($(BIN)/precompute "$$obj" --resolution $(SHEET_RES) --tangents $$rule --cache-dir $(CACHE) | python3 -c 'import json,sys; print(json.load(sys.stdin)["path"])'); \
	  $(BIN)/synth "$$tables" $(SHEET_STYLE) --weights $(WEIGHTS) --steps $(SHEET_STEPS) --milestones 100,150 --quiet --out $(SHEET_OUT)/$$name >/dev/null; \
	done
	cd $(SHEET_OUT) && $(abspath $(BIN))/render --compare paper smooth direction-y --views 4 --size 320 --out sheet >/dev/null
	@echo "tangents-sheet: $(SHEET_OUT)/sheet"

# The same sheet with generated stripes (benches/stripes.py), the clearest view of orientation:
# docs/tangents-stripes.png.
.PHONY: tangents-sheet-stripes
tangents-sheet-stripes:
	@mkdir -p $(OUT)
	python3 benches/stripes.py $(OUT)/stripes.png
	$(MAKE) --no-print-directory tangents-sheet SHEET_STYLE=$(OUT)/stripes.png SHEET_OUT=$(OUT)/tangents-stripes SHEET_STEPS=150
