# synth (issue 5): the benchmark against PyTorch. See benches/synth.sh.
# PyTorch comes from PyPI into a git-ignored venv. PyPI has no CPU-only torch wheel for x86-64
# Linux: the wheel brings its CUDA runtime packages along, but the baseline only ever runs on
# the CPU (torch.set_num_threads, no device is touched).
SYNTH_VENV  ?= .venv
SYNTH_TORCH ?= torch==2.15.0
SYNTH_BIN   := $(or $(CARGO_TARGET_DIR),target)/release

$(SYNTH_VENV)/.torch-installed:
	python3 -m venv $(SYNTH_VENV)
	$(SYNTH_VENV)/bin/pip install -q $(SYNTH_TORCH) numpy
	@touch $@

.PHONY: bench-synth
bench-synth: $(WEIGHTS) $(SYNTH_VENV)/.torch-installed
	$(CARGO) build --release --bins
	benches/synth.sh $(SYNTH_BIN) $(SYNTH_VENV)/bin/python $(WEIGHTS) $(CACHE)

# The CPU step's cost per texel as textures grow (issue 16 item 3): the bunny at SCALING_RES,
# SCALING_ROUNDS rounds with the resolutions interleaved, SCALING_STEPS timed steps each; wall
# and CPU seconds per texel as ratios to the first resolution, with each engine's recompute
# plan. See benches/synth_scaling.sh. 2048² needs ~4 GB and ~1 CPU-minute per step.
# `SCALING_RECOMPUTE=none make bench-synth-scaling`: every block kept (what the default plan's
# recomputation costs; needs more memory at 1024² and up).
SCALING_RES    ?= 256 512 1024 2048
SCALING_STEPS  ?= 2
SCALING_ROUNDS ?= 3
.PHONY: bench-synth-scaling
bench-synth-scaling: $(WEIGHTS)
	$(CARGO) build --release --bin unwrap --bin precompute
	SCALING_RES="$(SCALING_RES)" SCALING_STEPS=$(SCALING_STEPS) SCALING_ROUNDS=$(SCALING_ROUNDS) \
	  benches/synth_scaling.sh $(SYNTH_BIN) $(WEIGHTS) $(CACHE)
