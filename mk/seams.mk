# seams (issue 11): seam ratio before/after the border-texel rule on meshes with many charts at
# 256², beside a 2D texture of the same exemplar on the same atlas; dot shape on a closed curved
# mesh vs a flat grid; precompute time old vs new rule (bunny 1024²). See benches/seams.rs and
# docs/measures.md. About 45 minutes on 2 shared cores with the defaults (SEAMS_STEPS=100), the
# dots part (generated dense dot exemplar, 128², style scale 1, 200 steps, seeds 0,1,2 pooled, three meshes: 9 syntheses of 40–60 CPU s, about 7 CPU-minutes; 35–45 min wall at load 20) alone with SEAMS_PARTS=dots; 100 steps is where the seam ratio has mostly settled (fandisk, tied: 1.125 at 60, 1.121 at 120, 1.116 at 200 steps, UV-offset placement) within a run that fits a shared 2-core machine; the figures are in README.md.
# DOTS_TANGENTS (the dots part's --tangents rule, default the product's: smooth) and DOTS_MESHES
# (default spot,cheburashka; `prism` is the curved control without Gaussian curvature) pass
# through the environment, and so do DOTS_UNTIED=1 (the control without border ties),
# DOTS_STYLE_SAMPLING / SEAMS_STYLE_SAMPLING (synth's --style-sampling: grid, the default and
# the reference's reading of the exemplar, matched or rotated) and, for
# SEAMS_PARTS=painted (round dots painted onto the same tables, the measure's ground truth, no
# synthesis, about 30 s), PAINT_RES (default 128,256), PAINT_SEEDS, PAINT_R, PAINT_PITCH.
SEAMS_STEPS ?= 100
DOTS_STEPS  ?= 200
DOTS_RES    ?= 128
DOTS_STYLE_SCALE ?= 1
DOTS_SEEDS  ?= 0,1,2
DOTS_EXEMPLAR ?= generated
.PHONY: bench-seams
bench-seams: $(WEIGHTS)
	SEAMS_STEPS=$(SEAMS_STEPS) DOTS_STEPS=$(DOTS_STEPS) DOTS_RES=$(DOTS_RES) DOTS_STYLE_SCALE=$(DOTS_STYLE_SCALE) DOTS_SEEDS=$(DOTS_SEEDS) DOTS_EXEMPLAR=$(DOTS_EXEMPLAR) ASSETS=$(ASSETS) CACHE=$(CACHE) WEIGHTS=$(WEIGHTS) \
	  nice -n 5 $(CARGO) bench -q --bench seams

# Precompute time of the head against the product before issue 11's work began (commit
# PRECOMPUTE_BASE, the parent of issue 11's first commit a1a1a6f): that commit's `unwrap` and
# `precompute` are built from `git archive` into $(PRECOMPUTE_BASE_DIR) against this tree's
# target dir (its dependencies are the same versions, so only the old crate compiles; its
# binaries overwrite target/release's, so the head's are rebuilt right after), then
# benches/seams.rs part `precompute-base` runs base / head / head --tangents paper alternating
# (bunny PRECOMPUTE_RES², 6 levels, best of PRECOMPUTE_REPS).
PRECOMPUTE_BASE ?= 80e17c3
PRECOMPUTE_BASE_DIR ?= $(CACHE)/base-$(PRECOMPUTE_BASE)
PRECOMPUTE_RES  ?= 1024
PRECOMPUTE_REPS ?= 3
$(PRECOMPUTE_BASE_DIR)/bin/precompute:
	rm -rf $(PRECOMPUTE_BASE_DIR)/src && mkdir -p $(PRECOMPUTE_BASE_DIR)/src $(PRECOMPUTE_BASE_DIR)/bin
	git archive $(PRECOMPUTE_BASE) | tar -x -C $(PRECOMPUTE_BASE_DIR)/src
	CARGO_TARGET_DIR=$(abspath $(BIN)/..) $(CARGO) build --release --locked --manifest-path $(PRECOMPUTE_BASE_DIR)/src/Cargo.toml --bin unwrap --bin precompute
	cp $(BIN)/unwrap $(PRECOMPUTE_BASE_DIR)/bin/unwrap.tmp && mv $(PRECOMPUTE_BASE_DIR)/bin/unwrap.tmp $(PRECOMPUTE_BASE_DIR)/bin/unwrap
	cp $(BIN)/precompute $(PRECOMPUTE_BASE_DIR)/bin/precompute.tmp && mv $(PRECOMPUTE_BASE_DIR)/bin/precompute.tmp $(PRECOMPUTE_BASE_DIR)/bin/precompute
	rm -rf $(PRECOMPUTE_BASE_DIR)/src
.PHONY: bench-precompute-base
bench-precompute-base: $(PRECOMPUTE_BASE_DIR)/bin/precompute
	$(CARGO) build --release --bins
	SEAMS_PARTS=precompute-base PRECOMPUTE_BASE_BIN=$(abspath $(PRECOMPUTE_BASE_DIR)/bin) PRECOMPUTE_RES=$(PRECOMPUTE_RES) PRECOMPUTE_REPS=$(PRECOMPUTE_REPS) ASSETS=$(ASSETS) CACHE=$(CACHE) WEIGHTS=$(WEIGHTS) \
	  nice -n 5 $(CARGO) bench -q --bench seams
