# seams (issue 11): seam ratio before/after the border-texel rule on meshes with many charts at
# 256², beside a 2D texture of the same exemplar on the same atlas; dot shape on a closed curved
# mesh vs a flat grid; precompute time old vs new rule (bunny 1024²). See benches/seams.rs and
# docs/measures.md. About 15 minutes on 2 cores with the defaults (SEAMS_STEPS=60,
# DOTS_STEPS=150); the figures are in README.md.
SEAMS_STEPS ?= 60
DOTS_STEPS  ?= 150
.PHONY: bench-seams
bench-seams: $(WEIGHTS)
	SEAMS_STEPS=$(SEAMS_STEPS) DOTS_STEPS=$(DOTS_STEPS) ASSETS=$(ASSETS) CACHE=$(CACHE) WEIGHTS=$(WEIGHTS) \
	  nice -n 5 $(CARGO) bench -q --bench seams
