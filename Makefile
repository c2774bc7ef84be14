# surftex: build, test, the texturing pipeline, the demo and the benchmarks. See README.md.
#
#   make demo                          set-up + the chain on bundled assets (out/demo/)
#   make test                          every test (CI runs this)
#   make textures MESH=a.obj STYLE=b.jpg RES=256   the chain for lists of meshes × styles × resolutions
#   make bench                         every benchmark, as a table
#
# The pipeline is a real make pipeline: every stage writes a small JSON stamp under $(OUT) (the
# one line the binary printed, written atomically), the next stage depends on it, so `make`
# redoes only what changed (a new style reruns synth and render, not unwrap or precompute).
# Stamps depend on their inputs, not on the binaries: after upgrading surftex, `make clean-out`
# (the cache keys include each format's version, so stale artifacts are never reused).
# The heavy artifacts live in the content-addressed cache ($(CACHE)); two jobs that need the
# same cache entry (make -j, or two makes at once) serialize on that entry's lock, so they never
# race on it.

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DELETE_ON_ERROR:
CARGO   ?= cargo
BIN     := target/release
ASSETS  ?= ../shared/assets
CACHE   ?= cache
OUT     ?= out
WEIGHTS ?= $(CACHE)/weights/vgg16-imagenet.safetensors

# Pipeline inputs: lists are fine (every mesh × every style × every resolution).
MESH  ?= $(ASSETS)/meshes/spot.obj
STYLE ?= $(ASSETS)/styles/pebbles.jpg
RES   ?= 256
STEPS ?= 500
LEVELS ?= 6
SYNTH_FLAGS  ?=
RENDER_FLAGS ?= --views 8 --size 512

BINS := unwrap precompute synth render inspect
SOURCES := Cargo.toml Cargo.lock $(shell find src bin shaders -type f 2>/dev/null)

.PHONY: all build test textures bench clean-out help
all: build

help:
	@sed -n '2,8p' Makefile

# One cargo invocation builds every binary; the stamp keeps make from re-running cargo when
# nothing changed (cargo itself is incremental anyway).
build: $(BIN)/.built
$(BIN)/.built: $(SOURCES)
	$(CARGO) build --release --bins
	@touch $@

# The default weights come from `make weights` (mk/weights.mk); other weights are the user's.
ifeq ($(WEIGHTS),$(CACHE)/weights/vgg16-imagenet.safetensors)
$(WEIGHTS):
	$(MAKE) --no-print-directory weights WEIGHTS_DIR=$(CACHE)/weights
endif

test: build $(WEIGHTS) vulkan
	$(CARGO) test --release --no-fail-fast

# ---- the pipeline ------------------------------------------------------------------------
name = $(basename $(notdir $(1)))
# The directory above a stamp's directory (kept out of rule text: % there means the stem).
parent_of_dir = $(dir $(patsubst %/,%,$(dir $(1))))
json = python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])' $(1) $(2)
# Write a command's stdout to a stamp atomically: a failed or killed stage leaves no stamp.
define stamp
	tmp=$$(mktemp $(dir $@).tmp.XXXXXX); $(1) >"$$tmp" && mv "$$tmp" $@ || { rm -f "$$tmp"; exit 1; }
endef

# Remember where each mesh and style came from, by name.
$(foreach m,$(MESH),$(eval mesh_path.$(call name,$(m)) := $(m)))
$(foreach s,$(STYLE),$(eval style_path.$(call name,$(s)) := $(s)))

TARGETS := $(foreach m,$(MESH),$(foreach r,$(RES),$(foreach s,$(STYLE),\
             $(OUT)/$(call name,$(m))/$(r)/$(call name,$(s))/render/sheet.png)))
textures: $(TARGETS)

.SECONDEXPANSION:
.SECONDARY:
# $(OUT)/<mesh>/<res>/unwrap.json
$(OUT)/%/unwrap.json: $$(mesh_path.$$(word 1,$$(subst /, ,$$*))) | $(BIN)/.built
	@mkdir -p $(@D)
	$(call stamp,$(BIN)/unwrap $< --resolution $(word 2,$(subst /, ,$*)) --cache-dir $(CACHE))

