# pyramid (issue 16): coarse-to-fine synthesis vs single-scale, cost per texel, big textures.
# See benches/pyramid.sh for the figures and the variables (RES, SINGLE_STEPS, PYRAMID_STEPS,
# PYRAMID_OPTIMIZER (e.g. adam: the stop-13 preset, Adam at every scale),
# STYLES, SPEED_RES, SPEED_STEPS, BIG_RES, BIGREF_STEPS, HUGE_RES, HUGE_STEPS, HUGE_LIMIT, PARTS, THREADS, PAIR); the full run takes
# hours on 2 cores, e.g. `make bench-pyramid RES=128 SINGLE_STEPS=30 PYRAMID_STEPS=24,9,6
# SPEED_RES="64 128 256" BIG_RES=256 HUGE_RES=512 UNWRAP_RES=256` validates it (minutes on an idle machine).
# On a loaded machine: `make bench-pyramid PARTS=quality THREADS=1 PAIR=1` (each style's two runs
# side by side, one core each; compare CPU seconds). The 1024² preset against its uncut steps
# (150,40,130), loss ratio and render sheet: `make bench-pyramid PARTS="big bigref"`.
PYRAMID_OUT ?= $(OUT)/bench-pyramid
PYRAMID_BIN := $(or $(CARGO_TARGET_DIR),target)/release

.PHONY: bench-pyramid
bench-pyramid: $(WEIGHTS) vulkan
	$(CARGO) build --release --bins
	benches/pyramid.sh $(PYRAMID_BIN) $(WEIGHTS) $(CACHE) $(PYRAMID_OUT)