# $(OUT)/<mesh>/<res>/precompute.json
$(OUT)/%/precompute.json: $(OUT)/%/unwrap.json
	$(call stamp,$(BIN)/precompute "$$($(call json,$<,obj))" --resolution $(word 2,$(subst /, ,$*)) --levels $(LEVELS) --cache-dir $(CACHE))

# $(OUT)/<mesh>/<res>/<style>/synth.json (the synth outputs sit beside it)
$(OUT)/%/synth.json: $$(call parent_of_dir,$$@)precompute.json $$(style_path.$$(notdir $$*)) $(WEIGHTS)
	@mkdir -p $(@D)
	$(call stamp,$(BIN)/synth "$$($(call json,$<,path))" $(word 2,$^) --weights $(WEIGHTS) --steps $(STEPS) --out $(@D) $(SYNTH_FLAGS))

# $(OUT)/<mesh>/<res>/<style>/render/sheet.png
$(OUT)/%/render/sheet.png: $(OUT)/%/synth.json | vulkan
	$(BIN)/render $(OUT)/$* --out $(@D) $(RENDER_FLAGS) > $(OUT)/$*/render.json

# ---- benchmarks --------------------------------------------------------------------------
# Every stage's benchmark (mk/<stage>.mk), then all their figures in one report.
BENCHES ?= unwrap precompute weights synth render style
.PHONY: bench
bench: build
	@mkdir -p $(OUT)/bench
	@for b in $(BENCHES); do \
	  echo "== bench-$$b" >&2; \
	  $(MAKE) --no-print-directory bench-$$b 2>&1 | tee $(OUT)/bench/$$b.txt || exit 1; \
	done
	@python3 benches/summary.py $(OUT)/bench $(BENCHES)

clean-out:
	rm -rf $(OUT)

# Each stage keeps its own targets (set-up, benchmarks) in mk/<stage>.mk.
include $(sort $(wildcard mk/*.mk))

# ---- the demo ----------------------------------------------------------------------------
# Two exemplars on one mesh at 256². Each style runs the whole chain; the second finds the
# unwrap and precompute entries in the cache and says so instead of recomputing them.
DEMO_MESH   ?= $(ASSETS)/meshes/spot.obj
DEMO_STYLES ?= $(ASSETS)/styles/pebbles.jpg $(ASSETS)/styles/starry_night.jpg
DEMO_RES    ?= 256
# 200 steps with the learning-rate halvings scaled from 200,400 of 500: the demo must finish in
# 15 minutes on a 2-core machine, set-up included. `make demo DEMO_STEPS=500 DEMO_MILESTONES=200,400`
# runs the paper's schedule.
DEMO_STEPS  ?= 200
DEMO_MILESTONES ?= 80,160
DEMO_OUT    ?= $(OUT)/demo
.PHONY: demo
demo: build vulkan $(WEIGHTS)
	@for s in $(DEMO_STYLES); do \
	  echo "== demo: $$(basename $$s) on $$(basename $(DEMO_MESH)) at $(DEMO_RES)² ==" >&2; \
	  $(MAKE) --no-print-directory textures MESH=$(DEMO_MESH) STYLE=$$s RES=$(DEMO_RES) \
	    STEPS=$(DEMO_STEPS) SYNTH_FLAGS="--milestones $(DEMO_MILESTONES)" \
	    OUT=$(DEMO_OUT)/$$(basename $${s%.*}) || exit 1; \
	done
	$(BIN)/render --compare $(foreach s,$(DEMO_STYLES),$(DEMO_OUT)/$(call name,$(s))/$(call name,$(DEMO_MESH))/$(DEMO_RES)/$(call name,$(s))) \
	  --views 4 --size 384 --out $(DEMO_OUT) > $(DEMO_OUT)/compare.json
	@echo "demo: renders under $(DEMO_OUT)/, side by side in $(DEMO_OUT)/sheet.png" >&2
